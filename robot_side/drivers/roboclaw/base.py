"""A differential-drive base behind a RoboClaw, through ``basicmicro`` (the vendor's library).

``drive(vx, wz)`` becomes SpeedM1M2 in encoder counts per second through the
differential-drive kinematics (scaled down together when a wheel would exceed
``max_qpps``, so the robot keeps its curvature); ``update`` sends it and turns the two
encoder counts into odometry. The controller's own serial timeout is set at start, so
the motors stop by themselves if this process dies. Every command is retried and
counted; after ``fault_after`` failed cycles in a row the base stops, reports a fault in
``status()`` and probes the controller until it answers again.
"""

from __future__ import annotations

import logging
import math
import termios
import time
from typing import Any, Callable, TypeVar

import serial
from basicmicro import Basicmicro
from basicmicro.exceptions import BasicmicroError

from common import messages as m
from common.config.robot import BaseSection, RoboClawSection
from common.errors import DeviceError
from common.ramps import clamp
from common.status import ERROR, OK, WARN
from common.transport import BadInput
from robot_side.base import OdomState
from robot_side.base.kinematic import integrate_pose
from robot_side.drivers.roboclaw.packet import ACK, count_delta, to_int32

log = logging.getLogger(__name__)

T = TypeVar("T")


def wheel_speeds(vx: float, wz: float, wheel_base_m: float) -> tuple[float, float]:
    """(left, right) wheel rim speeds in m/s of a differential drive doing (vx, wz)."""
    half = wheel_base_m / 2.0
    return vx - wz * half, vx + wz * half


def wheel_qpps(vx: float, wz: float, cfg: RoboClawSection) -> tuple[int, int]:
    """(left, right) wheel speeds in encoder counts per second, both scaled down if one exceeds ``max_qpps``."""
    per_m = cfg.counts_per_rev / (2.0 * math.pi * cfg.wheel_radius_m)
    left, right = (v * per_m for v in wheel_speeds(vx, wz, cfg.wheel_base_m))
    top = max(abs(left), abs(right))
    if top > cfg.max_qpps:
        left, right = left * cfg.max_qpps / top, right * cfg.max_qpps / top
    return int(round(left)), int(round(right))


def to_channels(left: int, right: int, cfg: RoboClawSection) -> tuple[int, int]:
    """(M1, M2) values of (left, right) wheel values, with the wiring's inversions."""
    left, right = (-left if cfg.invert_left else left), (-right if cfg.invert_right else right)
    return (left, right) if cfg.left_motor == "M1" else (right, left)


def from_channels(m1: int, m2: int, cfg: RoboClawSection) -> tuple[int, int]:
    """(left, right) wheel values of (M1, M2) values."""
    left, right = (m1, m2) if cfg.left_motor == "M1" else (m2, m1)
    return (-left if cfg.invert_left else left), (-right if cfg.invert_right else right)


class _Controller(Basicmicro):
    """basicmicro opens the port with a 1 s read timeout; a RoboClaw answers within ~10 ms, so wait less."""

    def __init__(self, cfg: RoboClawSection) -> None:
        super().__init__(cfg.port, cfg.baud, timeout=0.01, retries=1)
        self._reply_timeout = cfg.reply_timeout_s
        # the library warns on every failed attempt; RoboClawBase counts them and logs at a bounded rate
        logging.getLogger("basicmicro").setLevel(logging.ERROR)

    def Open(self) -> bool:  # noqa: N802 (the library's name)
        ok = super().Open()
        if ok and self._port is not None:
            self._port.timeout = self._reply_timeout
        return ok

    # basicmicro flushes the input before a read but not before a write, and takes any one byte
    # for a write's ACK: the late reply to an attempt that timed out would acknowledge a write
    # the controller never heard (a stop, say). So: flush before every attempt, and want 0xFF.
    def discard_input(self) -> None:
        """Drop bytes nobody asked for (a late reply waiting in the buffer)."""
        if self._port is None:
            return
        try:
            self._port.reset_input_buffer()
        except (serial.SerialException, OSError, termios.error):
            pass  # a port gone away: the command that follows fails, and is counted

    def _writechecksum(self) -> bool:
        """Send the CRC and read the ACK: 0xFF, not a byte of a late reply still on its way."""
        self._writeword(self._crc & 0xFFFF)
        ok, byte = self._readbyte()
        return ok and byte == ACK


class RoboClawBase:
    """:class:`robot_side.base.Base` on a RoboClaw (M1/M2 = the wheels, per ``cfg.left_motor``)."""

    def __init__(self, cfg: RoboClawSection, base_cfg: BaseSection, *, bad_input: BadInput | None = None) -> None:
        self.cfg, self.base_cfg = cfg, base_cfg
        self.bad_input = bad_input or BadInput(logger=log)
        self._ctl = _Controller(cfg)
        self._want = (0, 0)  # left, right QPPS
        self._sent: tuple[int, int] | None = None
        self._sent_at = 0.0
        self._state = OdomState()
        self._enc: tuple[int, int] | None = None  # last (left, right) counts
        self.firmware = ""
        self.battery_v: float | None = None
        self._battery_at = -math.inf
        self.timeout_readback_s: float | None = None
        self.retries = 0
        self.failures = 0
        self.consecutive_failures = 0
        self.faults = 0
        self.recoveries = 0
        self.fault: str | None = None
        self._probe_at = 0.0
        self._open()

    # -- start-up --------------------------------------------------------------------------
    def _open(self) -> None:
        if not self._ctl.Open():
            raise DeviceError(f"RoboClaw: cannot open {self.cfg.port} at {self.cfg.baud} baud")
        self._configure()

    def _configure(self) -> None:
        """Set the serial timeout and take the encoder baseline; DeviceError if the controller does not answer."""
        addr = self.cfg.address
        version = self._call(self._ctl.ReadVersion, addr)
        if version is None:
            raise DeviceError(f"RoboClaw at 0x{addr:02X} on {self.cfg.port} does not answer (address, baud rate?)")
        self.firmware = version[1].strip()
        if self._call(self._ctl.SetTimeout, addr, self.cfg.serial_timeout_s) is None:
            raise DeviceError(f"RoboClaw on {self.cfg.port}: SetTimeout was not acknowledged")
        readback = self._call(self._ctl.GetTimeout, addr)
        self.timeout_readback_s = readback[1] if readback is not None else None
        if self.timeout_readback_s is not None and abs(self.timeout_readback_s - self.cfg.serial_timeout_s) > 0.051:
            raise DeviceError(f"RoboClaw on {self.cfg.port}: serial timeout reads back {self.timeout_readback_s} s, "
                              f"set {self.cfg.serial_timeout_s} s")
        self._enc = self._read_encoders()
        if self._enc is None:
            raise DeviceError(f"RoboClaw on {self.cfg.port}: encoders do not answer")
        self._sent = None
        self._read_battery(time.monotonic())
        log.info("RoboClaw %s at 0x%02X on %s: serial timeout %.1f s, battery %s V", self.firmware, addr,
                 self.cfg.port, self.cfg.serial_timeout_s, self.battery_v)

    # -- the Base protocol -----------------------------------------------------------------
    def drive(self, vx: float, wz: float) -> None:
        """Wheel speeds for (vx, wz) within the base's limits; a non-finite speed stops the wheels (counted)."""
        if not (math.isfinite(vx) and math.isfinite(wz)):
            self.bad_input.record("drive", f"non-finite drive({vx!r}, {wz!r}): wheels stopped")
            self._want = (0, 0)
            return
        b = self.base_cfg
        self._want = wheel_qpps(clamp(vx, b.max_linear), clamp(wz, b.max_angular), self.cfg)

    def stop(self) -> None:
        self._want = (0, 0)

    @property
    def commanded_qpps(self) -> tuple[int, int]:
        """(left, right) wheel speeds the base wants, in counts per second."""
        return self._want

    def update(self, dt: float) -> OdomState:
        now = time.monotonic()
        if self.fault is not None:
            self._probe(now)
            return self._state
        ok = self._send_speeds(now)
        enc = self._read_encoders()
        speeds = self._read_speeds()
        ok = ok and enc is not None and speeds is not None
        if enc is not None and self._enc is not None:
            self._integrate(enc, speeds)
        if enc is not None:
            self._enc = enc
        if now - self._battery_at >= self.cfg.battery_period_s:
            self._read_battery(now)
        self.consecutive_failures = 0 if ok else self.consecutive_failures + 1
        if self.consecutive_failures >= self.cfg.fault_after:
            self._enter_fault(now)
        return self._state

    def close(self) -> None:
        try:
            if self._ctl.is_connected:
                self._call(self._ctl.SpeedM1M2, self.cfg.address, 0, 0)
        finally:
            self._ctl.close()

    # -- cycle parts -----------------------------------------------------------------------
    def _send_speeds(self, now: float) -> bool:
        """SpeedM1M2 when the wanted speeds changed (or every 0.1 s, so a lost packet does not linger)."""
        if self._sent == self._want and now - self._sent_at < 0.1:
            return True
        m1, m2 = to_channels(*self._want, self.cfg)
        if self._call(self._ctl.SpeedM1M2, self.cfg.address, m1, m2) is not None:
            self._sent, self._sent_at = self._want, now
            return True
        self._sent = None
        return False

    def _read_encoders(self) -> tuple[int, int] | None:
        # GetEncoders (78) latches both counters at one instant. Two reads (ReadEncM1, ReadEncM2) are
        # a packet time apart — longer when the host is busy — and that skew between the wheels turns
        # into a heading error that odometry keeps for ever.
        enc = self._call(self._ctl.GetEncoders, self.cfg.address)
        if enc is None:
            return None
        return from_channels(to_int32(enc[1]), to_int32(enc[2]), self.cfg)

    def _read_speeds(self) -> tuple[int, int] | None:
        s1 = self._call(self._ctl.ReadSpeedM1, self.cfg.address)
        s2 = self._call(self._ctl.ReadSpeedM2, self.cfg.address)
        if s1 is None or s2 is None:
            return None
        return from_channels(to_int32(s1[1]), to_int32(s2[1]), self.cfg)

    def _read_battery(self, now: float) -> None:
        self._battery_at = now
        volts = self._call(self._ctl.ReadMainBatteryVoltage, self.cfg.address)
        if volts is not None:
            self.battery_v = volts[1] / 10.0

    def _integrate(self, enc: tuple[int, int], speeds: tuple[int, int] | None) -> None:
        assert self._enc is not None
        per_count = 2.0 * math.pi * self.cfg.wheel_radius_m / self.cfg.counts_per_rev
        dl = count_delta(enc[0], self._enc[0]) * per_count
        dr = count_delta(enc[1], self._enc[1]) * per_count
        s = self._state
        x, y, yaw = integrate_pose(s.x, s.y, s.yaw, (dl + dr) / 2.0, (dr - dl) / self.cfg.wheel_base_m, 1.0)
        if speeds is not None:
            vl, vr = speeds[0] * per_count, speeds[1] * per_count
            vx, wz = (vl + vr) / 2.0, (vr - vl) / self.cfg.wheel_base_m
        else:
            vx, wz = s.vx, s.wz
        self._state = OdomState(x, y, yaw, vx, wz)

    def _call(self, fn: Callable[..., T], *args: Any) -> T | None:
        """``fn(*args)`` with up to ``retries`` attempts: its result, or None when every attempt failed (counted)."""
        for attempt in range(self.cfg.retries):
            if attempt:
                self.retries += 1
            try:
                self._ctl.discard_input()
                result = fn(*args)
            except (BasicmicroError, serial.SerialException, OSError, ValueError) as exc:
                log.debug("RoboClaw %s attempt %d failed: %s", fn.__name__, attempt + 1, exc)
                continue
            if result is True or (isinstance(result, tuple) and result and result[0]):
                return result
        self.failures += 1
        self.bad_input.record(self.cfg.port, f"{fn.__name__} unanswered after {self.cfg.retries} attempt(s)")
        return None

    # -- faults ----------------------------------------------------------------------------
    def _enter_fault(self, now: float) -> None:
        self.faults += 1
        self.fault = f"{self.consecutive_failures} failed control cycles in a row"
        log.error("RoboClaw on %s: %s; stopping (the controller's %.1f s serial timeout stops the motors if it "
                  "cannot hear us)", self.cfg.port, self.fault, self.cfg.serial_timeout_s)
        self._want = (0, 0)
        self._call(self._ctl.SpeedM1M2, self.cfg.address, 0, 0)
        self._state = OdomState(self._state.x, self._state.y, self._state.yaw, 0.0, 0.0)
        self._probe_at = now + self.cfg.recover_period_s

    def _probe(self, now: float) -> None:
        if now < self._probe_at:
            return
        self._probe_at = now + self.cfg.recover_period_s
        try:
            if not self._ctl.is_connected:
                self._ctl.reconnect()
            self._configure()
        except DeviceError as exc:
            log.debug("RoboClaw still unavailable: %s", exc)
            return
        self.fault = None
        self.consecutive_failures = 0
        self._want = (0, 0)
        self.recoveries += 1
        log.info("RoboClaw on %s answers again", self.cfg.port)

    def status(self) -> Any:
        low = self.battery_v is not None and self.battery_v < self.cfg.battery_low_v
        level = ERROR if self.fault else (WARN if low or self.consecutive_failures else OK)
        msg = (f"fault: {self.fault}" if self.fault else
               f"battery low: {self.battery_v:.1f} V" if low else "ok")
        return m.diagnostic_status(
            "robot/roboclaw", level, msg,
            {"port": self.cfg.port, "address": f"0x{self.cfg.address:02X}", "firmware": self.firmware,
             "battery_v": self.battery_v if self.battery_v is not None else "",
             "serial_timeout_s": self.timeout_readback_s if self.timeout_readback_s is not None else "",
             "qpps_left": self._want[0], "qpps_right": self._want[1],
             "enc_left": self._enc[0] if self._enc else "", "enc_right": self._enc[1] if self._enc else "",
             "retries": self.retries, "failures": self.failures, "consecutive_failures": self.consecutive_failures,
             "faults": self.faults, "recoveries": self.recoveries,
             "refused_drive": self.bad_input.counts.get("drive", 0)},
            hardware_id=self.firmware)
