"""A constant-velocity Kalman filter on a box's centre and size, one per track.

State ``(cx, cy, w, h, vcx, vcy, vw, vh)`` in pixels and pixels per frame. Noise is
proportional to the box's width and height (as in DeepSORT/BoT-SORT), so a near person with
a big box and a far one with a small box are filtered alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_F = np.eye(8)
_F[:4, 4:] = np.eye(4)          # x_k+1 = x_k + v_k (one frame)
_H = np.eye(4, 8)               # a detection measures centre and size


@dataclass(frozen=True)
class KalmanNoise:
    """Standard deviations relative to the box size (see ``[tracker]`` in the config)."""

    position: float
    velocity: float
    measurement: float


def box_to_cxcywh(box: np.ndarray) -> np.ndarray:
    b = np.asarray(box, dtype=np.float64)
    return np.array([(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0, b[2] - b[0], b[3] - b[1]])


def cxcywh_to_box(z: np.ndarray) -> np.ndarray:
    w, h = max(z[2], 1.0), max(z[3], 1.0)
    return np.array([z[0] - w / 2.0, z[1] - h / 2.0, z[0] + w / 2.0, z[1] + h / 2.0])


class BoxKalman:
    """Predicts where a box will be next frame and folds in each matched detection."""

    def __init__(self, box: np.ndarray, noise: KalmanNoise) -> None:
        self.noise = noise
        z = box_to_cxcywh(box)
        self.x = np.concatenate([z, np.zeros(4)])
        scale = self._scale(z)
        std = np.concatenate([2.0 * noise.position * scale, 10.0 * noise.velocity * scale])
        self.P = np.diag(std ** 2)

    @staticmethod
    def _scale(z: np.ndarray) -> np.ndarray:
        w, h = max(z[2], 1.0), max(z[3], 1.0)
        return np.array([w, h, w, h])

    def predict(self) -> None:
        scale = self._scale(self.x[:4])
        q = np.concatenate([self.noise.position * scale, self.noise.velocity * scale]) ** 2
        self.x = _F @ self.x
        self.P = _F @ self.P @ _F.T + np.diag(q)

    @staticmethod
    def predict_all(filters: "list[BoxKalman]") -> np.ndarray:
        """:meth:`predict` for every filter in one pass (all share one noise model); their boxes (K, 4)."""
        if not filters:
            return np.zeros((0, 4))
        noise = filters[0].noise
        x = np.stack([f.x for f in filters])                       # (K, 8)
        p = np.stack([f.P for f in filters])                       # (K, 8, 8)
        wh = np.maximum(x[:, 2:4], 1.0)
        scale = np.concatenate([wh, wh], axis=1)
        q = np.concatenate([noise.position * scale, noise.velocity * scale], axis=1) ** 2
        x = x @ _F.T
        p = _F @ p @ _F.T
        p[:, np.arange(8), np.arange(8)] += q
        for k, f in enumerate(filters):
            f.x, f.P = x[k], p[k]
        w, h = np.maximum(x[:, 2], 1.0), np.maximum(x[:, 3], 1.0)
        return np.stack([x[:, 0] - w / 2.0, x[:, 1] - h / 2.0, x[:, 0] + w / 2.0, x[:, 1] + h / 2.0], axis=1)

    def update(self, box: np.ndarray) -> None:
        """One filter's update (the image tracker's; :meth:`update_all` does many at once)."""
        z = box_to_cxcywh(box)
        r = np.diag((self.noise.measurement * self._scale(self.x[:4])) ** 2)
        s = _H @ self.P @ _H.T + r
        gain = np.linalg.solve(s, _H @ self.P).T          # P Hᵀ S⁻¹ (S symmetric)
        self.x = self.x + gain @ (z - _H @ self.x)
        self.P = (np.eye(8) - gain @ _H) @ self.P

    @staticmethod
    def update_all(filters: "list[BoxKalman]", boxes: np.ndarray) -> None:
        """Fold box ``boxes[k]`` into ``filters[k]``, all in one pass: one batched solve, not one per filter
        (the filters are independent; the result is each one's own update). All share one noise model."""
        if not filters:
            return
        noise = filters[0].noise
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        z = np.stack([(b[:, 0] + b[:, 2]) / 2.0, (b[:, 1] + b[:, 3]) / 2.0, b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], 1)
        x = np.stack([f.x for f in filters])                       # (K, 8)
        p = np.stack([f.P for f in filters])                       # (K, 8, 8)
        wh = np.maximum(x[:, 2:4], 1.0)
        r = (noise.measurement * np.concatenate([wh, wh], axis=1)) ** 2
        hp = p[:, :4, :]                                            # H P: H picks centre and size
        s = hp[:, :, :4].copy()
        s[:, np.arange(4), np.arange(4)] += r                       # H P Hᵀ + R
        gain = np.linalg.solve(s, hp).transpose(0, 2, 1)            # P Hᵀ S⁻¹ (S symmetric), (K, 8, 4)
        x = x + np.einsum("kij,kj->ki", gain, z - x[:, :4])
        p = p - gain @ hp                                           # (I − K H) P
        for k, f in enumerate(filters):
            f.x, f.P = x[k], p[k]

    @property
    def box(self) -> np.ndarray:
        """The filtered box as (u_min, v_min, u_max, v_max)."""
        return cxcywh_to_box(self.x[:4])

    @property
    def velocity(self) -> np.ndarray:
        """Centre velocity (du, dv) in pixels per frame."""
        return self.x[4:6].copy()
