"""A constant-velocity Kalman filter of a person on the floor: position and velocity in metres, time in seconds.

State ``(x, y, vx, vy)`` in the odometry frame. Between frames the velocity takes white-acceleration noise
of ``accel_sigma`` (m/s²), so a person unseen for t seconds has a position uncertainty growing like t^1.5:
where they could be by now, which is what a coasting track's gate must cover. Measurements are floor
positions with their own covariances (:mod:`common.floor`).
"""

from __future__ import annotations

import functools

import numpy as np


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

    @staticmethod
    def predict_all(filters: "list[FloorKalman]", dt: float) -> None:
        """:meth:`predict` for every filter in one pass (all share ``accel_sigma``: one tracker's)."""
        if dt <= 0.0 or not filters:
            return
        f, q = _transition(dt, filters[0].accel_sigma)
        x = np.stack([k.x for k in filters]) @ f.T
        p = f @ np.stack([k.P for k in filters]) @ f.T + q
        for k, kf in enumerate(filters):
            kf.x, kf.P = x[k], p[k]

    def update(self, xy: np.ndarray, cov: np.ndarray) -> None:
        FloorKalman.update_all([self], np.asarray(xy, dtype=np.float64).reshape(1, 2),
                               np.asarray(cov, dtype=np.float64).reshape(1, 2, 2))

    @staticmethod
    def update_all(filters: "list[FloorKalman]", xy: np.ndarray, cov: np.ndarray) -> None:
        """Fold position ``xy[k]`` (covariance ``cov[k]``) into ``filters[k]``, all in one pass (the filters
        are independent: the result is each one's own update)."""
        if not filters:
            return
        x = np.stack([f.x for f in filters])                        # (K, 4)
        p = np.stack([f.P for f in filters])                        # (K, 4, 4)
        s = p[:, :2, :2] + cov
        a, b, c, d = s[:, 0, 0], s[:, 0, 1], s[:, 1, 0], s[:, 1, 1]
        s_inv = np.stack([np.stack([d, -b], 1), np.stack([-c, a], 1)], 1) / (a * d - b * c)[:, None, None]
        hp = p[:, :2, :]                                            # H P
        gain = (s_inv @ hp).transpose(0, 2, 1)                      # P Hᵀ S⁻¹, (K, 4, 2)
        x = x + np.einsum("kij,kj->ki", gain, xy - x[:, :2])
        p = p - gain @ hp                                           # (I − K H) P
        p = (p + p.transpose(0, 2, 1)) / 2.0
        speed = np.hypot(x[:, 2], x[:, 3])
        for k, f in enumerate(filters):
            f.x, f.P = x[k], p[k]
            if speed[k] > f.max_speed:
                f.x[2:] *= f.max_speed / speed[k]

    @property
    def xy(self) -> np.ndarray:
        return self.x[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[2:].copy()

    @property
    def cov(self) -> np.ndarray:
        return self.P[:2, :2].copy()
