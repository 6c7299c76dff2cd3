"""The base loop: at a fixed rate, ask safety what to do, drive the base, publish odometry and tf."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable

from common import keys
from common import messages as m
from common.config.robot import BaseSection
from common.ros.frames import RobotFrames, odom_transform
from common.status import OK, WARN
from common.transport import Wire
from robot_side.base import Base, OdomState
from robot_side.base.covariance import OdometryCovariance
from robot_side.safety.layer import Decision, SafetyLayer

log = logging.getLogger(__name__)


class BaseLoop:
    """Runs the base at ``rate_hz`` on the monotonic clock and publishes ``odom`` and ``tf`` (odom → base_link).

    ``frames`` names them (default: ``base.odom_frame``/``base.base_frame`` unprefixed); ``covariance``
    follows the base's dead-reckoning uncertainty (default: zero covariances, unknown); ``clock_ns`` stamps
    odometry (default: the wall clock). Safety runs on the monotonic clock whatever stamps the odometry.
    """

    def __init__(self, wire: Wire, base: Base, safety: SafetyLayer, cfg: BaseSection, *,
                 frames: RobotFrames | None = None, covariance: OdometryCovariance | None = None,
                 clock_ns: Callable[[], int] = m.now_ns) -> None:
        self._wire, self._base, self._safety, self._cfg = wire, base, safety, cfg
        self._clock_ns = clock_ns  # odometry's stamps (a paced simulator's world clock)
        self._frames = frames or RobotFrames(cfg.odom_frame, cfg.base_frame, "", "", "", "")
        self.covariance = covariance
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="base", daemon=True)
        self.state = OdomState()
        self.decision = Decision(0.0, 0.0, "not started")
        self._logged_reason: str | None = None

    def start(self) -> "BaseLoop":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._base.close()

    def tick(self, now_s: float, dt: float) -> OdomState:
        """One control step (the lockstep runner calls this on its own clock)."""
        d = self._safety.decide(now_s)
        if d.stopped:
            self._base.stop()
        else:
            self._base.drive(d.vx, d.wz)
        self.decision = d
        if d.stop_reason != self._logged_reason and (d.stop_reason is None) != (self._logged_reason is None):
            if d.stop_reason:
                log.info("base stopped: %s", d.stop_reason)
            else:
                log.info("base driving")
            self._logged_reason = d.stop_reason
        before, self.state = self.state, self._base.update(dt)
        if self.covariance is not None:
            self.covariance.step(before, self.state)
        return self.state

    def publish_odometry(self, stamp_ns: int) -> None:
        """``odom`` and the matching ``tf`` (odom → base_link), both stamped ``stamp_ns``."""
        s, f, cov = self.state, self._frames, self.covariance
        self._wire.publish(keys.ODOM, m.odometry(
            stamp_ns, f.odom, f.base, s.x, s.y, s.yaw, s.vx, s.wz,
            pose_covariance=cov.pose_covariance() if cov is not None else None,
            twist_covariance=cov.twist_covariance(s.vx, s.wz) if cov is not None else None))
        self._wire.publish(keys.TF, m.tf_message([odom_transform(f, stamp_ns, s.x, s.y, s.yaw)]))

    def _run(self) -> None:
        period = 1.0 / self._cfg.rate_hz
        odom_every = max(1, round(self._cfg.rate_hz / self._cfg.odom_rate_hz))
        last = time.monotonic()
        n = 0
        while not self._stop.is_set():
            now = time.monotonic()
            self.tick(now, now - last)
            last = now
            n += 1
            if n % odom_every == 0:
                self.publish_odometry(self._clock_ns())
            self._stop.wait(max(0.0, period - (time.monotonic() - now)))

    def status(self) -> Any:
        s, d = self.state, self.decision
        return m.diagnostic_status(
            "robot/base", WARN if d.stopped and d.stop_reason and "yet" not in d.stop_reason else OK,
            f"stopped: {d.stop_reason}" if d.stopped else "driving",
            {"x": s.x, "y": s.y, "yaw": s.yaw, "vx": s.vx, "wz": s.wz, "stop_reason": d.stop_reason or "",
             "stops": self._safety.stops})
