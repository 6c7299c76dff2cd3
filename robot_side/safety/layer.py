"""The safety layer between cmd_vel and the base.

It decides, at every tick of the base loop, what the base may do: the last command when
it is fresh, limited in acceleration and by the LiDAR zones, or a stop with a reason. It
runs on the robot whatever the placement, on the caller's clock (wall clock live,
simulated clock in lockstep). In order of precedence:

1. the e-stop latch (topic ``estop`` or a joystick) stops everything until released;
2. with a LiDAR, no scan for ``scan_timeout_s`` stops everything (the zones are blind);
3. the command watchdog stops everything when cmd_vel goes stale;
4. acceleration limits shape the command (decelerating is allowed faster than speeding up);
5. a return in the stop zone in the direction of travel takes the forward (or backward)
   speed to zero at once — turning in place stays allowed — and one in the slow-down
   zone caps it at ``slow_speed``.

Stops and limits carry their reason; :meth:`SafetyLayer.status` publishes them and
``on_change`` fires whenever the set of active reasons changes, so the robot process
can publish status at once instead of at the next 1 Hz tick.

Finite or nothing: a cmd_vel with a NaN or infinite speed is refused (counted, logged at a
bounded rate) as if it never came, so the watchdog stops the base when only such commands
arrive; a scan with non-finite geometry is refused and does not count as fresh. Whatever
reaches the ramps and zones despite that (defence in depth) cannot reach the base: every
clamp and zone test reads NaN as "stop", and a non-finite output is replaced by a stop.
"""

from __future__ import annotations

import logging
import math
import threading
from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable

from common import messages as m
from common.config.robot import SafetySection
from common.ramps import clamp, ramp
from common.status import OK, WARN
from common.transport import BadInput
from robot_side.safety.estop import EStopLatch
from robot_side.safety.watchdog import CommandWatchdog
from robot_side.safety.zones import Pose2D, ScanMemory, ZoneCheck, check_zones

log = logging.getLogger(__name__)

MAX_RAMP_DT_S = 0.1  # a late tick must not turn into one big step of the command


@dataclass(frozen=True)
class Decision:
    """What the base should do now: drive at (vx, wz), or stop because of ``stop_reason``.

    ``limits`` says why a drive command is smaller than what was asked (LiDAR zones).
    """

    vx: float
    wz: float
    stop_reason: str | None = None
    limits: tuple[str, ...] = ()

    @property
    def stopped(self) -> bool:
        return self.stop_reason is not None

    @property
    def reason(self) -> str | None:
        return self.stop_reason or ("; ".join(self.limits) if self.limits else None)


class SafetyLayer:
    """Gates velocity commands: e-stop, LiDAR freshness, watchdog, acceleration limits, LiDAR zones."""

    def __init__(self, cfg: SafetySection, *, lidar_mount: Pose2D | None = None) -> None:
        self.cfg = cfg
        self.watchdog = CommandWatchdog(cfg.watchdog_s)
        self.estop = EStopLatch()
        self.scans = ScanMemory(lidar_mount) if lidar_mount is not None else None
        self.last_stop_reason: str | None = "no cmd_vel yet"
        self.last_decision = Decision(0.0, 0.0, "not started")
        self.last_zone = ZoneCheck(math.inf, False, False)
        self.stops = 0
        self.counts: Counter[str] = Counter()  # times each kind of stop/limit became active
        self.on_change: Callable[[Decision], None] | None = None
        self._out = (0.0, 0.0)
        self._out_at: float | None = None
        self._kinds: frozenset[str] = frozenset({"watchdog"})  # no cmd_vel yet: the idle state, not a stop
        self._lock = threading.RLock()
        self._gates: list[Callable[[float], str | None]] = []
        self.refused = BadInput(logger=log)  # inputs refused as not finite, per kind ("cmd_vel", "scan")
        self._refused_since_valid = 0  # non-finite cmd_vel since the last valid one (said in the watchdog's reason)

    def add_gate(self, gate: Callable[[float], str | None]) -> None:
        """Add a stop condition checked before the watchdog: ``gate(now_s)`` returns a reason to stop, or None."""
        self._gates.append(gate)

    # -- inputs ----------------------------------------------------------------------------
    def on_cmd_vel(self, vx: float, wz: float, now_s: float) -> bool:
        """Take a velocity command; a non-finite one is refused (counted) and the watchdog does not see it."""
        if not (math.isfinite(vx) and math.isfinite(wz)):
            with self._lock:
                self._refused_since_valid += 1
            self.refused.record("cmd_vel", f"non-finite cmd_vel ({vx!r}, {wz!r}) refused")
            return False
        with self._lock:
            self._refused_since_valid = 0
        self.watchdog.feed(vx, wz, now_s)
        return True

    def on_scan(self, scan_msg: Any, now_s: float) -> bool:
        """A sensor_msgs/LaserScan in the LiDAR frame: a whole revolution or one arc of it (NaN elsewhere).

        A scan whose angles or range limits are not finite is refused (counted) and leaves the memory as it was.
        """
        if self.scans is None:
            return True
        with self._lock:
            try:
                self.scans.update(scan_msg, now_s)
            except ValueError as exc:
                self.refused.record("scan", str(exc))
                return False
        return True

    def on_estop(self, engaged: bool, now_s: float, source: str) -> None:
        """Engage (True) or release (False) the e-stop latch; after a release only a new cmd_vel moves the base."""
        with self._lock:
            if not self.estop.set(engaged, now_s, source):
                return
            if not engaged:
                self.watchdog.reset()
        log.warning("e-stop %s by %s", "ENGAGED" if engaged else "released", source)

    # -- the decision ----------------------------------------------------------------------
    def decide(self, now_s: float) -> Decision:
        with self._lock:
            d, kinds = self._decide(now_s)
            self.last_decision = d
            changed = kinds != self._kinds
            if changed:
                self.counts.update(kinds - self._kinds)
                if d.stopped and not any(k in self._kinds for k in ("estop", "lidar_blind", "watchdog")):
                    self.stops += 1
                self._kinds = kinds
        if changed and self.on_change is not None:
            self.on_change(d)
        return d

    def _decide(self, now_s: float) -> tuple[Decision, frozenset[str]]:
        if self.estop.engaged:
            return self._stop(f"e-stop engaged by {self.estop.source} (release: estop=false or the release button)",
                              now_s), frozenset({"estop"})
        for gate in self._gates:
            reason = gate(now_s)
            if reason is not None:
                return self._stop(reason, now_s), frozenset({"gate"})
        if self.scans is not None:
            last = self.scans.last_scan_s
            if last is None:
                return self._stop("lidar: no scan yet", now_s), frozenset({"lidar_blind"})
            if now_s - last > self.cfg.scan_timeout_s:
                return self._stop(f"lidar: no scan for {now_s - last:.2f} s (limit {self.cfg.scan_timeout_s:.2f} s)",
                                  now_s), frozenset({"lidar_blind"})
        cmd = self.watchdog.command(now_s)
        if cmd is None:
            age = self.watchdog.age(now_s)
            refused = self._refused_since_valid
            reason = ("watchdog: no cmd_vel yet" if age is None and not refused
                      else f"watchdog: no valid cmd_vel yet ({refused} non-finite refused)" if age is None
                      else f"watchdog: no cmd_vel for {age:.2f} s (limit {self.watchdog.timeout_s:.2f} s)" if not refused
                      else f"watchdog: no valid cmd_vel for {age:.2f} s (limit {self.watchdog.timeout_s:.2f} s; "
                           f"{refused} non-finite refused)")
            return self._stop(reason, now_s), frozenset({"watchdog"})
        vx, wz = self._ramped(cmd, now_s)
        if not (math.isfinite(vx) and math.isfinite(wz)):  # cannot happen after on_cmd_vel; never reaches the base
            return self._stop(f"safety: non-finite command ({vx!r}, {wz!r}) refused", now_s), frozenset({"non_finite"})
        limits, kinds = [], set()
        if self.scans is not None:
            direction = _sign(vx) or _sign(cmd[0])  # NaN has no sign: it cannot turn the zones round
            zone = check_zones(*self.scans.points(now_s, self.cfg.scan_timeout_s), direction, self.cfg)
            self.last_zone = zone
            where = "ahead" if direction > 0 else "behind"
            if zone.in_stop and vx != 0.0:  # written so that NaN is stopped too
                vx = 0.0
                limits.append(f"lidar stop zone: obstacle {zone.clearance_m:.2f} m {where} (turning in place allowed)")
                kinds.add("lidar_stop")
            elif zone.in_slow and not abs(vx) <= self.cfg.slow_speed:  # NaN is capped (to 0) too
                vx = clamp(vx, self.cfg.slow_speed)
                limits.append(f"lidar slow zone: obstacle {zone.clearance_m:.2f} m {where}, "
                              f"speed capped at {self.cfg.slow_speed:.2f} m/s")
                kinds.add("lidar_slow")
        self._out = (vx, wz)
        self.last_stop_reason = None
        return Decision(vx, wz, None, tuple(limits)), frozenset(kinds)

    def _ramped(self, cmd: tuple[float, float], now_s: float) -> tuple[float, float]:
        dt = 0.0 if self._out_at is None else min(max(now_s - self._out_at, 0.0), MAX_RAMP_DT_S)
        self._out_at = now_s
        c = self.cfg
        return (ramp(self._out[0], cmd[0], c.accel_linear * dt, c.decel_linear * dt),
                ramp(self._out[1], cmd[1], c.accel_angular * dt, c.accel_angular * dt))

    def _stop(self, reason: str, now_s: float) -> Decision:
        self.last_stop_reason = reason
        self._out, self._out_at = (0.0, 0.0), now_s
        return Decision(0.0, 0.0, reason)

    # -- reporting -------------------------------------------------------------------------
    def status(self) -> Any:
        with self._lock:
            d, zone, kinds = self.last_decision, self.last_zone, self._kinds
            scan_age = (None if self.scans is None or self.scans.last_scan_s is None
                        else self._out_at - self.scans.last_scan_s if self._out_at is not None else None)
            counts = dict(self.counts)
        refused = dict(self.refused.counts)
        idle = d.stop_reason in ("watchdog: no cmd_vel yet", "not started")
        level = WARN if (d.reason and not idle) or refused else OK
        return m.diagnostic_status(
            "robot/safety", level, d.reason or "clear",
            {"stop_reason": d.stop_reason or "", "limits": "; ".join(d.limits), "active": ",".join(sorted(kinds)),
             "vx": d.vx, "wz": d.wz, "estop": "engaged" if self.estop.engaged else "released",
             "estop_source": self.estop.source, "estop_engagements": self.estop.engagements,
             "clearance_m": zone.clearance_m if math.isfinite(zone.clearance_m) else "",
             "scan_age_s": scan_age if scan_age is not None else "", "stops": self.stops,
             "watchdog_trips": self.watchdog.trips, **{f"count:{k}": v for k, v in sorted(counts.items())},
             **{f"refused:{k}": v for k, v in sorted(refused.items())}})


def _sign(v: float) -> int:
    """+1, -1, or 0 for zero and NaN (``math.copysign`` would give -NaN a direction)."""
    return 1 if v > 0.0 else -1 if v < 0.0 else 0
