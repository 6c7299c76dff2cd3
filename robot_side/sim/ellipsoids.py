"""Ellipsoids through a pinhole camera: exact outlines in perspective, and per-pixel ray casting.

An ellipsoid x = c + M·s (|s| = 1) seen by a camera K[I|0] has as outline the conic whose dual is
C* = K (M·Mᵀ − c·cᵀ) Kᵀ, so each part's outline is an ellipse computed in closed form, for all
parts of a frame at once; OpenCV fills it. Where a part is the one drawn at a pixel,
robot_side.sim.shade_kernels ray-casts it.

Camera coordinates: x right, y down, z forward (the optical frame of common.camera).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.camera import Intrinsics

SUBPIXEL_BITS = 4  # cv2.ellipse fixed-point precision
_ONE = 1 << SUBPIXEL_BITS
_LIMIT = float(1 << (26 - SUBPIXEL_BITS))  # centres farther off than this are not drawn (int32 fixed point)
RIM_PX = 0.35
MIN_DEPTH_M = 0.05  # an ellipsoid must be this far in front of the camera plane to be drawn


@dataclass(frozen=True)
class Outlines:
    """Image ellipses of K ellipsoids."""

    centre: np.ndarray    # (K, 2) u, v
    semi: np.ndarray      # (K, 2) major, minor semi-axis (px)
    angle_deg: np.ndarray  # (K,) direction of the major axis, degrees (OpenCV's convention)
    valid: np.ndarray     # (K,) bool: wholly in front of the camera

    def bounds(self) -> np.ndarray:
        """(K, 4) axis-aligned boxes u0, v0, u1, v1 of the ellipses."""
        t = np.radians(self.angle_deg)
        a, b = self.semi[:, 0], self.semi[:, 1]
        hw = np.hypot(a * np.cos(t), b * np.sin(t))
        hh = np.hypot(a * np.sin(t), b * np.cos(t))
        return np.stack([self.centre[:, 0] - hw, self.centre[:, 1] - hh, self.centre[:, 0] + hw,
                         self.centre[:, 1] + hh], axis=1)


def project(centres: np.ndarray, axes: np.ndarray, intr: Intrinsics) -> Outlines:
    """Outlines of ellipsoids given in camera coordinates (centres (K, 3), semi-axis columns (K, 3, 3))."""
    k = np.array([[intr.fx, 0.0, intr.cx], [0.0, intr.fy, intr.cy], [0.0, 0.0, 1.0]])
    mm = axes @ np.swapaxes(axes, 1, 2) - centres[:, :, None] * centres[:, None, :]
    dual = k @ mm @ k.T
    extent = np.sqrt(np.maximum((axes[:, 2, :] ** 2).sum(axis=1), 0.0))  # half-extent along z
    valid = centres[:, 2] - extent > MIN_DEPTH_M
    w = np.where(valid, -dual[:, 2, 2], 1.0)
    n = dual / w[:, None, None]
    x0 = -n[:, :2, 2]
    s = n[:, :2, :2] + x0[:, :, None] * x0[:, None, :]
    p, q, r = s[:, 0, 0], s[:, 0, 1], s[:, 1, 1]
    mean, dev = (p + r) / 2.0, np.hypot((p - r) / 2.0, q)
    semi = np.sqrt(np.maximum(np.stack([mean + dev, mean - dev], axis=1), 0.0))
    angle = np.degrees(0.5 * np.arctan2(2.0 * q, p - r))
    return Outlines(x0, semi, angle, valid)


def fill_many(outlines: Outlines, indices: np.ndarray, values: np.ndarray,
              offset: tuple[int, int] | np.ndarray = (0, 0)) -> list[tuple | None]:
    """OpenCV's arguments to fill outlines ``indices`` with ``values`` into a buffer whose pixel (0, 0) is at
    image position ``offset`` (one (u, v), or one per outline (n, 2)): one per outline, None where it is not
    drawn; ``cv2.ellipse(buffer, *args)`` draws it.

    The semi-axes lose ``RIM_PX``: OpenCV fills every pixel the outline touches, the exact ellipse holds about
    half of those."""
    off = np.asarray(offset)
    cu = outlines.centre[indices, 0] - off[..., 0]
    cv = outlines.centre[indices, 1] - off[..., 1]
    ok = outlines.valid[indices] & (np.abs(cu) <= _LIMIT) & (np.abs(cv) <= _LIMIT)
    axes = np.round(np.maximum(outlines.semi[indices] - RIM_PX, 0.0) * _ONE).astype(np.int64)
    centres = np.stack([np.round(np.where(ok, cu, 0.0) * _ONE), np.round(np.where(ok, cv, 0.0) * _ONE)], axis=1)
    return [(tuple(c), tuple(ax), ang, 0.0, 360.0, int(value), -1, cv2.LINE_8, SUBPIXEL_BITS) if good else None
            for c, ax, ang, value, good in zip(centres.astype(np.int64).tolist(), axes.tolist(),
                                               outlines.angle_deg[indices].tolist(), values.tolist(), ok.tolist())]


def fill_polygon(buffer: np.ndarray, polygon: np.ndarray, value: int, offset: tuple[int, int] = (0, 0)) -> None:
    """Fill a polygon (N, 2) in image pixels into ``buffer`` (same offset convention as :func:`fill_many`)."""
    pts = np.round((polygon - np.asarray(offset, dtype=np.float64)) * _ONE).astype(np.int32)
    cv2.fillPoly(buffer, [pts], int(value), cv2.LINE_8, SUBPIXEL_BITS)
