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
from robot_side.sim.masks import masked_copy
from robot_side.sim.scenario import SensorSpec

BASELINE_M = 0.075   # IR projector to IR camera (Astra, Kinect)
NO_DEPTH_M = 1000.0  # z-buffer value of surfaces that return nothing (glass): beyond any range
PAD = 48             # margin of the random tiles, so each frame reads a window at a random offset
EDGE_JUMP = 0.05     # a change of inverse depth (1/m) between neighbours above this is an edge
SHADOW_TOLERANCE_PX = 0.5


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
        self._columns = np.arange(self.W, dtype=np.float32)[None, :]
        self._infinite = np.full((self.H, self.W), np.inf, dtype=np.float32)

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
            return self._window(z, (0, self.H, 0, self.W), hole_at, noise_at, dropout, hole_p, reach_px)
        out = np.zeros((self.H, self.W), dtype=np.uint16)
        for u0, v0, u1, v1 in regions:
            c0, r0, c1, r1 = max(int(u0), 0), max(int(v0), 0), min(int(u1), self.W), min(int(v1), self.H)
            if c1 <= c0 or r1 <= r0:
                continue
            # What these pixels read: a pixel around them (edges), and the shadow's reach to their left.
            w0, w1, x0, x1 = max(r0 - 1, 0), min(r1 + 1, self.H), max(c0 - reach_px - 1, 0), min(c1 + 1, self.W)
            crop = self._window(z[w0:w1, x0:x1], (w0, w1, x0, x1), hole_at, noise_at, dropout, hole_p, reach_px)
            out[r0:r1, c0:c1] = crop[r0 - w0:r1 - w0, c0 - x0:c1 - x0]
        return out

    def _window(self, z: np.ndarray, window: tuple[int, int, int, int], hole_at: np.ndarray, noise_at: np.ndarray,
                dropout: tuple[int, int, int, int] | None, hole_p: "HoleChances", reach_px: int) -> np.ndarray:
        """The depth of the pixels of ``window`` (v0, v1, u0, u1) of the image, whose z-buffer is ``z``."""
        s = self.sensors
        w0, w1, x0, x1 = window
        returned = z < NO_DEPTH_M
        inv = np.divide(1.0, z, out=np.zeros_like(z), where=returned)
        invalid = ~returned
        invalid |= self._shadow(inv, returned, x0, reach_px)
        invalid |= _edges(inv)
        dy, dx = hole_at
        invalid |= hole_p.holes(self._holes[dy + w0:dy + w1, dx + x0:dx + x1], window)
        dy, dx = noise_at
        measured = np.multiply(self._noise[dy + w0:dy + w1, dx + x0:dx + x1], np.float32(s.depth_sigma_k))
        measured += inv
        if s.depth_disparity_step > 0:
            measured *= np.float32(1.0 / s.depth_disparity_step)
            np.rint(measured, out=measured)
            measured *= np.float32(s.depth_disparity_step)
        # In range: depth_min ≤ 1/measured ≤ depth_max.
        invalid |= measured > np.float32(1.0 / max(s.depth_min_m, 1e-6))
        invalid |= measured < np.float32(1.0 / s.depth_max_m)
        if dropout is not None:
            y0, y1, c0, c1 = max(dropout[0], w0), min(dropout[1], w1), max(dropout[2], x0), min(dropout[3], x1)
            if y1 > y0 and c1 > c0:
                invalid[y0 - w0:y1 - w0, c0 - x0:c1 - x0] = True
        masked_copy(self._infinite[w0:w1, x0:x1], invalid, measured)   # 1000 / inf + 0.5 → 0 mm
        np.divide(np.float32(1000.0), measured, out=measured)
        measured += np.float32(0.5)
        return measured.astype(np.uint16)

    def _shadow(self, inv: np.ndarray, returned: np.ndarray, u0: int, reach_px: int) -> np.ndarray:
        """Pixels the projector (to the camera's left) cannot light: a pixel to the left reaches a projector
        column at or beyond this one's. ``u0`` is the image column of the array's first."""
        if not self.sensors.depth_shadow:
            return np.zeros(inv.shape, dtype=bool)
        proj = np.where(returned, self._columns[:, u0:u0 + inv.shape[1]] + self.fb * inv, -np.inf).astype(np.float32)
        # The running maximum from the left, over as many pixels as the nearest surface's shadow can reach:
        # a one-sided dilation (constant time per pixel).
        reach = cv2.dilate(proj, np.ones((1, reach_px), np.uint8), anchor=(reach_px - 1, 0),
                           borderType=cv2.BORDER_CONSTANT, borderValue=-np.inf)
        return reach > proj + SHADOW_TOLERANCE_PX


class HoleChances:
    """Each pixel's chance (×255) of returning too little IR: one per background column, one per person."""

    def __init__(self, columns: np.ndarray, ids: np.ndarray, people: list[tuple[tuple[slice, slice], int, int]]):
        self.columns, self.ids, self.people = columns, ids, people  # people: (window, id, chance x 255)

    def holes(self, field: np.ndarray, window: tuple[int, int, int, int]) -> np.ndarray:
        """Where a uniform uint8 field over ``window`` (v0, v1, u0, u1) of the image falls below the chance."""
        w0, w1, x0, x1 = window
        out = field < self.columns[None, x0:x1]
        for (rows, cols), index, chance in self.people:
            r0, r1, c0, c1 = max(rows.start, w0), min(rows.stop, w1), max(cols.start, x0), min(cols.stop, x1)
            if r1 <= r0 or c1 <= c0:
                continue
            inside = (slice(r0 - w0, r1 - w0), slice(c0 - x0, c1 - x0))
            mine = self.ids[r0:r1, c0:c1] == index
            masked_copy(field[inside] < chance, mine, out[inside])
        return out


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


def _edges(inv: np.ndarray) -> np.ndarray:
    """Pixels within one pixel of a jump in inverse depth: the correlation window straddles two surfaces."""
    kernel = np.ones((3, 3), dtype=np.uint8)
    spread = cv2.dilate(inv, kernel) - cv2.erode(inv, kernel)
    return spread > EDGE_JUMP
