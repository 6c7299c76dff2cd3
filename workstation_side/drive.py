"""``heeler drive``: publish a constant cmd_vel for a while, then stop (a manual check of a robot).

A module of its own, importing only the transport: a command a user starts by hand, often with no robot
up yet, should start and stop quickly (the workstation's detector and tracker are not needed here).
"""

from __future__ import annotations

import logging
import time

from common import keys
from common import messages as m
from common.config import HeelerConfig
from common.transport import Wire

log = logging.getLogger(__name__)


def drive(cfg: HeelerConfig, vx: float, wz: float, duration_s: float, *, rate_hz: float = 20.0,
          resume: bool = False) -> int:
    """Publish cmd_vel (vx, wz) at ``rate_hz`` for ``duration_s``, then a zero command; returns messages sent.

    ``resume`` first publishes a manual Resume: it clears the robot's link-loss latch (an operator's decision).
    """
    wire = Wire.open(cfg, "workstation")
    try:
        wire.announce("drive")
        pub = wire.publisher(keys.CMD_VEL)
        deadline = time.monotonic() + 3.0
        while not pub.has_subscribers and time.monotonic() < deadline:
            time.sleep(0.02)  # wait for the robot's subscription to be known
        if not pub.has_subscribers:
            log.warning("no robot is subscribed to %s yet; sending anyway", pub.key)
        if resume:
            wire.publish(keys.RESUME, m.resume(m.now_ns(), m.RESUME_MANUAL, time.time_ns()))
        pub.publish(m.twist(vx, wz))  # the first put may wait for routes; time the run from after it
        sent = 1
        period = 1.0 / rate_hz
        start = time.monotonic()
        while time.monotonic() - start < duration_s - 1e-9:
            time.sleep(max(0.0, start + sent * period - time.monotonic()))
            if time.monotonic() - start >= duration_s:
                break
            pub.publish(m.twist(vx, wz))
            sent += 1
        for _ in range(3):
            pub.publish(m.twist(0.0, 0.0))
        return sent
    finally:
        wire.close()
