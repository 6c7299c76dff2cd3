"""What the robot's LiDAR shows around it, in the odometry frame: where the robot can drive on, and where a
person who walked out of sight can have gone.

The search drives on toward where a lost target was walking and then turns to look for it. Out of a door, the
target's walk leads into the corridor's far wall: it turned along the wall. So where the scan shows the robot's
way closed (inside its stop zone: the safety layer only holds it there) the walk-on stops asking to drive, and
the search then looks toward the free heading nearest the target's own.

The scan is read as REP 117 says (as the safety layer reads it): a finite range within [range_min, range_max]
is a return; anything else (±inf, NaN, out of range) is no return and blocks nothing. A scan whose geometry is
not finite (:func:`common.finite.scan_problem`) is refused.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from common.config import HeelerConfig
from common.finite import scan_problem
from workstation_side.control.trail import Pose

PERSON_HALF_WIDTH_M = 0.2  # a person walking on passes a wall or a leg this close (half a body's width)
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

    def clear(self) -> None:
        self.xy = np.zeros((0, 2))
        self.stamp_s = -math.inf

    def update(self, scan: Any, pose: Pose, stamp_s: float) -> bool:
        """Take a sensor_msgs/LaserScan measured with the robot at ``pose``; False (the last scan kept) when its
        geometry is not finite."""
        if scan_problem(scan) is not None:
            return False
        r = np.asarray(scan.ranges, dtype=np.float64)
        with np.errstate(invalid="ignore"):  # NaN compares False: no return
            ret = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
        a = float(scan.angle_min) + float(scan.angle_increment) * np.flatnonzero(ret) + self.mount.yaw + pose.yaw
        mx, my = pose.to_world(self.mount.x, self.mount.y)
        self.xy = np.column_stack((mx + r[ret] * np.cos(a), my + r[ret] * np.sin(a)))
        self.stamp_s = stamp_s
        return True

    def fresh(self, now_s: float, age_s: float) -> bool:
        """Whether the scan was measured at most ``age_s`` before ``now_s``."""
        return now_s - self.stamp_s <= age_s

    def free_m(self, x: float, y: float, heading: float, half_width_m: float) -> float:
        """How far a body ``2 * half_width_m`` wide can go from (x, y) along ``heading`` (odometry frame) before a
        return is in its way (inf: none on the scan)."""
        c, s = math.cos(heading), math.sin(heading)
        rel = self.xy - (x, y)
        along = rel[:, 0] * c + rel[:, 1] * s
        hit = (along > 0.0) & (np.abs(rel[:, 1] * c - rel[:, 0] * s) <= half_width_m)
        return float(along[hit].min()) if hit.any() else math.inf

    def nearest_free_heading(self, x: float, y: float, heading: float, reach_m: float, half_width_m: float) -> float:
        """The heading nearest ``heading`` (odometry frame; either side, 5° steps, its own first) along which a
        body ``2 * half_width_m`` wide goes ``reach_m`` from (x, y) without meeting a return; NaN when none does."""
        headings = heading + HEADING_OFFSETS
        rel = self.xy - (x, y)
        near = np.einsum("ij,ij->i", rel, rel) <= (reach_m + half_width_m) ** 2  # only these can be in the way
        rel, c, s = rel[near], np.cos(headings), np.sin(headings)
        along = rel[:, :1] * c + rel[:, 1:] * s      # each return's distance along each heading: (returns, headings)
        across = rel[:, 1:] * c - rel[:, :1] * s
        blocked = ((along > 0.0) & (along <= reach_m) & (np.abs(across) <= half_width_m)).any(axis=0)
        free = np.flatnonzero(~blocked)
        return float(headings[free[0]]) if len(free) else math.nan


class FreeSpace:
    """The latest scan as the search reads it: whether the robot's way on is closed inside its stop zone, and
    where a lost walker whose own way the scan shows closed can have walked on to."""

    def __init__(self, cfg: HeelerConfig) -> None:
        lidar, safety = cfg.lidar, cfg.safety
        self.points = ScanPoints(Pose(lidar.mount_x_m, lidar.mount_y_m, math.radians(lidar.mount_yaw_deg)))
        self.max_age_s = cfg.control.search_scan_age_s
        self.bad_scans = 0  # scans refused: their geometry was not finite
        self._stop_reach_m = safety.footprint_front_m + safety.stop_zone_m  # the safety layer holds the robot inside
        self._half_width_m = safety.footprint_width_m / 2.0 + safety.zone_margin_m
        self._range_m = lidar.range_max_m  # the scan tells nothing of what is farther
        self._walked_on: tuple[tuple[float, float], float] = ((math.nan, math.nan), math.nan)  # (scan, sighting): heading

    def clear(self) -> None:
        self.points.clear()

    def take(self, scan: Any, pose: Pose, stamp_s: float) -> None:
        """A scan measured with the robot at ``pose`` (counted in ``bad_scans`` and dropped when refused)."""
        if not self.points.update(scan, pose, stamp_s):
            self.bad_scans += 1

    def fresh(self, now_s: float) -> bool:
        return self.points.fresh(now_s, self.max_age_s)

    def way_closed(self, pose: Pose, x: float, y: float) -> bool:
        """Whether something on the scan is inside the stop zone on the robot's way from ``pose`` toward (x, y)."""
        heading = math.atan2(y - pose.y, x - pose.x)
        return self.points.free_m(pose.x, pose.y, heading, self._half_width_m) <= self._stop_reach_m

    def walked_on_to(self, at: tuple[float, float], velocity: tuple[float, float],
                     walked_s: float) -> tuple[float, float] | None:
        """Where a person last seen at ``at`` walking at ``velocity`` (odometry frame, m/s) can be ``walked_s``
        later when the scan shows its own way closed (a wall, someone in the way): walked on at its pace along the
        free heading nearest its own (a person walking into a corridor's far wall turned along it). None when its
        own way is open (where it was walking says it all), there is no free heading, or it was standing."""
        v = math.hypot(*velocity)
        reach = min(v * walked_s, self._range_m)
        if v <= 0.0 or not reach > PERSON_HALF_WIDTH_M:
            return None
        own = math.atan2(velocity[1], velocity[0])
        key = (self.points.stamp_s, at)  # once per scan and sighting: the reach grows 0.1 m between scans
        if self._walked_on[0] != key:
            self._walked_on = key, self.points.nearest_free_heading(*at, own, reach, PERSON_HALF_WIDTH_M)
        heading = self._walked_on[1]
        if math.isnan(heading) or heading == own:  # (its own heading is tried first, exactly)
            return None
        return at[0] + reach * math.cos(heading), at[1] + reach * math.sin(heading)
