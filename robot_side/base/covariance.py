"""How uncertain the odometry of a differential-drive base is (nav_msgs/Odometry covariances).

Each wheel's travelled distance is off by a random walk: variance ``σ₁²·|d|`` after ``d``
metres (slip, tyre wear; ``σ₁ = base.odom_wheel_sigma_m`` after one metre), plus the encoder's
quantisation. Per control step the two wheels' distances ``d_r = Δs + Δθ·b/2`` and
``d_l = Δs − Δθ·b/2`` (``b`` = ``roboclaw.wheel_base_m``) give the covariance of the step
``(Δs, Δθ)``, which is propagated through the pose update (first order), so the pose
covariance grows with the distance driven and its shape follows the path (heading error
turns into sideways error). The twist covariance is that of speeds measured over one
odometry period. The planar base cannot move in z, roll or pitch: those get a tiny variance.
"""

from __future__ import annotations

import math

import numpy as np

from common.config.robot import BaseSection, RoboClawSection
from robot_side.base import OdomState

PLANAR_VARIANCE = 1e-9  # z, roll, pitch (and vy, vz, wx, wy): fixed by the floor and the wheels
_X, _Y, _YAW = 0, 1, 5  # rows of x, y and yaw in ROS's 6x6 (x, y, z, roll, pitch, yaw)


class OdometryCovariance:
    """Accumulates the pose covariance of dead reckoning, step by step."""

    def __init__(self, base: BaseSection, wheels: RoboClawSection) -> None:
        self._k = base.odom_wheel_sigma_m ** 2  # m² of wheel-distance variance per metre travelled
        self._b = wheels.wheel_base_m
        resolution = 2.0 * math.pi * wheels.wheel_radius_m / wheels.counts_per_rev  # metres per encoder count
        self._quantum = resolution ** 2 / 12.0  # variance of one reading of a wheel's position
        self._period = 1.0 / base.odom_rate_hz
        self.pose = np.zeros((3, 3))  # x, y, yaw

    def _step_covariance(self, ds: float, dtheta: float) -> np.ndarray:
        """Covariance of one step's (Δs, Δθ) from the two wheels' distances."""
        half = dtheta * self._b / 2.0
        var_r = self._k * abs(ds + half) + 2.0 * self._quantum  # two readings per difference
        var_l = self._k * abs(ds - half) + 2.0 * self._quantum
        j = np.array([[0.5, 0.5], [1.0 / self._b, -1.0 / self._b]])
        return j @ np.diag([var_r, var_l]) @ j.T

    def step(self, before: OdomState, after: OdomState) -> None:
        """Propagate through the move from ``before`` to ``after`` (one control step)."""
        dtheta = math.remainder(after.yaw - before.yaw, 2.0 * math.pi)
        heading = before.yaw + dtheta / 2.0
        ds = (after.x - before.x) * math.cos(heading) + (after.y - before.y) * math.sin(heading)
        if ds == 0.0 and dtheta == 0.0:
            return
        c, s = math.cos(heading), math.sin(heading)
        f = np.array([[1.0, 0.0, -ds * s], [0.0, 1.0, ds * c], [0.0, 0.0, 1.0]])
        g = np.array([[c, -ds * s / 2.0], [s, ds * c / 2.0], [0.0, 1.0]])
        self.pose = f @ self.pose @ f.T + g @ self._step_covariance(ds, dtheta) @ g.T

    def pose_covariance(self) -> np.ndarray:
        """The 6x6 pose covariance, row-major (x, y, z, roll, pitch, yaw)."""
        return _embed(self.pose)

    def twist_covariance(self, vx: float, wz: float) -> np.ndarray:
        """The 6x6 twist covariance of speeds measured over one odometry period."""
        t = self._period
        half = wz * self._b / 2.0
        # Speed = distance over the period: a wheel's distance variance over t, divided by t².
        var_r = (self._k * abs(vx + half) * t + 2.0 * self._quantum) / t ** 2
        var_l = (self._k * abs(vx - half) * t + 2.0 * self._quantum) / t ** 2
        j = np.array([[0.5, 0.5], [1.0 / self._b, -1.0 / self._b]])
        vw = j @ np.diag([var_r, var_l]) @ j.T  # (vx, wz)
        out = np.diag(np.full(6, PLANAR_VARIANCE))
        out[_X, _X], out[_YAW, _YAW] = vw[0, 0], vw[1, 1]
        out[_X, _YAW] = out[_YAW, _X] = vw[0, 1]
        return out


def _embed(planar: np.ndarray) -> np.ndarray:
    out = np.diag(np.full(6, PLANAR_VARIANCE))
    idx = [_X, _Y, _YAW]
    out[np.ix_(idx, idx)] = planar + np.diag(np.full(3, PLANAR_VARIANCE))  # never singular at the start
    return out
