"""What the operator's side knows of the following: the latest target verdict, detections and odometry.

A stage of every workstation pipeline, whatever the placement: with perception on the robot these
are the only messages that cross the network to the workstation (no images).
"""

from __future__ import annotations

import collections
import math
from typing import Any, Iterable

from common import keys
from common import messages as m
from common.stage import Output
from common.status import OK, WARN
from workstation_side.perception.messages import state_name


class FollowMonitor:
    """Stage: keeps the latest TargetState, counts detections and odometry, and reports them in status."""

    name = "monitor"
    inputs = (keys.TARGET, keys.DETECTIONS, keys.ODOM)
    outputs = ()

    def __init__(self, *, window_s: float = 2.0, status_name: str = "workstation/follow") -> None:
        self.status_name = status_name
        self.target: Any = None
        self.targets = 0
        self.detections = 0
        self.odom: Any = None
        self._window_ns = int(window_s * 1e9)
        self._stamps: collections.deque[int] = collections.deque()

    def handle(self, topic: Any, msg: Any, now_ns: int) -> Iterable[Output]:
        if topic.name == keys.TARGET.name:
            self.target = msg
            self.targets += 1
            self._stamps.append(now_ns)
            while self._stamps and now_ns - self._stamps[0] > self._window_ns:
                self._stamps.popleft()
        elif topic.name == keys.DETECTIONS.name:
            self.detections += 1
        else:
            self.odom = msg
        return ()

    @property
    def rate_hz(self) -> float:
        """Target verdicts per second over the last window."""
        s = self._stamps
        return (len(s) - 1) / ((s[-1] - s[0]) / 1e9) if len(s) > 1 and s[-1] > s[0] else 0.0

    def line(self) -> str:
        t = self.target
        if t is None:
            return "no target verdict yet"
        d = float(t.distance_m)
        dist = f"{d:.2f} m" if math.isfinite(d) else "-"
        return (f"{state_name(t)} track {t.track_id} at {dist}, {math.degrees(t.angle_rad):+.0f}°, "
                f"{len(t.people)} people, frame {t.frame}, {self.rate_hz:.1f} Hz")

    def status(self) -> Any:
        t = self.target
        state = state_name(t) if t is not None else "none"
        values = {"state": state, "track_id": t.track_id if t is not None else -1,
                  "distance_m": float(t.distance_m) if t is not None else "", "frame": t.frame if t is not None else 0,
                  "targets": self.targets, "target_hz": self.rate_hz, "detections": self.detections}
        return m.diagnostic_status(self.status_name, WARN if state == "lost" else OK, self.line(), values)
