"""A tiny synthetic RGB-D camera for the floor tracker's tests: upright people as coloured boxes.

People stand at floor positions in the odometry frame; the camera is the default level one on a base at a
given pose. Each person is drawn far to near as hair, shirt and trousers bands of their box, with their
torso's forward depth in the depth image, so a nearer person hides a farther one in both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.camera import CameraModel, Intrinsics
from common.floor import FloorGeometry, Pose2D
from workstation_side.detection.types import Detections

CAMERA = CameraModel(Intrinsics.from_fov(640, 480, 60.0, 49.5), mount_height_m=1.47)
GEOMETRY = FloorGeometry(CAMERA)
BODY_RADIUS_M = 0.12


@dataclass
class Person:
    pid: int
    x: float
    y: float
    shirt: tuple[int, int, int]                 # BGR
    trousers: tuple[int, int, int] = (60, 40, 30)
    height_m: float = 1.75
    hair: tuple[int, int, int] = (20, 25, 30)


def view(people: list[Person], pose: Pose2D = Pose2D(), *, stamp_ns: int = 0
         ) -> tuple[Detections, np.ndarray, np.ndarray, list[int]]:
    """Detections (truth ids filled), colour and depth images of ``people`` seen from ``pose``."""
    k = CAMERA.intrinsics
    color = np.full((k.height, k.width, 3), 128, dtype=np.uint8)
    depth = np.full((k.height, k.width), 6000, dtype=np.uint16)
    seen = []
    local = pose.to_local(np.array([[p.x, p.y] for p in people]).reshape(-1, 2))
    order = np.argsort(-local[:, 0])              # far to near
    for i in order:
        p, (ahead, left) = people[i], local[i]
        z = ahead - BODY_RADIUS_M
        if z < 0.5:
            continue
        u = k.cx - k.fx * left / z
        half = k.fx * 0.225 / z
        top = k.cy - k.fy * (p.height_m - CAMERA.mount_height_m) / z
        bottom = k.cy + k.fy * CAMERA.mount_height_m / z
        box = np.array([u - half, top, u + half, bottom])
        x0, x1 = int(max(np.floor(box[0]), 0)), int(min(np.ceil(box[2]), k.width))
        if x1 - x0 < 4:
            continue
        rows = np.clip(np.round(top + (bottom - top) * np.array([0.0, 0.14, 0.52, 1.0])).astype(int), 0, k.height)
        for (r0, r1), c in zip(zip(rows[:-1], rows[1:]), (p.hair, p.shirt, p.trousers)):
            color[r0:r1, x0:x1] = c
        depth[rows[0]:rows[-1], x0:x1] = int(z * 1000)
        seen.append((p.pid, np.clip(box, [0, 0, 0, 0], [k.width - 1, k.height - 1, k.width - 1, k.height - 1])))
    seen.sort(key=lambda s: s[0])
    ids = [s[0] for s in seen]
    boxes = np.array([s[1] for s in seen]).reshape(-1, 4)
    return Detections(boxes, np.full(len(ids), 0.9), truth_ids=np.array(ids, dtype=int)), color, depth, ids
