"""A sequence's own camera: a Tsai calib.xml becomes [camera] settings, and the tilted floor they describe
puts the calibration's own world points where the calibration puts them; ``heeler track`` and the TUD bench
use it for an image folder that has one."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from common.camera import CameraModel, FloorPlane
from common.config import load_config
from workstation_side.track.calibration import CalibrationError, tsai_camera_settings, tsai_rotation
from workstation_side.track.sources import open_input

# A camera 2 m up, looking down 5° about a turned axis and rolled a little (Willson's convention).
RX, RY, RZ = math.pi / 2 + math.radians(5.0), 0.3, 0.02
FOCAL, DPX, CX, CY = 8.0, 0.01, 300.0, 230.0


def calibration_file(folder: Path, *, centre_height_m: float = 2.0) -> Path:
    rot = tsai_rotation(RX, RY, RZ)
    centre = np.array([0.5, -1.0, centre_height_m])       # the camera centre in the world, m
    t = -rot @ centre * 1000.0                            # Xc = R Xw + T, mm
    path = folder / "calib.xml"
    path.write_text(
        '<Camera name="cam1"><Geometry dpx="%g" dpy="%g" dy="%g" height="480" ncx="640" nfx="640" width="640"/>'
        '<Intrinsic cx="%g" cy="%g" focal="%g" kappa1="0" sx="1"/>'
        '<Extrinsic rx="%r" ry="%r" rz="%r" tx="%r" ty="%r" tz="%r"/></Camera>'
        % (DPX, DPX, DPX, CX, CY, FOCAL, RX, RY, RZ, *map(float, t)))
    return path


def model_of(settings: dict[str, float]) -> CameraModel:
    return CameraModel.from_config(dataclasses.replace(load_config(None).camera, **settings))


def test_the_calibrations_ground_points_lie_on_the_models_floor(tmp_path: Path) -> None:
    s = tsai_camera_settings(calibration_file(tmp_path))
    assert s["fx"] == pytest.approx(800.0) and s["fy"] == pytest.approx(800.0)
    assert (s["cx"], s["cy"]) == (CX, CY)
    assert s["mount_height_m"] == pytest.approx(2.0)
    camera = model_of(s)
    rot, centre = tsai_rotation(RX, RY, RZ), np.array([0.5, -1.0, 2.0])
    world = np.array([[3.0, 9.0, 0.0], [-2.0, 12.0, 0.0], [1.0, 8.0, 1.8]])  # two feet on the ground, one head
    in_camera = (world - centre) @ rot.T
    assert in_camera[:, 2].min() > 0  # in front of the camera
    np.testing.assert_allclose(camera.floor.height_of(in_camera), world[:, 2], atol=1e-9)


def test_a_level_camera_keeps_the_level_floor_exactly() -> None:
    assert FloorPlane.tilted(1.47, 0.0, 0.0) == FloorPlane.level(1.47)
    assert CameraModel.from_config(load_config(None).camera).floor == FloorPlane.level(1.47)
    # Pitched down: a point straight ahead on the optical axis is lower the farther it is.
    down = FloorPlane.tilted(1.5, 10.0, 0.0)
    h = down.height_of(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 5.0]]))
    np.testing.assert_allclose(h, [1.5 - math.sin(math.radians(10.0)), 1.5 - 5 * math.sin(math.radians(10.0))])
    # Rolled positively: the horizon rises to the image's right, so along one row the left is higher up.
    rolled = FloorPlane.tilted(1.5, 0.0, 5.0)
    left, right = rolled.height_of(np.array([[-1.0, 0.0, 5.0], [1.0, 0.0, 5.0]]))
    assert left > right
    far = 1e6 * np.array([1.0, -math.tan(math.radians(5.0)), 1.0])  # right of centre, above the middle row
    assert rolled.height_of(far[None]) == pytest.approx(1.5)          # at the horizon: at the camera's height


def test_a_bad_calibration_is_refused_with_the_file_named(tmp_path: Path) -> None:
    (tmp_path / "calib.xml").write_text("<Camera><Geometry dpx='0.01'/></Camera>")
    with pytest.raises(CalibrationError, match="calib.xml"):
        tsai_camera_settings(tmp_path / "calib.xml")
    (tmp_path / "calib.xml").write_text("not xml")
    with pytest.raises(CalibrationError, match="calib.xml"):
        tsai_camera_settings(tmp_path / "calib.xml")
    below = calibration_file(tmp_path, centre_height_m=-1.0)
    with pytest.raises(CalibrationError, match="above the ground"):
        tsai_camera_settings(below)


def test_an_image_folder_with_a_calibration_is_taken_with_that_camera(tmp_path: Path) -> None:
    import cv2

    cv2.imwrite(str(tmp_path / "000001.png"), np.zeros((480, 640, 3), np.uint8))
    calibration_file(tmp_path)
    cfg = open_input(tmp_path, fps=25.0).camera_config(load_config(None))
    assert cfg.camera.fx == pytest.approx(800.0) and cfg.camera.mount_height_m == pytest.approx(2.0)
    assert cfg.camera.pitch_deg == pytest.approx(tsai_camera_settings(tmp_path / "calib.xml")["pitch_deg"])
    assert cfg.camera.fps == 25.0
    asked = open_input(tmp_path, fps=25.0).camera_config(load_config(None, overrides=["camera.pitch_deg=3.5"]),
                                                         keep={"pitch_deg"})
    assert asked.camera.pitch_deg == 3.5 and asked.camera.fx == pytest.approx(800.0)  # asked for by name: kept
    (tmp_path / "calib.xml").unlink()
    plain = open_input(tmp_path, fps=25.0).camera_config(load_config(None))
    assert plain.camera.pitch_deg == 0.0 and plain.camera.fx == load_config(None).camera.fx
