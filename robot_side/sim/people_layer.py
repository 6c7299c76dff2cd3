"""People drawn over the background: articulated bodies in perspective, shaded, with exact depth and ids.

Every body part of every person is projected at once (ellipsoids exactly, the torso row by row).
Each person is filled into a buffer of its own unclipped box (its silhouette if nothing hid it:
``full_px``), parts far to near, and composited far person to near person into one part-index
image: that image *is* the id buffer's geometry. Then one compiled pass (shade_kernels) ray-casts the pixels
against the part drawn there, which gives their z-depth (tested against the walls), normal,
texture and light — so colour, depth and ids come from the same surface.

Near people cover tens of thousands of pixels whose shading varies slowly, and the camera blurs
them anyway: a person taller than ``FULL_RATE_PX`` is ray-cast on every second pixel in each
direction and the others copy their 2 × 2 cell's first pixel — but only when it lies on the same
part, so the outline, the ids and every depth value still belong to the part drawn at that pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

from common.camera import Intrinsics
from robot_side.sim import body, ellipsoids, sections, shade_kernels
from robot_side.sim.lighting import LightField
from robot_side.sim.masks import masked_copy
from robot_side.sim.viewpoint import CameraPose

FAR_LIMIT = 2  # a person's own buffer spans at most this many image sizes beyond the image on each side
FULL_RATE_PX = 140  # people taller than n times this many pixels are shaded on n x n cells
MAX_STEP = 2
MIN_DEPTH_M = 0.25  # a person's centre must be this far in front of the camera to be drawn
SUN_RISE = 0.35  # the sunlight comes in slightly from above: this much up per unit horizontal
# What the compiled pass is given for an image not asked for.
_NO_DEPTH, _NO_COLOR, _NO_MASK = (np.zeros((0, 0), np.float32), np.zeros((0, 0, 3), np.uint8),
                                  np.zeros((0, 0), np.bool_))


@dataclass
class PersonView:
    """Where one person landed in the image."""

    index: int
    distance_m: float  # forward distance of the body's centre from the camera
    full_box: tuple[float, float, float, float]  # unclipped silhouette box (0s when not drawn)
    full_px: int  # silhouette pixels if nothing occluded it and the image were unbounded
    box: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    visible_px: int = 0
    in_image_px: int = 0  # silhouette pixels inside the image, occluded or not

    @property
    def in_image(self) -> float:
        return min(1.0, self.in_image_px / self.full_px) if self.full_px else 0.0

    @property
    def visibility(self) -> float:
        return min(1.0, self.visible_px / self.full_px) if self.full_px else 0.0


@dataclass(frozen=True)
class Crowd:
    """The people of one frame: bodies, clothes and the light where each one stands."""

    bodies: body.Bodies
    palettes: np.ndarray     # (P, 5, 3) BGR albedos (robot_side.sim.shade_kernels slots)
    ambient: np.ndarray      # (P,)
    sun: np.ndarray          # (P,)
    positions: np.ndarray    # (P, 2) floor positions (x, y)

    def __len__(self) -> int:
        return len(self.positions)


@dataclass(frozen=True)
class _Projected:
    centres: np.ndarray      # (P·K, 3) camera frame
    axes: np.ndarray         # (P·K, 3, 3)
    outlines: ellipsoids.Outlines


class PeopleLayer:
    """Draws bodies into the color, depth and id images of a frame."""

    def __init__(self, intr: Intrinsics, light: LightField) -> None:
        self.intr, self.light = intr, light
        self.W, self.H = intr.width, intr.height

    def crowd(self, bodies: body.Bodies, palettes: np.ndarray, positions: np.ndarray) -> Crowd:
        amb, sun = self.light.at(positions[:, 0], positions[:, 1])
        return Crowd(bodies, palettes, np.asarray(amb, np.float32).reshape(-1), np.asarray(sun, np.float32).reshape(-1),
                     positions)

    def draw(self, cam: CameraPose, crowd: Crowd, zbuf: np.ndarray, *, color: np.ndarray | None,
             depth: np.ndarray | None, ids: np.ndarray, gain: float, veil: np.ndarray,
             color_mask: np.ndarray | None = None) -> list[PersonView]:
        """Draw everyone over the background whose z-buffer (m) is ``zbuf``; writes ``ids`` and, when given,
        ``depth`` (float32 m) and ``color`` (BGR uint8; only where ``color_mask`` is set, when it is given)."""
        views = [PersonView(i, cam.depth_of(*crowd.positions[i]), (0.0, 0.0, 0.0, 0.0), 0) for i in range(len(crowd))]
        if not len(crowd):
            return views
        proj = self._project(cam, crowd.bodies)
        part_index = np.full((self.H, self.W), -1, dtype=np.int16)
        self._fill(cam, crowd.bodies, proj, views, part_index)
        self._shade(cam, crowd, proj, part_index, views, zbuf, color, depth, ids, gain, veil, color_mask)
        for v in views:
            if v.full_px:
                _measure(v, ids)
        return views

    # -- geometry ------------------------------------------------------------------------------
    def _project(self, cam: CameraPose, bodies: body.Bodies) -> _Projected:
        rot = cam.rotation
        origin = np.array([cam.x, cam.y, cam.height])
        c = bodies.centres.reshape(-1, 3)
        cc = (c - origin) @ rot.T
        ac = rot @ bodies.axes.reshape(-1, 3, 3)
        return _Projected(cc, ac, ellipsoids.project(cc, ac, self.intr))

    def _fill(self, cam: CameraPose, bodies: body.Bodies, proj: _Projected, views: list[PersonView],
              part_index: np.ndarray) -> None:
        """Fill everyone's parts, far to near, into ``part_index``; set the views' silhouette figures."""
        K = body.N_PARTS
        bounds = proj.outlines.bounds()
        # Each person's box and the order of its parts first, then every ellipse's OpenCV arguments at once.
        people = []
        for i in sorted(range(len(views)), key=lambda j: -views[j].distance_m):
            rows = slice(i * K, (i + 1) * K)
            valid = proj.outlines.valid[rows]
            if views[i].distance_m < MIN_DEPTH_M or not valid.any():
                continue
            torso = sections.outline(bodies.torsos[i], cam, self.intr)
            b = bounds[rows][valid]
            lo_u, lo_v, hi_u, hi_v = b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()
            if torso is not None:
                lo_u, lo_v = min(lo_u, torso[:, 0].min()), min(lo_v, torso[:, 1].min())
                hi_u, hi_v = max(hi_u, torso[:, 0].max()), max(hi_v, torso[:, 1].max())
            u0 = int(max(math.floor(lo_u) - 1, -FAR_LIMIT * self.W))
            v0 = int(max(math.floor(lo_v) - 1, -FAR_LIMIT * self.H))
            u1 = int(min(math.ceil(hi_u) + 1, (FAR_LIMIT + 1) * self.W))
            v1 = int(min(math.ceil(hi_v) + 1, (FAR_LIMIT + 1) * self.H))
            if u1 <= u0 or v1 <= v0:
                continue
            people.append((i, torso, u0, v0, u1, v1, np.argsort(-proj.centres[rows, 2], kind="stable")))
        if not people:
            return
        index = np.concatenate([i * K + order for i, *_, order in people])
        offsets = np.repeat(np.array([(u0, v0) for _, _, u0, v0, *_ in people], dtype=np.int64), K, axis=0)
        fills = ellipsoids.fill_many(proj.outlines, index, index, offsets)
        for n_person, (i, torso, u0, v0, u1, v1, order) in enumerate(people):
            inside_image = u0 >= 0 and v0 >= 0 and u1 < self.W and v1 < self.H
            # A person wholly inside the image is drawn straight into it (nobody nearer is drawn yet, so what
            # it covers right after is its whole silhouette); one cut by the border gets a buffer of its own.
            target = part_index[v0:v1 + 1, u0:u1 + 1] if inside_image else \
                np.full((v1 - v0 + 1, u1 - u0 + 1), -1, dtype=np.int16)
            parts = fills[n_person * K:(n_person + 1) * K]
            for k, args in zip(order.tolist(), parts):
                if k != body.TORSO_PART:
                    if args is not None:
                        cv2.ellipse(target, *args)
                elif torso is not None:
                    ellipsoids.fill_polygon(target, torso, i * K + k, (u0, v0))
            n, r0, r1, c0, c1 = _silhouette(target, i * K, (i + 1) * K)
            if not n:
                continue
            view = views[i]
            view.full_px = n
            view.full_box = (u0 + c0 - 0.5, v0 + r0 - 0.5, u0 + c1 + 0.5, v0 + r1 + 0.5)
            if inside_image:
                view.in_image_px = view.full_px
                continue
            drawn = (target >= i * K) & (target < (i + 1) * K)
            cu0, cv0, cu1, cv1 = max(u0, 0), max(v0, 0), min(u1, self.W - 1), min(v1, self.H - 1)
            if cu1 < cu0 or cv1 < cv0:
                continue
            sub = target[cv0 - v0:cv1 - v0 + 1, cu0 - u0:cu1 - u0 + 1]
            inside = drawn[cv0 - v0:cv1 - v0 + 1, cu0 - u0:cu1 - u0 + 1]
            view.in_image_px = int(np.count_nonzero(inside))
            if view.in_image_px:
                masked_copy(sub, inside, part_index[cv0:cv1 + 1, cu0:cu1 + 1])

    # -- surfaces ------------------------------------------------------------------------------
    def _shade(self, cam: CameraPose, crowd: Crowd, proj: _Projected, part_index: np.ndarray,
               views: list[PersonView], zbuf: np.ndarray, color: np.ndarray | None, depth: np.ndarray | None,
               ids: np.ndarray, gain: float, veil: np.ndarray, color_mask: np.ndarray | None) -> None:
        """Ray-cast and shade each person's pixels within its own box, all people in one compiled pass."""
        windows = []
        for v in views:
            if v.in_image_px:
                u0, v0, u1, v1 = _clip_box(v.full_box, self.W, self.H)
                windows.append((v.index, v0, v1, u0, u1, shading_step(v.full_box[3] - v.full_box[1])))
        if not windows:
            return
        inverse = np.linalg.inv(proj.axes)
        e = (inverse @ proj.centres[:, :, None])[:, :, 0]  # M⁻¹c
        ell = np.concatenate([inverse.reshape(-1, 9), e, (e * e).sum(axis=1, keepdims=True) - 1.0], axis=1)
        frames = np.array([_torso_frame(t, cam) for t in crowd.bodies.torsos], dtype=np.float32).reshape(-1, 12)
        tables = np.stack([t.shape.table for t in crowd.bodies.torsos])
        to_sun = self.light.to_sun
        sun_c = np.array([to_sun @ cam.right, -SUN_RISE, to_sun @ cam.fwd])
        sun_c /= np.linalg.norm(sun_c)
        k = self.intr
        scene = (body.PART_MATERIAL, body.N_PARTS, body.TORSO_PART, np.ascontiguousarray(ell.T.astype(np.float32)),
                 frames, tables, np.array([k.fx, k.fy, k.cx, k.cy], dtype=np.float64), crowd.palettes, crowd.ambient,
                 crowd.sun, sun_c.astype(np.float32), self.light.artificial_bgr, self.light.sun_bgr,
                 float(np.float32(gain * 255.0)), veil)
        shade_kernels.draw(part_index, np.array(windows, dtype=np.int64), zbuf, ids,
                           _NO_DEPTH if depth is None else depth, _NO_COLOR if color is None else color,
                           _NO_MASK if color_mask is None else color_mask, scene)


def _torso_frame(torso: body.Torso, cam: CameraPose) -> tuple[float, ...]:
    """What :func:`robot_side.sim.shade_kernels.shade` needs of a torso: its right and forward axes in the
    camera's horizontal plane, its centre's components along them, the first guess of a ray's depth there, the
    camera height, the section table's base and rows per metre, the bob and 1 / stature."""
    c = cam.horizontal(torso.x, torso.y)
    ef = cam.direction(torso.heading)
    er = (float(ef[1]), float(-ef[0]))  # to the person's right: the heading turned clockwise
    shape = torso.shape
    return (er[0], er[1], float(ef[0]), float(ef[1]), er[0] * c[0] + er[1] * c[1], float(ef[0]) * c[0] + float(ef[1]) * c[1],
            float(c[1]) - shade_kernels.FRONT_M, cam.height, shape.bottom_m + torso.bob_m,
            (len(shape.half_width) - 1) / (shape.top_m - shape.bottom_m), torso.bob_m, 1.0 / shape.stature_m)


def _clip_box(box: tuple[float, float, float, float], width: int, height: int) -> tuple[int, int, int, int]:
    """A box in continuous pixel coordinates as the slice bounds (u0, v0, u1, v1) of its pixels in the image."""
    return (max(int(box[0] + 0.5), 0), max(int(box[1] + 0.5), 0), min(int(box[2] + 0.5), width),
            min(int(box[3] + 0.5), height))


def shading_step(height_px: float) -> int:
    """Shade every n-th pixel in each direction of a person this tall (the others copy their cell's first)."""
    return int(min(MAX_STEP, max(1, height_px // FULL_RATE_PX)))


@njit(cache=True)
def _silhouette(buffer: np.ndarray, lo: int, hi: int) -> tuple[int, int, int, int, int]:
    """How many pixels of ``buffer`` hold a value in [lo, hi), and the first and last row and column of them."""
    n, r0, r1, c0, c1 = 0, buffer.shape[0], -1, buffer.shape[1], -1
    for r in range(buffer.shape[0]):
        row_n = 0
        for c in range(buffer.shape[1]):
            if lo <= buffer[r, c] < hi:
                row_n += 1
                c0 = min(c0, c)
                c1 = max(c1, c)
        if row_n:
            n += row_n
            r0 = min(r0, r)
            r1 = r
    return n, r0, r1, c0, c1


def _measure(view: PersonView, ids: np.ndarray) -> None:
    """Visible box and pixel count of a person from the final id buffer (within its full box)."""
    c0, r0, c1, r1 = _clip_box(view.full_box, ids.shape[1], ids.shape[0])
    if r1 <= r0 or c1 <= c0:
        return
    n, top, bottom, left, right = _silhouette(ids[r0:r1, c0:c1], view.index, view.index + 1)
    view.visible_px = n
    if n:
        view.box = (c0 + left - 0.5, r0 + top - 0.5, c0 + right + 0.5, r0 + bottom + 0.5)
