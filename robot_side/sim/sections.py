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
