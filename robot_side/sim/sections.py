"""A vertical surface of elliptic cross-sections (the torso) through a level pinhole camera.

The camera is level, so a horizontal cross-section at height z projects, per image row, to the
interval between the two rays from the camera that touch its ellipse: the outline is a polygon of
those tangent points row by row (heights taken at the surface's axis depth, which is exact at the
axis and off by well under a pixel across a body's depth). A pixel's ray meets the surface where
its horizontal component meets the ellipse of the height it has there; one refinement of that
height is enough. The normal comes from the gradient of (r/A(z))² + (f/B(z))² − 1.
"""

from __future__ import annotations

import math

import numpy as np

from common.camera import Intrinsics
from robot_side.sim.body import Torso
from robot_side.sim.ellipsoids import Hits
from robot_side.sim.viewpoint import CameraPose

_FRONT_M = 0.09  # the first guess of where a ray meets the torso: this much before its axis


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
    rows = np.concatenate([[v_top], np.arange(math.ceil(v_top), math.floor(v_bot) + 1, dtype=np.float64), [v_bot]])
    z = cam.height - (rows - intr.cy) * depth / intr.fy
    a, b, _, _ = torso.sample(z)
    s11 = a * a * er[0] ** 2 + b * b * ef[0] ** 2
    s12 = a * a * er[0] * er[1] + b * b * ef[0] * ef[1]
    s22 = a * a * er[1] ** 2 + b * b * ef[1] ** 2
    qa = c[1] ** 2 - s22
    qb = c[0] * c[1] - s12
    qc = c[0] ** 2 - s11
    root = np.sqrt(np.maximum(qb * qb - qa * qc, 0.0))
    m_lo, m_hi = (qb - root) / qa, (qb + root) / qa
    left = np.stack([intr.cx + intr.fx * m_lo, rows], axis=1)
    right = np.stack([intr.cx + intr.fx * m_hi, rows], axis=1)
    return np.concatenate([left, right[::-1]])


def ray_cast(us: np.ndarray, vs: np.ndarray, torso: Torso, cam: CameraPose, intr: Intrinsics) -> Hits:
    """Where the rays of pixels (us, vs) meet the surface (rim pixels take the tangent point).

    ``local`` holds (r/A, f/B, height / stature without the bob): the place for textures."""
    c, er, ef = _frame(torso, cam)
    depth = c[1]
    shape, bob = torso.shape, torso.bob_m
    table = shape.table
    m = ((us - intr.cx) * (1.0 / intr.fx)).astype(np.float32)
    bv = ((vs - intr.cy) * (1.0 / intr.fy)).astype(np.float32)
    g_r, g_f = m * er[0] + er[1], m * ef[0] + ef[1]
    h_r, h_f = er[0] * c[0] + er[1] * c[1], ef[0] * c[0] + ef[1] * c[1]
    t: np.ndarray | float = depth - _FRONT_M
    for _ in range(2):  # the height where the ray meets the surface, then the section of that height
        z = cam.height - bv * t
        inv = np.take(table[:2], shape.rows(z, bob), axis=1, mode="clip")
        gr, gf = g_r * inv[0], g_f * inv[1]
        hr, hf = h_r * inv[0], h_f * inv[1]
        gg = gr * gr + gf * gf
        gh = gr * hr + gf * hf
        root = gh * gh - gg * (hr * hr + hf * hf - 1.0)
        np.maximum(root, 0.0, out=root)
        t = (gh - np.sqrt(root)) / gg
    z = cam.height - bv * t
    sec = np.take(table, shape.rows(z, bob), axis=1, mode="clip")
    q_r, q_f = t * g_r - h_r, t * g_f - h_f
    lr, lf = q_r * sec[0], q_f * sec[1]               # r/A, f/B
    nr, nf = lr * sec[0], lf * sec[1]
    nz = -(lr * lr * sec[4] * sec[0] + lf * lf * sec[5] * sec[1])
    nx, ny = nr * er[0] + nf * ef[0], -nz
    nzc = nr * er[1] + nf * ef[1]
    inv_len = 1.0 / np.sqrt(nx * nx + ny * ny + nzc * nzc)
    normal = np.stack([nx * inv_len, ny * inv_len, nzc * inv_len])
    local = np.stack([lr, lf, (z - bob) * (1.0 / shape.stature_m)])
    return Hits(np.asarray(t, dtype=np.float32), local, normal)
