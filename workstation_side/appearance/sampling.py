"""Pixels of many regions of one image in one gather: a fixed grid of nearest-pixel samples per region.

:func:`resized_pixels` samples exactly as ``cv2.resize(crop, size, INTER_NEAREST)`` of each region's pixel
crop does — what the identifier's colour model does box by box — for all regions at once, so every sample is
a real pixel colour (not a blend across a shirt's edge) and a frame's regions take one colour conversion.
"""

from __future__ import annotations

import numpy as np


def _crop_bounds(rois: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel crops [lo, hi) of each region (floor of its low edges, ceil of its high ones), clipped."""
    lo = np.maximum(np.floor(rois[:, :2]), 0.0)
    hi = np.minimum(np.ceil(rois[:, 2:]), [width, height])
    return lo.astype(np.intp), hi.astype(np.intp)


def resized_pixels(image: np.ndarray, rois: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Each region's crop resized by nearest pixel to ``size`` = (columns, rows), all at once.

    Returns ``(pixels (M, rows*cols, C), ok (M,))``; ``ok`` is False for a crop under 2 pixels either way
    (its pixels are then zeros).
    """
    cols, rows = size
    h, w = image.shape[:2]
    r = np.asarray(rois, dtype=np.float64).reshape(-1, 4)
    lo, hi = _crop_bounds(r, w, h)
    span = hi - lo
    ok = (span[:, 0] >= 2) & (span[:, 1] >= 2)
    safe = np.maximum(span, 1)
    # cv2.resize INTER_NEAREST: source index floor(dst · (1 / (dst_size / src_size))), at most src_size - 1.
    fx = 1.0 / (cols / safe[:, 0].astype(np.float64))
    fy = 1.0 / (rows / safe[:, 1].astype(np.float64))
    sx = np.minimum(np.floor(np.arange(cols)[None, :] * fx[:, None]).astype(np.intp), safe[:, :1] - 1) + lo[:, :1]
    sy = np.minimum(np.floor(np.arange(rows)[None, :] * fy[:, None]).astype(np.intp), safe[:, 1:] - 1) + lo[:, 1:]
    px = image[np.clip(sy, 0, h - 1)[:, :, None], np.clip(sx, 0, w - 1)[:, None, :]]
    px = px.reshape(len(r), rows * cols, *image.shape[2:])
    px[~ok] = 0
    return px, ok
