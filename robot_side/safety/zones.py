"""LiDAR stop and slow-down zones ahead of the footprint, in the direction of travel.

:class:`ScanMemory` keeps the latest return of every beam as a point in the base frame,
so a partial scan (one arc, NaN elsewhere) updates only what it measured and a stop
can follow the arc that saw the obstacle instead of waiting for the revolution to end.
Returns older than the memory's horizon are forgotten.

Ranges are read as REP 117 defines them: a finite range in [range_min, range_max] is a return;
+inf (or beyond range_max) is "nothing within range", which clears the beam's remembered return
only where the sensor can see, at range_min or farther; NaN ("not measured") and -inf or a range
below range_min ("too close to measure") are no return and promise nothing, so they leave the beam
as it was. A scan whose geometry (angles, range limits) is not finite is refused as a whole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from common.config.robot import SafetySection
from common.finite import scan_problem


@dataclass(frozen=True)
class Pose2D:
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


class ScanMemory:
    """Latest return per beam (base frame), with the time it was measured."""

    def __init__(self, mount: Pose2D) -> None:
        self.mount = mount
        self._n = 0
        self.last_scan_s: float | None = None
        self._alloc(0)

    def _alloc(self, n: int) -> None:
        self._n = n
        self.x = np.zeros(n)
        self.y = np.zeros(n)
        self.r = np.zeros(n)
        self.t = np.full(n, -math.inf)
        self.hit = np.zeros(n, dtype=bool)

    def update(self, scan, now_s: float) -> None:
        """Take a sensor_msgs/LaserScan (REP 117, see the module); ValueError if its geometry is not finite."""
        problem = scan_problem(scan)
        if problem is not None:
            raise ValueError(problem)
        r = np.asarray(scan.ranges, dtype=np.float64)
        if len(r) != self._n:
            self._alloc(len(r))
        self.last_scan_s = now_s
        ang = scan.angle_min + scan.angle_increment * np.arange(len(r)) + self.mount.yaw
        with np.errstate(invalid="ignore"):  # comparisons with NaN are False: no return
            ret = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
            beyond = np.isposinf(r) | (np.isfinite(r) & (r > scan.range_max))
        clear = beyond & ~(self.hit & (self.r < scan.range_min))  # it cannot see closer than range_min
        self.x[ret] = self.mount.x + r[ret] * np.cos(ang[ret])
        self.y[ret] = self.mount.y + r[ret] * np.sin(ang[ret])
        self.r[ret] = r[ret]
        self.hit[ret] = True
        self.hit[clear] = False
        self.t[ret | clear] = now_s

    def points(self, now_s: float, horizon_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of the returns measured within ``horizon_s``."""
        fresh = self.hit & (now_s - self.t <= horizon_s)
        return self.x[fresh], self.y[fresh]


@dataclass(frozen=True)
class ZoneCheck:
    """Nearest return in the direction of travel, beyond the footprint edge, and what it allows."""

    clearance_m: float  # inf when nothing is in the slow-down zone
    in_stop: bool
    in_slow: bool


def check_zones(x: np.ndarray, y: np.ndarray, direction: int, cfg: SafetySection) -> ZoneCheck:
    """Zones ahead (``direction`` = +1) or behind (-1) of the footprint; 0 (turning in place) checks nothing.

    A point with a NaN coordinate is no return (it is not inside any zone)."""
    if direction not in (-1, 1) or not len(x):
        return ZoneCheck(math.inf, False, False)
    edge = cfg.footprint_front_m if direction > 0 else cfg.footprint_rear_m
    ahead = x * direction - edge  # distance beyond the footprint edge along the travel direction
    half = cfg.footprint_width_m / 2.0 + cfg.zone_margin_m
    inside = (ahead > 0.0) & (ahead <= cfg.slow_zone_m) & (np.abs(y) <= half)
    if not inside.any():
        return ZoneCheck(math.inf, False, False)
    d = float(ahead[inside].min())
    return ZoneCheck(d, d <= cfg.stop_zone_m, True)
