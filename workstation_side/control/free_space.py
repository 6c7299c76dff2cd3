"""What the robot's LiDAR shows around it, in the odometry frame: where the robot can drive on, and where a
person who walked out of sight can be.

The search drives on toward where a lost target was walking and then turns to look for it. Out of a door, the
target's walk leads into the corridor's far wall: it turned along the wall. So the walk-on stops where the scan
shows the way closed (inside the robot's stop zone: the safety layer would only hold it there), and the search
looks toward the free heading nearest the target's own: where a person walking on from where it was last seen,
at its pace, can be by now.

The scan is read as REP 117 says (as the safety layer reads it): a finite range within [range_min, range_max]
is a return; anything else (±inf, NaN, out of range) is no return and blocks nothing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workstation_side.control.trail import Pose

HEADING_STEP_DEG = 5.0  # headings a lost person may have walked on, tried this far apart (either side of its own)
_STEPS = np.arange(0.0, 180.0 + HEADING_STEP_DEG / 2, HEADING_STEP_DEG)
HEADING_OFFSETS = np.radians(np.column_stack((_STEPS, -_STEPS)).ravel()[1:])  # 0, +5, -5, +10, -10, ... 180


class ScanPoints:
    """The returns of the latest LiDAR scan as points in the odometry frame, and when it was measured."""

    def __init__(self, mount: Pose) -> None:
        """``mount``: the LiDAR's pose on the base (its scans are in its own frame)."""
        self.mount = mount
        self.xy = np.zeros((0, 2))
        self.stamp_s = -math.inf

    def update(self, scan: Any, pose: Pose, stamp_s: float) -> bool:
        """Take a sensor_msgs/LaserScan measured at robot pose ``pose``; False (and nothing kept) when its geometry
        is not finite."""
        geometry = (scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max)
        if not all(math.isfinite(float(g)) for g in geometry):
            return False
        r = np.asarray(scan.ranges, dtype=np.float64)
        with np.errstate(invalid="ignore"):  # NaN compares False: no return
            ret = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        a = float(scan.angle_min) + float(scan.angle_increment) * np.flatnonzero(ret) + self.mount.yaw + pose.yaw
        mx, my = pose.to_world(self.mount.x, self.mount.y)
        self.xy = np.column_stack((mx + r[ret] * np.cos(a), my + r[ret] * np.sin(a)))
        self.stamp_s = stamp_s
        return True

    def clear(self) -> None:
        self.xy = np.zeros((0, 2))
        self.stamp_s = -math.inf

    def fresh(self, now_s: float, max_age_s: float) -> bool:
        """Whether there is a scan no older than ``max_age_s``."""
        return now_s - self.stamp_s <= max_age_s

    def free_m(self, x: float, y: float, heading: float, half_width_m: float) -> float:
        """How far from (x, y) along ``heading`` (odometry frame) a body ``2 * half_width_m`` wide can go before it
        meets a return (inf: nothing in the way)."""
        rel = self.xy - (x, y)
        c, s = math.cos(heading), math.sin(heading)
        along = rel[:, 0] * c + rel[:, 1] * s
        hit = (along > 0.0) & (np.abs(rel[:, 1] * c - rel[:, 0] * s) <= half_width_m)
        return float(along[hit].min()) if hit.any() else math.inf

    def nearest_free_heading(self, x: float, y: float, heading: float, reach_m: float, half_width_m: float) -> float:
        """The heading nearest ``heading`` (odometry frame; either side, 5° steps) along which a body
        ``2 * half_width_m`` wide walks ``reach_m`` from (x, y) without meeting a return; NaN when there is none."""
        headings = heading + HEADING_OFFSETS
        rel = self.xy - (x, y)
        near = np.einsum("ij,ij->i", rel, rel) <= (reach_m + half_width_m) ** 2  # only these can be in the way
        rel, c, s = rel[near], np.cos(headings), np.sin(headings)
        along = rel[:, :1] * c + rel[:, 1:] * s      # each return's distance along each heading: (returns, headings)
        across = rel[:, 1:] * c - rel[:, :1] * s
        blocked = ((along > 0.0) & (along <= reach_m) & (np.abs(across) <= half_width_m)).any(axis=0)
        free = np.flatnonzero(~blocked)
        return float(headings[free[0]]) if len(free) else math.nan
