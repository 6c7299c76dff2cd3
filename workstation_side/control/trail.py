"""The target's trail in the odometry frame: the robot drives where the target walked, not straight at it.

Pure pursuit of the person cuts every corner — through a door and round into a corridor it aims at
the wall between them. So each sighting is put into the odometry frame (robot pose ⊕ the target's
forward distance and angle) and the robot steers at the first trail point one lookahead ahead
of it, as a path follower does, while its speed keeps the distance along that trail.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Pose:
    """A planar pose in the odometry frame."""

    x: float
    y: float
    yaw: float

    def to_world(self, forward: float, left: float) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * forward - s * left, self.y + s * forward + c * left

    def bearing(self, x: float, y: float) -> float:
        """Angle (rad, positive to the left) of a point seen from this pose."""
        a = math.atan2(y - self.y, x - self.x) - self.yaw
        return math.atan2(math.sin(a), math.cos(a))

    def distance(self, x: float, y: float) -> float:
        return math.hypot(x - self.x, y - self.y)


class PoseHistory:
    """Recent odometry poses by stamp: where the robot was when a camera frame was taken.

    A verdict describes a frame that is tens of milliseconds old by the time it arrives (capture,
    compression, the network, perception); a robot turning at 1 rad/s has turned 3–6° since. The
    target's sighting is placed from the pose at the frame's stamp, not the latest one.
    """

    def __init__(self, keep: int = 64) -> None:
        self._items: collections.deque[tuple[int, Pose]] = collections.deque(maxlen=keep)

    def add(self, stamp_ns: int, pose: Pose) -> None:
        if self._items and stamp_ns < self._items[-1][0]:
            self._items.clear()  # the clock went back (a restarted robot): start over
        self._items.append((stamp_ns, pose))

    @property
    def latest(self) -> Pose | None:
        return self._items[-1][1] if self._items else None

    def at(self, stamp_ns: int) -> Pose | None:
        """The pose at ``stamp_ns``, interpolated between the two odometry poses around it (the nearest
        one outside the kept span)."""
        items = self._items
        if not items:
            return None
        if stamp_ns <= items[0][0]:
            return items[0][1]
        for (t0, p0), (t1, p1) in zip(items, list(items)[1:]):
            if t0 <= stamp_ns <= t1:
                f = (stamp_ns - t0) / (t1 - t0) if t1 > t0 else 1.0
                turn = math.atan2(math.sin(p1.yaw - p0.yaw), math.cos(p1.yaw - p0.yaw))
                return Pose(p0.x + f * (p1.x - p0.x), p0.y + f * (p1.y - p0.y), p0.yaw + f * turn)
        return items[-1][1]


class TargetMotion:
    """The target's walking speed and direction over the floor, from its recent sightings (odometry frame,
    so the robot's own motion is taken out)."""

    def __init__(self, *, window_s: float = 0.6, keep: int = 64) -> None:
        self.window_s = window_s
        self._seen: collections.deque[tuple[float, float, float]] = collections.deque(maxlen=keep)

    def add(self, t: float, point: tuple[float, float]) -> None:
        self._seen.append((t, point[0], point[1]))

    def clear(self) -> None:
        self._seen.clear()

    def _span(self) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
        if len(self._seen) < 2:
            return None
        newest = self._seen[-1]
        old = next((s for s in reversed(self._seen) if newest[0] - s[0] >= self.window_s), self._seen[0])
        return (old, newest) if newest[0] > old[0] else None

    @property
    def last_s(self) -> float:
        """When it was last seen (-inf: never)."""
        return self._seen[-1][0] if self._seen else -math.inf

    def walked(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """Where it was last seen and its velocity (m/s) over the ``window_s`` before, however long ago that
        was — the way it was walking when it went out of sight; None without two sightings."""
        span = self._span()
        if span is None:
            return None
        (t0, x0, y0), (t1, x1, y1) = span
        return (x1, y1), ((x1 - x0) / (t1 - t0), (y1 - y0) / (t1 - t0))

    def speed(self, now: float) -> float:
        """m/s over the last ``window_s`` of sightings; 0 without two of them or once they are stale."""
        span = self._span()
        if span is None or now - span[1][0] > self.window_s:
            return 0.0
        (t0, x0, y0), (t1, x1, y1) = span
        return math.hypot(x1 - x0, y1 - y0) / (t1 - t0)


class Trail:
    """Where the target walked, oldest first, pruned as the robot passes it."""

    def __init__(self, *, spacing_m: float = 0.25, keep: int = 400) -> None:
        self.spacing_m = spacing_m
        self.points: collections.deque[tuple[float, float]] = collections.deque(maxlen=keep)

    def add(self, x: float, y: float) -> None:
        """A sighting of the target (odometry frame). The newest point follows the target; it stays on the
        trail once it is ``spacing_m`` past the point before it."""
        pts = self.points
        if len(pts) >= 2 and math.hypot(x - pts[-2][0], y - pts[-2][1]) < self.spacing_m:
            pts[-1] = (x, y)
        else:
            pts.append((x, y))

    def clear(self) -> None:
        self.points.clear()

    @property
    def last(self) -> tuple[float, float] | None:
        return self.points[-1] if self.points else None

    def prune(self, pose: Pose) -> None:
        """Forget the trail points the robot has passed: those behind it, and those it is already beyond
        measured along the trail's next segment (a long segment where the target was not seen as well)."""
        pts = self.points
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        while len(pts) >= 2:
            (x0, y0), (x1, y1) = pts[0], pts[1]
            behind = c * (x0 - pose.x) + s * (y0 - pose.y) < 0.0
            beyond = (pose.x - x0) * (x1 - x0) + (pose.y - y0) * (y1 - y0) > 0.0
            if not (behind or beyond):
                return
            pts.popleft()

    def aim(self, pose: Pose, lookahead_m: float) -> tuple[float, float] | None:
        """The first trail point at least ``lookahead_m`` from the robot (else the newest point)."""
        for p in self.points:
            if pose.distance(*p) >= lookahead_m:
                return p
        return self.last

    def length_from(self, pose: Pose) -> float:
        """Distance from the robot along the trail to its newest point."""
        if not self.points:
            return math.nan
        pts = list(self.points)
        total = pose.distance(*pts[0])
        for a, b in zip(pts, pts[1:]):
            total += math.hypot(b[0] - a[0], b[1] - a[1])
        return total
