"""The structured-light depth model of one window in one compiled pass (numba).

robot_side.sim.depth_sensor describes the model; with numpy it was some twenty whole-image passes
(inverse depth, the projector's shadow as a one-sided dilation, edges as a 3 × 3 dilation minus
erosion, hole thresholds, noise, disparity steps, range limits, the conversion to mm) — 3 ms a frame.
Here each pixel is worked once, in the same float32 operations in the same order (numba neither
reassociates nor fuses them without ``fastmath``), so the depth is the same to the bit
(tests/test_sim_depth.py compares it with the numpy formulas).

The shadow needs no window: the projector column ``u + fb/z`` of a pixel more than the widest shadow to
the left of u is below u − 2, and a returned pixel's own is at least u, so a running maximum from the
row's start decides exactly what the dilation over that width decided.

Compiled once and cached beside this file (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

NO_DEPTH_M = np.float32(1000.0)  # z-buffer value of surfaces that return nothing (glass)
EDGE_JUMP = np.float32(0.05)  # a change of inverse depth (1/m) between neighbours above this is an edge
SHADOW_TOLERANCE_PX = np.float32(0.5)


@njit(cache=True, error_model="numpy")
def inverse_depth(z: np.ndarray, inv: np.ndarray) -> None:
    """1/z where a surface returns light (z < NO_DEPTH_M), 0 elsewhere (float32)."""
    one = np.float32(1.0)
    for r in range(z.shape[0]):
        for c in range(z.shape[1]):
            v = z[r, c]
            inv[r, c] = one / v if v < NO_DEPTH_M else np.float32(0.0)


@njit(cache=True, error_model="numpy")
def measure_window(z: np.ndarray, col0: int, fb: float, shadow: bool, holes: np.ndarray, chance_col: np.ndarray,
                   ids: np.ndarray, chance_id: np.ndarray, noise: np.ndarray, sigma_k: float, step: float,
                   inv_min: float, inv_max: float, drop: np.ndarray, out: np.ndarray) -> None:
    """Depth in mm (uint16, 0 invalid) of a window whose z-buffer (m, float32) is ``z``.

    ``col0``: the image column of the window's first; ``fb``: focal length × baseline (px·m); ``holes``:
    the uniform uint8 field over the window, against the chance ×255 of the pixel's column (``chance_col``
    (W,)) or, where ``ids`` (the window's person ids) names someone in ``chance_id`` (≥ 0), theirs;
    ``noise``: the unit correlated noise over the window, times ``sigma_k``; ``step``: the disparity step
    (≤ 0: none); ``inv_min``/``inv_max``: 1/depth_min and 1/depth_max; ``drop``: (r0, r1, c0, c1) of a
    dropout in window coordinates (empty: none)."""
    h, w = z.shape
    people = (chance_id >= 0).any()
    inv = np.empty((h, w), dtype=np.float32)
    inverse_depth(z, inv)
    fbf = np.float32(fb)
    tol, jump = SHADOW_TOLERANCE_PX, EDGE_JUMP
    sk = np.float32(sigma_k)
    use_step = step > 0
    k_step = np.float32(1.0 / step) if use_step else np.float32(1.0)
    stepf = np.float32(step) if use_step else np.float32(1.0)
    lo_inv, hi_inv = np.float32(inv_max), np.float32(inv_min)
    thousand, half, zero = np.float32(1000.0), np.float32(0.5), np.float32(0.0)
    vmax = np.empty(w, dtype=np.float32)
    vmin = np.empty(w, dtype=np.float32)
    bad = np.empty(w, dtype=np.bool_)
    hole = np.empty(w, dtype=np.bool_)
    m = np.empty(w, dtype=np.float32)
    for r in range(h):
        ir, zr, nr, hr, idr, o = inv[r], z[r], noise[r], holes[r], ids[r], out[r]
        vmax[:] = ir
        vmin[:] = ir
        for rr in range(max(r - 1, 0), min(r + 2, h)):  # the 3 x 3 spread of the inverse depth: columns first
            other = inv[rr]
            for c in range(w):
                vmax[c] = np.maximum(vmax[c], other[c])
                vmin[c] = np.minimum(vmin[c], other[c])
        for c in range(w):
            bad[c] = zr[c] >= NO_DEPTH_M
        for c in range(1, w - 1):
            hi = np.maximum(np.maximum(vmax[c - 1], vmax[c]), vmax[c + 1])
            bad[c] |= hi - np.minimum(np.minimum(vmin[c - 1], vmin[c]), vmin[c + 1]) > jump
        for c in (0, w - 1):  # the image's sides: the neighbours there are
            c_lo, c_hi = max(c - 1, 0), min(c + 1, w - 1)
            hi = np.maximum(np.maximum(vmax[c_lo], vmax[c]), vmax[c_hi])
            bad[c] |= hi - np.minimum(np.minimum(vmin[c_lo], vmin[c]), vmin[c_hi]) > jump
        if shadow:  # a pixel to the left reaches this pixel's projector column or beyond: a running maximum
            run_max = np.float32(-np.inf)
            for c in range(w):
                if zr[c] < NO_DEPTH_M:
                    proj = np.float32(col0 + c) + fbf * ir[c]
                    if run_max > proj + tol:
                        bad[c] = True
                    elif proj > run_max:
                        run_max = proj
        for c in range(w):
            hole[c] = hr[c] < chance_col[col0 + c]
        if people:  # on a person's pixels their chance instead
            for c in range(w):
                who = idr[c]
                if who >= 0 and chance_id[who] >= 0:
                    hole[c] = hr[c] < chance_id[who]
        for c in range(w):
            bad[c] |= hole[c]
        if drop[0] <= r < drop[1]:
            for c in range(max(drop[2], 0), min(drop[3], w)):
                bad[c] = True
        for c in range(w):
            v = nr[c] * sk
            v += ir[c]
            v *= k_step
            v = np.float32(np.rint(v)) if use_step else v
            v *= stepf
            m[c] = v
        for c in range(w):
            v = m[c]
            ok = not (bad[c] or v > hi_inv or v < lo_inv)
            o[c] = np.uint16(thousand / (v if ok else thousand) + half) if ok else 0
