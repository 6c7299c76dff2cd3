"""A kinematic differential-drive base: the base when no hardware is configured."""

from __future__ import annotations

import math

from common.config.robot import BaseSection
from common.ramps import approach, clamp
from robot_side.base import OdomState


class VelocityRamp:
    """The wanted twist, clamped to the speed limits, and how the actual speed follows it.

    Normal changes follow the acceleration limits; after ``stop()`` the speed falls at
    ``stop_decel`` (a safety stop). Shared by every simulated body (kinematic base, sim robot).
    A non-finite speed is no command: ``drive`` then brakes as ``stop()`` does, and counts it.
    """

    def __init__(self, cfg: BaseSection) -> None:
        self._cfg = cfg
        self.want = (0.0, 0.0)
        self.braking = False
        self.refused = 0  # drive() calls with a non-finite speed

    def drive(self, vx: float, wz: float) -> None:
        if not (math.isfinite(vx) and math.isfinite(wz)):
            self.refused += 1
            self.stop()
            return
        c = self._cfg
        self.want = (clamp(vx, c.max_linear), clamp(wz, c.max_angular))
        self.braking = False

    def stop(self) -> None:
        self.want = (0.0, 0.0)
        self.braking = True

    def step(self, vx: float, wz: float, dt: float) -> tuple[float, float]:
        """The speeds after ``dt`` seconds, starting from (vx, wz)."""
        c = self._cfg
        lin_acc = c.stop_decel if self.braking else c.accel_linear
        ang_acc = c.stop_decel / 0.25 if self.braking else c.accel_angular  # rad/s² for a 0.25 m half track
        return approach(vx, self.want[0], lin_acc * dt), approach(wz, self.want[1], ang_acc * dt)


class KinematicBase:
    """Integrates the commanded twist with speed and acceleration limits (exact arcs).

    ``stop()`` brakes at ``stop_decel`` instead of the normal acceleration limit, so a
    safety stop from full speed takes ``max_linear / stop_decel`` seconds.
    """

    def __init__(self, cfg: BaseSection, *, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        self._ramp = VelocityRamp(cfg)
        self._state = OdomState(x, y, yaw)

    def drive(self, vx: float, wz: float) -> None:
        self._ramp.drive(vx, wz)

    def stop(self) -> None:
        self._ramp.stop()

    @property
    def state(self) -> OdomState:
        return self._state

    def update(self, dt: float) -> OdomState:
        s = self._state
        vx, wz = self._ramp.step(s.vx, s.wz, dt)
        x, y, yaw = integrate_pose(s.x, s.y, s.yaw, vx, wz, dt)
        self._state = OdomState(x, y, yaw, vx, wz)
        return self._state

    def close(self) -> None:
        self.stop()


def integrate_pose(x: float, y: float, yaw: float, vx: float, wz: float, dt: float) -> tuple[float, float, float]:
    """Pose after driving at (vx, wz) for dt: an exact circular arc (a line when wz = 0)."""
    if abs(wz) < 1e-9:
        return x + vx * dt * math.cos(yaw), y + vx * dt * math.sin(yaw), yaw
    new_yaw = yaw + wz * dt
    r = vx / wz
    return (x + r * (math.sin(new_yaw) - math.sin(yaw)),
            y - r * (math.cos(new_yaw) - math.cos(yaw)),
            math.atan2(math.sin(new_yaw), math.cos(new_yaw)))
