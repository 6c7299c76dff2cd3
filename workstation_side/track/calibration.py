"""A sequence's own camera, from a Tsai calibration file (``calib.xml``, as shipped with TUD and PETS
sequences): the focal lengths, the principal point, and where the floor is.

A recorded street sequence has no depth, so the floor tracker places people by their foot point and head
top through the camera model. With the robot's camera instead of the one that took the sequence, everyone
stands at the wrong distance, and every gate in metres is wrong with them. The reader turns the file into
``[camera]`` settings (``fx fy cx cy mount_height_m pitch_deg roll_deg``), so the model is built the one
way every camera is (:meth:`common.camera.CameraModel.from_config`).

Tsai's model in Willson's convention: lengths in millimetres, ``focal`` over the sensor pitch ``dpx``
(times the scale ``sx``) is the focal length in pixels, and the world (z up from the ground) maps to the
camera by the rotation of ``rx ry rz`` and the translation ``tx ty tz``. Radial distortion (``kappa1``) is
ignored: under 3 % at the image corners of TUD-Stadtmitte.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from common.errors import HeelerError

CALIBRATION_FILE = "calib.xml"


class CalibrationError(HeelerError):
    """A calibration file that cannot be read, or does not describe a camera above a floor."""


def tsai_rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """World → camera rotation of Tsai's angles (radians), Willson's formula."""
    sa, ca, sb, cb, sg, cg = math.sin(rx), math.cos(rx), math.sin(ry), math.cos(ry), math.sin(rz), math.cos(rz)
    return np.array([[cb * cg, cg * sa * sb - ca * sg, sa * sg + ca * cg * sb],
                     [cb * sg, sa * sb * sg + ca * cg, ca * sb * sg - cg * sa],
                     [-sb, cb * sa, ca * cb]])


def tsai_camera_settings(path: Path) -> dict[str, float]:
    """``[camera]`` settings of a Tsai calibration file: fx, fy, cx, cy (px), mount_height_m, pitch_deg, roll_deg.

    The height is the camera centre's distance to the world's ground plane (z = 0); pitch and roll are the
    angles of that plane's normal in the camera frame (:meth:`common.camera.FloorPlane.tilted`)."""
    try:
        root = ET.parse(path).getroot()
        g, i, e = (_attributes(root, k) for k in ("Geometry", "Intrinsic", "Extrinsic"))
        f, sx, dpx, dpy = (float(v) for v in (i["focal"], i["sx"], g["dpx"], g["dpy"]))
        cx, cy = float(i["cx"]), float(i["cy"])
        rot = tsai_rotation(float(e["rx"]), float(e["ry"]), float(e["rz"]))
        t = np.array([float(e[k]) for k in ("tx", "ty", "tz")]) / 1000.0
    except (OSError, ET.ParseError) as err:
        raise CalibrationError(f"{path}: {err}") from None
    except (KeyError, ValueError) as err:
        raise CalibrationError(f"{path}: missing or bad attribute {err}") from None
    values = np.array([f, sx, dpx, dpy, cx, cy, *t])
    if not np.all(np.isfinite(values)) or min(f, sx, dpx, dpy) <= 0.0:
        raise CalibrationError(f"{path}: focal, sx, dpx, dpy must be positive and every value finite")
    up = rot[:, 2]                        # the world's z (up from the ground) in camera coordinates
    height = -float(up @ t)               # the camera centre, -Rᵀt in the world, is this far above z = 0
    if not (0.0 < height <= 5.0) or up[1] >= 0.0:
        raise CalibrationError(f"{path}: the camera is {height:.2f} m above the ground, or upside down "
                               "(expected a camera 0–5 m above the floor, image rows growing downwards)")
    pitch = math.asin(-float(up[2]))      # up = (-cos p sin r, -cos p cos r, -sin p)
    roll = math.atan2(-float(up[0]), -float(up[1]))
    return {"fx": f * sx / dpx, "fy": f / dpy, "cx": cx, "cy": cy, "mount_height_m": height,
            "pitch_deg": math.degrees(pitch), "roll_deg": math.degrees(roll)}


def _attributes(root: ET.Element, tag: str) -> dict[str, str]:
    node = root.find(tag)
    if node is None:
        raise KeyError(tag)
    return dict(node.attrib)


def find_calibration(folder: Path) -> Path | None:
    """The sequence folder's ``calib.xml``, if it has one."""
    p = folder / CALIBRATION_FILE
    return p if p.is_file() else None
