"""The simulated camera's viewpoint: level, at a height, looking along a horizontal direction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CameraPose:
    """A level camera at (x, y, height) looking along ``fwd`` (world, horizontal unit vector)."""

    x: float
    y: float
    height: float
    fwd: np.ndarray

    @property
    def right(self) -> np.ndarray:
        return np.array([self.fwd[1], -self.fwd[0]])

    @property
    def rotation(self) -> np.ndarray:
        """World (x, y, z up) → camera (x right, y down, z forward)."""
        r, f = self.right, self.fwd
        return np.array([[r[0], r[1], 0.0], [0.0, 0.0, -1.0], [f[0], f[1], 0.0]])

    def depth_of(self, x: float, y: float) -> float:
        """Forward distance of a floor point from the camera."""
        return float((x - self.x) * self.fwd[0] + (y - self.y) * self.fwd[1])

    def horizontal(self, x: float, y: float) -> np.ndarray:
        """A floor point in the camera's horizontal plane: (x right, z forward)."""
        d = np.array([x - self.x, y - self.y])
        return np.array([d @ self.right, d @ self.fwd])

    def direction(self, heading: float) -> np.ndarray:
        """A world heading as a unit vector (x right, z forward) of the camera's horizontal plane."""
        d = np.array([np.cos(heading), np.sin(heading)])
        return np.array([d @ self.right, d @ self.fwd])
