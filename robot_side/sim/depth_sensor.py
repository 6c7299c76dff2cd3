"""Depth as a structured-light sensor (Kinect, Astra) measures it, from the renderer's exact z-buffer.

Such a sensor triangulates a projected speckle pattern: it measures disparity d = f·B/z by
correlating windows of the pattern, then reports z. So:

* **steps**: disparity is quantised (sub-pixel steps), so depth comes in steps of
  ``depth_disparity_step``·z² (≈ 11 mm at 2 m, 46 mm at 4 m on the Kinect frame of
  ../shared/data/pcl_five_people);
* **noise**: disparity noise of constant std (so depth noise grows as z², std ``depth_sigma_k``·z²),
  spatially correlated over the correlation window (``depth_noise_px``), which — with the steps —
  leaves flat patches of one value, not independent pixels;
* **shadows**: the projector sits ``BASELINE_M`` to the camera's left, so a near object hides the
  pattern from the background just right of it; a pixel is in that shadow when a pixel to its left
  reaches the same projector column from nearer (a running maximum along each row, over the widest
  shadow the nearest surface can cast — exact geometry);
* **edges**: the correlation window straddling a depth edge finds no match: a pixel or two on both
  sides of a jump is invalid;
* **holes**: where the surface returns too little IR (black cloth, sunlight washing out the pattern,
  glass), as blobs of a correlation window's size, with a per-pixel probability from the renderer;
* **range**: nothing nearer than ``depth_min_m`` or farther than ``depth_max_m``; and now and then a
  large dropout (a sensor glitch).

Every random field is drawn once per seed; a frame reads windows of them at offsets drawn from its
own seeded generator, so the same scenario and seed give the same depth.
"""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

from common.camera import Intrinsics
from robot_side.sim import depth_kernels
from robot_side.sim.scenario import SensorSpec

BASELINE_M = 0.075   # IR projector to IR camera (Astra, Kinect)
NO_DEPTH_M = float(depth_kernels.NO_DEPTH_M)  # z-buffer value of surfaces that return nothing (glass): beyond any range
PAD = 48             # margin of the random tiles, so each frame reads a window at a random offset


class StructuredLight:
    """Turns an exact z-buffer (m) into the depth image (uint16 mm, 0 = invalid) a structured-light camera gives."""

    def __init__(self, intr: Intrinsics, sensors: SensorSpec, *, seed: int, noise: bool = True) -> None:
        self.intr, self.sensors, self.noise = intr, sensors, noise
        self.H, self.W = intr.height, intr.width
        self.fb = intr.fx * BASELINE_M  # disparity (px) × depth (m)
        rng = np.random.default_rng([seed, 0xDE97])
        shape = (self.H + PAD, self.W + PAD)
        self._noise = _correlated(rng, shape, sensors.depth_noise_px)
        self._holes = _uniform_ranks(_correlated(rng, shape, sensors.depth_noise_px))

    def measure(self, z: np.ndarray, hole_p: "HoleChances", rng: np.random.Generator,
                regions: Sequence[tuple[int, int, int, int]] | None = None) -> np.ndarray:
        """Depth in mm of the z-buffer ``z`` (float32 m, ≥ NO_DEPTH_M: no return) with each pixel's chance
        ``hole_p`` of returning too little IR; only inside ``regions`` (u0, v0, u1, v1; u1, v1 exclusive) when
        given — there the same as the whole image's, 0 elsewhere."""
        s = self.sensors
        if not self.noise:
            ok = (z < NO_DEPTH_M) & (z >= s.depth_min_m) & (z <= s.depth_max_m)
            return (np.where(ok, z, 0.0) * 1000.0 + 0.5).astype(np.uint16)
        hole_at = rng.integers(0, PAD, size=2)
        noise_at = rng.integers(0, PAD, size=2)
        dropout = None
        if rng.random() < s.depth_dropout:
            h, w = int(self.H * rng.uniform(0.3, 0.8)), int(self.W * rng.uniform(0.3, 0.8))
            y0, x0 = int(rng.integers(0, self.H - h + 1)), int(rng.integers(0, self.W - w + 1))
            dropout = (y0, y0 + h, x0, x0 + w)
        # The widest shadow: the nearest surface's (1/z of the nearest pixel, as the inverse depth has it).
        nearest = cv2.minMaxLoc(z)[0]
        reach_px = int(np.ceil(self.fb * float(np.float32(1.0) / np.float32(nearest)))) + 2 if nearest < NO_DEPTH_M \
            else 2
        if regions is None:
            return self._window(z, (0, self.H, 0, self.W), hole_at, noise_at, dropout, hole_p)
        out = np.zeros((self.H, self.W), dtype=np.uint16)
        for u0, v0, u1, v1 in regions:
            c0, r0, c1, r1 = max(int(u0), 0), max(int(v0), 0), min(int(u1), self.W), min(int(v1), self.H)
            if c1 <= c0 or r1 <= r0:
                continue
            # What these pixels read: a pixel around them (edges), and the shadow's reach to their left.
            w0, w1, x0, x1 = max(r0 - 1, 0), min(r1 + 1, self.H), max(c0 - reach_px - 1, 0), min(c1 + 1, self.W)
            crop = self._window(z[w0:w1, x0:x1], (w0, w1, x0, x1), hole_at, noise_at, dropout, hole_p)
            out[r0:r1, c0:c1] = crop[r0 - w0:r1 - w0, c0 - x0:c1 - x0]
        return out

    def _window(self, z: np.ndarray, window: tuple[int, int, int, int], hole_at: np.ndarray, noise_at: np.ndarray,
                dropout: tuple[int, int, int, int] | None, hole_p: "HoleChances") -> np.ndarray:
        """The depth of the pixels of ``window`` (v0, v1, u0, u1) of the image, whose z-buffer is ``z``: one
        compiled pass (robot_side.sim.depth_kernels)."""
        s = self.sensors
        w0, w1, x0, x1 = window
        drop = np.zeros(4, dtype=np.int64)
        if dropout is not None:
            drop[:] = (dropout[0] - w0, dropout[1] - w0, dropout[2] - x0, dropout[3] - x0)
        hy, hx = hole_at
        ny, nx = noise_at
        out = np.empty((w1 - w0, x1 - x0), dtype=np.uint16)
        depth_kernels.measure_window(
            np.ascontiguousarray(z, dtype=np.float32), x0, self.fb, bool(s.depth_shadow),
            self._holes[hy + w0:hy + w1, hx + x0:hx + x1], hole_p.columns, hole_p.ids[w0:w1, x0:x1],
            hole_p.by_id, self._noise[ny + w0:ny + w1, nx + x0:nx + x1], float(s.depth_sigma_k),
            float(s.depth_disparity_step), 1.0 / max(s.depth_min_m, 1e-6), 1.0 / s.depth_max_m, drop, out)
        return out


class HoleChances:
    """Each pixel's chance (×255) of returning too little IR: one per background column, one per person (on the
    pixels the id buffer gives them)."""

    def __init__(self, columns: np.ndarray, ids: np.ndarray, people: list[tuple[int, int]], n_people: int):
        self.columns, self.ids = np.ascontiguousarray(columns, dtype=np.uint8), ids  # people: (id, chance x 255)
        self.by_id = np.full(max(n_people, 1), -1, dtype=np.int32)
        for index, chance in people:
            self.by_id[index] = chance


def _correlated(rng: np.random.Generator, shape: tuple[int, int], scale_px: float) -> np.ndarray:
    """A Gaussian random field of unit std, correlated over about ``scale_px`` pixels."""
    field = rng.normal(size=shape).astype(np.float32)
    if scale_px > 0:
        field = cv2.GaussianBlur(field, (0, 0), scale_px)
        field /= field.std()
    return field


def _uniform_ranks(field: np.ndarray) -> np.ndarray:
    """The field's values replaced by their rank as uint8 (0..255, uniform): P(value < k) = k/256, with the
    field's spatial structure."""
    ranks = np.empty(field.size, dtype=np.int64)
    ranks[np.argsort(field, axis=None)] = np.arange(field.size)
    return (ranks * 256 // field.size).astype(np.uint8).reshape(field.shape)
