"""Tiny synthetic RGB-D scenes of people, for the identifier's tests and benchmarks (test support: not product).

People are upright boxes (head, shirt, trousers) standing on the floor at (x, z) metres in
the camera frame (x right, z forward), rendered far to near into a colour image and a uint16
depth image in mm through the same pinhole :class:`~common.camera.CameraModel` the identifier
uses. A person whose visible share of its silhouette is at least ``min_visible`` is detected
with its whole box (clipped to the image), as a person detector boxes a partly hidden person,
so boxes of people passing each other overlap; a less visible person is not detected.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.camera import CameraModel

BLUE, WHITE, BLACK, RED, GREY = (200, 70, 20), (235, 235, 235), (25, 25, 25), (40, 40, 210), (128, 128, 128)
SKIN, TROUSERS, WALL = (120, 150, 200), (60, 50, 40), (150, 170, 160)


@dataclass
class Person:
    track_id: int
    x: float
    z: float
    height_m: float
    shirt: tuple[int, int, int] = BLUE
    trousers: tuple[int, int, int] = TROUSERS
    width_m: float = 0.45
    visible: bool = True
    depth_valid: bool = True


@dataclass
class Scene:
    camera: CameraModel
    people: list[Person] = field(default_factory=list)
    depth_noise_mm: float = 15.0
    min_visible: float = 0.2

    def render(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[int]]:
        """(color BGR, depth mm, track_ids, boxes, index of the person each detection is) of this frame."""
        k = self.camera.intrinsics
        H, W, mount = k.height, k.width, self.camera.mount_height_m
        color = np.empty((H, W, 3), dtype=np.uint8)
        color[:] = WALL
        color[:] = np.clip(color.astype(int) + rng.integers(-8, 9, size=(H, W, 1)), 0, 255).astype(np.uint8)
        depth = np.full((H, W), 6000, dtype=np.uint16)
        owner = np.full((H, W), -1, dtype=np.int32)
        full_area = np.zeros(len(self.people))
        full_box = np.zeros((len(self.people), 4))
        order = sorted(range(len(self.people)), key=lambda i: -self.people[i].z)
        for i in order:
            p = self.people[i]
            if not p.visible or p.z <= 0.3:
                continue
            u0 = k.cx + k.fx * (p.x - p.width_m / 2) / p.z
            u1 = k.cx + k.fx * (p.x + p.width_m / 2) / p.z
            v_top = k.cy + k.fy * (mount - p.height_m) / p.z
            v_bot = k.cy + k.fy * mount / p.z
            full_box[i] = [max(u0, 0.0), max(v_top, 0.0), min(u1, W), min(v_bot, H)]
            full_area[i] = max(full_box[i, 2] - full_box[i, 0], 0.0) * max(full_box[i, 3] - full_box[i, 1], 0.0)
            x0, x1 = int(np.clip(np.ceil(u0), 0, W)), int(np.clip(np.floor(u1), 0, W))
            y0, y1 = int(np.clip(np.ceil(v_top), 0, H)), int(np.clip(np.floor(v_bot), 0, H))
            if x1 <= x0 or y1 <= y0:
                continue
            hl = v_bot - v_top
            head_end = int(np.clip(v_top + 0.13 * hl, 0, H))
            shirt_end = int(np.clip(v_top + 0.5 * hl, 0, H))
            color[y0:head_end, x0:x1] = SKIN
            color[head_end:shirt_end, x0:x1] = p.shirt
            color[shirt_end:y1, x0:x1] = p.trousers
            patch = color[y0:y1, x0:x1].astype(int) + rng.integers(-6, 7, size=(y1 - y0, x1 - x0, 1))
            color[y0:y1, x0:x1] = np.clip(patch, 0, 255).astype(np.uint8)
            dz = p.z * 1000 + rng.normal(0, self.depth_noise_mm, size=(y1 - y0, x1 - x0))
            depth[y0:y1, x0:x1] = np.clip(dz, 0, 65535).astype(np.uint16) if p.depth_valid else 0
            owner[y0:y1, x0:x1] = i
        ids, boxes, who = [], [], []
        for i, p in enumerate(self.people):
            seen = np.count_nonzero(owner == i)
            if seen == 0 or seen < self.min_visible * full_area[i]:
                continue
            ids.append(p.track_id)
            boxes.append(full_box[i].tolist())
            who.append(i)
        return color, depth, np.array(ids, dtype=np.int64), np.array(boxes, dtype=np.float64).reshape(-1, 4), who


@dataclass
class CorridorFrame:
    color: np.ndarray
    depth: np.ndarray | None
    track_ids: np.ndarray
    boxes: np.ndarray
    target_track_id: int | None   # the target's track id if it was detected, else None
    target_hidden: bool           # the target was not visible enough to be detected at all


@dataclass
class Corridor:
    """Following someone down a corridor, with the troubles of the paper's experiments and some more.

    The target walks ~2.5 m ahead of the camera with some sway; two volunteers in the same shirt
    (185 and 173 cm) stand near its path and come closer as the robot advances; a 173 cm person in
    the same shirt crosses between robot and target at ``cross_speed``; detections are missed at
    ``miss_rate``, boxes jitter by ``jitter_px``, whole frames lose their depth at ``no_depth_rate``,
    and (like a real tracker) anyone undetected for more than ``new_id_after`` frames comes back
    under a new track id.
    """

    camera: CameraModel
    shirt: tuple[int, int, int] = BLUE
    target_height_m: float = 1.75
    frames: int = 160
    seed: int = 0
    cross_start: int = 40
    cross_speed: float = 1.2
    miss_rate: float = 0.03
    jitter_px: float = 3.0
    no_depth_rate: float = 0.05
    new_id_after: int = 3

    def __iter__(self):
        rng = np.random.default_rng(self.seed)
        people = [Person(1, 0.0, 2.5, self.target_height_m, self.shirt), Person(2, -0.6, 5.0, 1.85, self.shirt),
                  Person(3, 0.6, 7.0, 1.73, self.shirt), Person(4, -1.5, 1.5, 1.73, self.shirt)]
        scene = Scene(self.camera, people, depth_noise_mm=20)
        unseen = [0] * len(people)
        next_id = 10
        fps = 30.0
        for t in range(self.frames):
            people[0].x, people[0].z = 0.25 * np.sin(t / 40), 2.5 + 0.2 * np.sin(t / 55)
            for p in people[1:3]:
                p.z -= 0.8 / fps
            people[3].x = -1.5 + self.cross_speed / fps * max(t - self.cross_start, 0)
            people[3].visible = self.cross_start - 5 <= t and people[3].x <= 1.6
            color, depth, _, boxes, who = scene.render(rng)
            hidden = 0 not in who
            keep = [k for k in range(len(who)) if rng.random() >= self.miss_rate]
            who = [who[k] for k in keep]
            boxes = np.clip(boxes[keep] + rng.normal(0, self.jitter_px, (len(keep), 4)), 0,
                            [self.camera.intrinsics.width, self.camera.intrinsics.height] * 2)
            for k in range(len(people)):
                if k in who and unseen[k] > self.new_id_after:
                    people[k].track_id, next_id = next_id, next_id + 1
                unseen[k] = 0 if k in who else unseen[k] + 1
            ids = np.array([people[w].track_id for w in who], dtype=np.int64)
            d = None if rng.random() < self.no_depth_rate else depth
            yield CorridorFrame(color, d, ids, boxes, people[0].track_id if 0 in who else None, hidden)
