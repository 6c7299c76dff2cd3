"""The background's per-pixel maps in one compiled pass (numba): where each pixel of the 2.5D plan reads
the atlas, and its z-buffer.

The camera is level, so a column is one horizontal ray: it meets a wall at depth t, and a row is a
tangent of the view: it meets the floor or ceiling at the row's depth. A pixel is wall where t is
nearer than its row's plane. robot_side.sim.render builds the per-column and per-row tables; here each
pixel is worked once (in the float32 operations the numpy expressions performed, in the same order), and
the atlas is then looked up by ``cv2.remap``.

Compiled once and cached beside this file (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def maps(t: np.ndarray, glass: np.ndarray, col_dx: np.ndarray, col_dy: np.ndarray, row_z: np.ndarray,
         row_tan: np.ndarray, horizon: int, x0: float, y0: float, cam_h: float, nx: int, ny: int, no_depth: float,
         mx: np.ndarray, my: np.ndarray, zb: np.ndarray) -> None:
    """Atlas coordinates (``mx``, ``my``) and z-buffer ``zb`` (bh, bw) of the background.

    Per column: wall depth ``t``, ``glass``, and the ray's direction over the atlas cell (``col_dx``,
    ``col_dy``); per row: the floor's or ceiling's depth ``row_z`` and the row's tangent (+ down). Rows
    above ``horizon`` read the ceiling raster (rows ny..2ny of the atlas); wall pixels read the atlas row
    2ny (plain) or 2ny + 1 (the skirting board; the transom across the glass) at their column. ``x0``, ``y0``:
    the camera in atlas cells; ``no_depth``: the z-buffer of glass."""
    bh, bw = zb.shape
    ax, ay = np.float32(x0), np.float32(y0)
    hi_x, hi_y = np.float32(nx - 1), np.float32(ny - 1)
    top = np.float32(2 * ny)
    h = np.float32(cam_h)
    nd = np.float32(no_depth)
    for r in range(bh):
        z = row_z[r]
        ceiling = r < horizon
        for c in range(bw):
            tc = t[c]
            if tc < z:  # a wall
                wall_h = h - row_tan[r] * tc
                trim = np.abs(wall_h - np.float32(2.1)) < np.float32(0.05) if glass[c] else wall_h < np.float32(0.1)
                mx[r, c] = np.float32(c)
                my[r, c] = top + np.float32(1.0 if trim else 0.0)
                zb[r, c] = nd if glass[c] else tc
            else:
                u = ax + z * col_dx[c]
                v = ay + z * col_dy[c]
                u = min(max(u, np.float32(0.0)), hi_x)
                v = min(max(v, np.float32(0.0)), hi_y)
                mx[r, c] = u
                my[r, c] = v + np.float32(ny) if ceiling else v
                zb[r, c] = z


@njit(cache=True, error_model="numpy")
def add_veil(rad: np.ndarray, veil: np.ndarray) -> None:
    """rad (bh, bw, 3) uint8 plus the glare of each column, saturating at 255 (as cv2.add)."""
    for r in range(rad.shape[0]):
        for c in range(rad.shape[1]):
            v = np.int32(veil[c])
            for k in range(3):
                rad[r, c, k] = min(np.int32(rad[r, c, k]) + v, 255)
