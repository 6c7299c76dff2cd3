"""The floor tracker on a real RGB-D frame (../shared/data/pcl_five_people: a Kinect, five people walking away
down a corridor) with the robot's default camera settings, which are not that camera's (1.47 m high and
level, where the Kinect is 1.27 m high, tilted down about 4°, fx 525 px): a mounting a user gets slightly
wrong must not put five people in one place. Depth measures their range directly; the image cues lean on
the camera's height and tilt."""

from __future__ import annotations

import cv2
import numpy as np

from common.camera import box_depths_m
from common.config import load_config
from tests.conftest import data_path
from workstation_side.detection import make_detector
from workstation_side.tracking import FrameContext, make_tracker


def test_five_people_on_a_real_frame_keep_five_tracks_at_their_depth_with_a_camera_set_slightly_wrong():
    folder = data_path("pcl_five_people")
    color = cv2.imread(str(folder / "rgb.png"))
    depth = cv2.imread(str(folder / "depth_mm.png"), cv2.IMREAD_UNCHANGED)
    cfg = load_config(None)
    assert cfg.tracker.kind == "floor" and cfg.camera.mount_height_m > 1.4 and cfg.camera.pitch_deg == 0.0
    detections = make_detector(cfg.detector).detect(color)
    assert len(detections.boxes) == 5
    tracker = make_tracker(cfg)
    period = int(1e9 / cfg.camera.fps)
    for k in range(1, 8):                                  # the frame again and again: five people standing
        tracks = tracker.update(detections, FrameContext(k * period, color, depth))
    confirmed = [t for t in tracks if t.confirmed]
    assert len(confirmed) == 5
    own = box_depths_m(depth, detections.boxes).own
    ranges = sorted(float(np.linalg.norm(t.floor_xy)) for t in confirmed)
    assert np.allclose(ranges, sorted(own), atol=0.3), (ranges, own)   # the camera sees their fronts
