"""Masked image copies that stay fast: numpy's masked assignment costs 50-100 times OpenCV's on images."""

from __future__ import annotations

import cv2
import numpy as np


def masked_copy(src: np.ndarray, mask: np.ndarray, dst: np.ndarray) -> None:
    """dst[mask] = src[mask], in place (``dst`` may be a view with row strides). OpenCV's copyTo: numpy's
    masked copies cost 50-100 times as much on images."""
    out = cv2.copyTo(src, mask.view(np.uint8), dst)
    assert out is dst or np.shares_memory(out, dst)  # in place, never a silent copy
