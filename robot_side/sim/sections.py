"""A vertical surface of elliptic cross-sections (the torso) through a level pinhole camera.

The camera is level, so a horizontal cross-section at height z projects, per image row, to the
interval between the two rays from the camera that touch its ellipse: the outline is a polygon of
those tangent points row by row (heights taken at the surface's axis depth, which is exact at the
axis and off by well under a pixel across a body's depth). Where the torso is drawn,
robot_side.sim.shade_kernels ray-casts it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from common.camera import Intrinsics
from robot_side.sim.body import Torso
from robot_side.sim.viewpoint import CameraPose


def _frame(torso: Torso, cam: CameraPose) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """Centre (x, z) in the camera's horizontal plane, and the person's right and forward axes there."""
    c = cam.horizontal(torso.x, torso.y)
    ef = cam.direction(torso.heading)
    # To the person's right: the heading turned clockwise.
    return (float(c[0]), float(c[1])), (float(ef[1]), float(-ef[0])), (float(ef[0]), float(ef[1]))


def outline(torso: Torso, cam: CameraPose, intr: Intrinsics) -> np.ndarray | None:
    """The silhouette polygon (N, 2) in image pixels, or None when the surface is not in front of the camera."""
    c, er, ef = _frame(torso, cam)
    depth = c[1]
    if depth - 0.3 < 0.1:
        return None
    v_top = intr.cy + intr.fy * (cam.height - torso.top_m) / depth
    v_bot = intr.cy + intr.fy * (cam.height - torso.bottom_m) / depth
    shape = torso.shape
    k = (len(shape.half_width) - 1) / (shape.top_m - shape.bottom_m)
    return _outline(c[0], c[1], er[0], er[1], ef[0], ef[1], cam.height, intr.fx, intr.fy, intr.cx, intr.cy, v_top,
                    v_bot, shape.bottom_m + torso.bob_m, k, shape.table)


@njit(cache=True, error_model="numpy")
def _outline(c0: float, c1: float, er0: float, er1: float, ef0: float, ef1: float, cam_h: float, fx: float,
             fy: float, cx: float, cy: float, v_top: float, v_bot: float, base: float, k: float,
             table: np.ndarray) -> np.ndarray:
    """The polygon: per row (the top, every whole row, the bottom) the two tangent rays to the section of the
    height the row sees at the axis depth c1; float32 where the section table is (as numpy computed it)."""
    first, last = math.ceil(v_top), math.floor(v_bot)
    n = max(last - first + 1, 0) + 2
    out = np.empty((2 * n, 2), dtype=np.float64)
    f = np.float32
    rr, rx = f(er0 ** 2), f(er1 ** 2)
    fr, fx2 = f(ef0 ** 2), f(ef1 ** 2)
    cc1, c01, cc0 = f(c1 ** 2), f(c0 * c1), f(c0 ** 2)
    rows = table.shape[1]
    for j in range(n):
        v = v_top if j == 0 else (v_bot if j == n - 1 else float(first + j - 1))
        z = cam_h - (v - cy) * c1 / fy
        i = min(max(int((z - base) * k + 0.5), 0), rows - 1)
        a, b = table[2, i], table[3, i]
        s11 = a * a * rr + b * b * fr
        s12 = a * a * f(er0) * f(er1) + b * b * f(ef0) * f(ef1)
        s22 = a * a * rx + b * b * fx2
        qa = cc1 - s22
        qb = c01 - s12
        qc = cc0 - s11
        root = np.sqrt(np.maximum(qb * qb - qa * qc, f(0.0)))
        out[j, 0], out[j, 1] = f(cx) + f(fx) * ((qb - root) / qa), v
        out[2 * n - 1 - j, 0], out[2 * n - 1 - j, 1] = f(cx) + f(fx) * ((qb + root) / qa), v
    return out
