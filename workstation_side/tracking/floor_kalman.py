"""A constant-velocity Kalman filter of a person on the floor: position and velocity in metres, time in seconds.

State ``(x, y, vx, vy)`` in the odometry frame. Between frames the velocity takes white-acceleration noise
of ``accel_sigma`` (m/s²), so a person unseen for t seconds has a position uncertainty growing like t^1.5:
where they could be by now, which is what a coasting track's gate must cover. Measurements are floor
positions with their own covariances (:mod:`common.floor`).
"""

from __future__ import annotations

import functools

import numpy as np

_H = np.eye(2, 4)


@functools.lru_cache(maxsize=64)
def _transition(dt: float, accel_sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """The constant-velocity transition over ``dt`` and its white-acceleration noise (frame periods repeat)."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    q = accel_sigma ** 2
    qm = np.zeros((4, 4))
    qm[:2, :2] = np.eye(2) * q * dt ** 3 / 3.0
    qm[:2, 2:] = qm[2:, :2] = np.eye(2) * q * dt ** 2 / 2.0
    qm[2:, 2:] = np.eye(2) * q * dt
    f.flags.writeable = qm.flags.writeable = False
    return f, qm


class FloorKalman:
    """One person's floor state."""

    def __init__(self, xy: np.ndarray, cov: np.ndarray, *, accel_sigma: float, speed_sigma: float,
                 max_speed: float) -> None:
        self.x = np.concatenate([np.asarray(xy, dtype=np.float64), np.zeros(2)])
        self.P = np.zeros((4, 4))
        self.P[:2, :2] = cov
        self.P[2:, 2:] = np.eye(2) * speed_sigma ** 2
        self.accel_sigma, self.max_speed = accel_sigma, max_speed

    def predict(self, dt: float) -> None:
        if dt <= 0.0:
            return
        f, q = _transition(dt, self.accel_sigma)
        self.x = f @ self.x
        self.P = f @ self.P @ f.T + q

    def update(self, xy: np.ndarray, cov: np.ndarray) -> None:
        s = self.P[:2, :2] + cov
        gain = np.linalg.solve(s, self.P[:2, :]).T          # P Hᵀ S⁻¹
        self.x = self.x + gain @ (np.asarray(xy, dtype=np.float64) - self.x[:2])
        self.P = (np.eye(4) - gain @ _H) @ self.P
        self.P = (self.P + self.P.T) / 2.0
        speed = float(np.hypot(self.x[2], self.x[3]))
        if speed > self.max_speed:
            self.x[2:] *= self.max_speed / speed

    @property
    def xy(self) -> np.ndarray:
        return self.x[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[2:].copy()

    @property
    def cov(self) -> np.ndarray:
        return self.P[:2, :2].copy()
