"""The one colour map of depth images, wherever heeler shows one: the page's depth pane (workstation_side/ui),
the simulator's contact sheet and quick looks (robot_side/sim/looks.py).

OpenCV's TURBO from near (red) to far (blue), as the page's legend reads; no depth (0) black; depth beyond
``max_m`` saturates at the far colour.
"""

from __future__ import annotations

import cv2
import numpy as np

from common.errors import CodecError


def depth_colormap(depth_mm: np.ndarray, *, max_m: float) -> np.ndarray:
    """BGR view of a uint16 depth image in millimetres: near red to far blue (TURBO), no depth (0) black."""
    if depth_mm.dtype != np.uint16 or depth_mm.ndim != 2:
        raise CodecError(f"depth must be uint16 HxW in mm, got {depth_mm.dtype} {depth_mm.shape}")
    scaled = np.clip(depth_mm.astype(np.float32) * (255.0 / (max_m * 1000.0)), 0, 255).astype(np.uint8)
    bgr = cv2.applyColorMap(255 - scaled, cv2.COLORMAP_TURBO)
    bgr[depth_mm == 0] = 0
    return bgr
