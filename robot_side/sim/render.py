"""The RGB-D camera: color, depth in mm and a person-id buffer, vectorised with numpy.

The camera is level, so every image column is one horizontal ray and walls (vertical,
floor to ceiling) cover one run of rows per column: the background is a column ray cast
plus per-row floor/ceiling planes, rendered at 1/``background_scale`` resolution and
upscaled. People are drawn at full resolution, far to near with a z-test: each is a stack
of height bands of vertical elliptic cylinders (legs, hips, torso, arms, neck, head), so
a band's depth and shading depend only on the column — cheap, and the shading (ambient,
backlight from the sun, cylinder falloff, cloth folds) gives the color feature realistic
variation. Depth then gets Astra-like noise (σ = k·z²), holes (random, more on black cloth
and in sunlight), a projector shadow beside foreground edges, an invalid range, and now
and then a large dropout; color gets sensor noise.

Pixel convention: pixel i covers [i - 0.5, i + 0.5] with its centre at i, as the camera
model's ``cx = (w - 1)/2`` assumes; boxes are in those continuous coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from common.camera import Intrinsics
from common.config.camera import CameraSection
from robot_side.sim.floorplan import FloorPlan, Material, ray_segments
from robot_side.sim.lighting import LightField
from robot_side.sim.people import (HAIR, HEAD_BAND, HEAD_PART, N_BANDS, NECK_BAND, PART_BAND, PART_SLOT,
                                   SHOULDER_BAND, PersonLook, PersonState, band_edges_m, parts_world)
from robot_side.sim.scenario import SensorSpec

# Albedos of the building, and what the glass shows.
_WALL_ALBEDO = {Material.WALL: (0.70, 0.68, 0.62), Material.LAB_WALL: (0.80, 0.80, 0.78),
                Material.DOOR: (0.45, 0.30, 0.18), Material.FRAME: (0.30, 0.26, 0.22), Material.GLASS: (0.85, 0.92, 1.0)}
_FLOOR_ALBEDO, _CEILING_ALBEDO = (0.46, 0.44, 0.40), (0.78, 0.78, 0.76)
_EXPOSURE_TARGET = 0.42  # mean radiance that maps to a well-exposed image
_EXPOSURE_SMOOTH = 0.25
_PAD = 48  # margin of the noise tiles, so each frame takes a random window
_BASELINE_M = 0.075  # Astra IR projector to camera
_NO_DEPTH = 1000.0  # depth given to glass in the z-buffer (behind everything, beyond the valid range)
_RAD_SCALE = 100.0  # background radiance is kept as uint8/16 in hundredths
_PLANE_CELL_M = 0.025
_FOLDS = np.array([0.93, 0.98, 1.02, 1.07], dtype=np.float32)  # brightness of cloth folds
_INV_CELL = 1.0 / _PLANE_CELL_M


class _RowLimit:
    """Half-width (m) allowed at a height: an ellipse for the head, a rounded top of the shoulders."""

    SHOULDER_R = 0.07
    bands = (SHOULDER_BAND, HEAD_BAND, HEAD_BAND + 1)

    def __init__(self, edges: np.ndarray, head_w: float, shoulder_w: float) -> None:
        self.chin, self.top = float(edges[HEAD_BAND]), float(edges[-1])
        self.neck = float(edges[NECK_BAND])
        self.head_w, self.shoulder_w = head_w * 1.05, shoulder_w

    def __call__(self, h: np.ndarray) -> np.ndarray:
        out = np.full(h.shape, np.inf)
        hc, hh = (self.chin + self.top) / 2.0, (self.top - self.chin) / 2.0
        head = (h >= self.chin) & (h < self.top)
        out[head] = self.head_w * np.sqrt(np.clip(1.0 - ((h[head] - hc) / hh) ** 2, 0.0, 1.0)) + 0.01
        r = self.SHOULDER_R
        sh = (h >= self.neck - r) & (h < self.neck)
        out[sh] = self.shoulder_w - r + np.sqrt(np.clip(r * r - (h[sh] - (self.neck - r)) ** 2, 0.0, None)) + 0.005
        return out


@dataclass
class PersonView:
    """Where one person landed in the image."""

    index: int
    distance_m: float  # forward distance of the body's centre from the camera
    full_box: tuple[float, float, float, float]  # unclipped silhouette box (0s when behind the camera)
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


@dataclass
class Rendered:
    """One rendered frame."""

    color: np.ndarray | None  # (H, W, 3) uint8 BGR; None when not asked for
    depth_mm: np.ndarray | None  # (H, W) uint16, 0 = invalid; None when not asked for
    ids: np.ndarray  # (H, W) int16 person index, -1 = no person
    views: list[PersonView]
    exposure: float


class Renderer:
    """Renders a plan with people from a level camera on the robot."""

    def __init__(self, plan: FloorPlan, light: LightField, cam: CameraSection, sensors: SensorSpec, *,
                 noise: bool = True, seed: int = 0, background_scale: int = 2) -> None:
        self.plan, self.light, self.sensors, self.noise, self.seed = plan, light, sensors, noise, seed
        self.intr = Intrinsics.from_config(cam)
        k = self.intr
        self.W, self.H = k.width, k.height
        self.cam_h = cam.mount_height_m
        self.ceiling = plan.ceiling_m
        s = background_scale
        self.bs = s
        self.bw, self.bh = -(-self.W // s), -(-self.H // s)
        # Tangents of background columns/rows (centres of the full-res pixels they stand for).
        self._btan_u = ((s * np.arange(self.bw) + (s - 1) / 2.0 - k.cx) / k.fx)
        btan_v = (s * np.arange(self.bh) + (s - 1) / 2.0 - k.cy) / k.fy  # + down
        with np.errstate(divide="ignore"):
            z_floor = np.where(btan_v > 1e-9, self.cam_h / btan_v, np.inf)
            z_ceil = np.where(btan_v < -1e-9, (self.ceiling - self.cam_h) / -btan_v, np.inf)
        self._row_z = np.minimum(np.minimum(z_floor, z_ceil), 200.0).astype(np.float32)
        self._row_floor = btan_v > 0
        self._btan_v = btan_v.astype(np.float32)
        self._tan_u = ((np.arange(self.W) - k.cx) / k.fx)
        self._wall_albedo = np.zeros((len(Material), 3), dtype=np.float32)
        for mat, rgb in _WALL_ALBEDO.items():
            self._wall_albedo[mat] = rgb[::-1]
        self._floor_albedo = np.array(_FLOOR_ALBEDO[::-1], dtype=np.float32)
        self._ceiling_albedo = np.array(_CEILING_ALBEDO[::-1], dtype=np.float32)
        self._horizon = int(np.argmax(self._row_floor)) if self._row_floor.any() else self.bh  # first floor row
        self._col_index = np.broadcast_to(np.arange(self.bw, dtype=np.float32)[None, :], (self.bh, self.bw))
        self._gain = 1.0
        self._exposure_primed = False
        self._build_plane_raster()
        self._make_noise_tiles(seed)

    # -- noise tiles ------------------------------------------------------------------------
    def _make_noise_tiles(self, seed: int) -> None:
        """Random fields drawn once; each frame reads a window at a random offset (no per-frame RNG cost)."""
        rng = np.random.default_rng([seed, 0xC0105])
        shape = (self.H + _PAD, self.W + _PAD)
        n = rng.normal(0.0, self.sensors.color_noise, size=(*shape, 3)).round()
        self._noise_pos = np.clip(n, 0, 255).astype(np.uint8)
        self._noise_neg = np.clip(-n, 0, 255).astype(np.uint8)
        dn = cv2.blur(rng.normal(size=shape).astype(np.float32), (3, 3)) * 3.0  # ~unit std, 3-px blobs
        self._depth_noise = (dn * self.sensors.depth_sigma_k).astype(np.float32)
        self._uniform = rng.integers(0, 256, size=shape, dtype=np.uint8)

    # -- the frame ----------------------------------------------------------------------------
    def render(self, pose: tuple[float, float, float], looks: list[PersonLook], states: list[PersonState],
               frame: int, *, color: bool = True, depth: bool = True) -> Rendered:
        """Render the view from the robot pose (x, y, yaw) with people in the given states.

        ``color``/``depth`` False: that output is None and not finished (no sensor noise); the id buffer
        and the views are the same either way."""
        want_color, want_depth = color, depth
        rng = np.random.default_rng([self.seed, frame, 0xF4A3E])
        cam = np.array(pose[:2], dtype=np.float64)
        fwd = np.array([math.cos(pose[2]), math.sin(pose[2])])
        right = np.array([fwd[1], -fwd[0]])
        rad, zb, veil, hole_col = self._background(cam, fwd, right)
        gain = self._expose(rad)
        color = cv2.resize(cv2.convertScaleAbs(rad, alpha=gain * 255.0 / _RAD_SCALE), (self.W, self.H),
                           interpolation=cv2.INTER_LINEAR)
        depth = cv2.resize(zb, (self.W, self.H), interpolation=cv2.INTER_NEAREST)
        ids = np.full((self.H, self.W), -1, dtype=np.int16)
        hole_full = np.repeat(hole_col, self.bs)[: self.W]
        veil_full = np.repeat(veil, self.bs)[: self.W]
        hole_p = np.ascontiguousarray(np.broadcast_to(hole_full, (self.H, self.W)))
        order = sorted(range(len(states)), key=lambda i: -float((np.array([states[i].x, states[i].y]) - cam) @ fwd))
        views: list[PersonView] = []
        drawn: list[tuple[PersonView, slice, slice]] = []
        for i in order:
            view, rows, cols = self._person(i, looks[i], states[i], cam, fwd, right, color, depth, ids, hole_p,
                                            veil_full, gain)
            views.append(view)
            if rows is not None:
                drawn.append((view, rows, cols))
        for view, rows, cols in drawn:
            self._measure(view, ids[rows, cols], rows, cols)
        views.sort(key=lambda v: v.index)
        depth_mm = self._depth_out(depth, ids, hole_p, drawn, rng) if want_depth else None
        if not want_color:
            return Rendered(None, depth_mm, ids, views, gain)
        if self.noise and self.sensors.color_noise > 0:
            dy, dx = rng.integers(0, _PAD, size=2)
            cv2.add(color, self._noise_pos[dy:dy + self.H, dx:dx + self.W], dst=color)
            cv2.subtract(color, self._noise_neg[dy:dy + self.H, dx:dx + self.W], dst=color)
        return Rendered(color, depth_mm, ids, views, gain)

    def _expose(self, rad: np.ndarray) -> float:
        if not self.light.levels.auto_exposure:
            return 1.0
        mean = float(rad[::2, ::2].mean()) / _RAD_SCALE
        want = float(np.clip(_EXPOSURE_TARGET / max(mean, 1e-3), 0.35, 2.5))
        if not self._exposure_primed:
            self._gain, self._exposure_primed = want, True
        else:
            self._gain += _EXPOSURE_SMOOTH * (want - self._gain)
        return self._gain

    # -- walls, floor, ceiling ---------------------------------------------------------------
    def _build_plane_raster(self) -> None:
        """Floor and ceiling radiance baked on a world raster: tiles, lamps, zone light and sun."""
        segs = self.plan.segments
        self._px0 = float(min(segs[:, 0].min(), segs[:, 2].min())) - 1.0
        self._py0 = float(min(segs[:, 1].min(), segs[:, 3].min())) - 1.0
        nx = int((max(segs[:, 0].max(), segs[:, 2].max()) + 1.0 - self._px0) / _PLANE_CELL_M) + 1
        ny = int((max(segs[:, 1].max(), segs[:, 3].max()) + 1.0 - self._py0) / _PLANE_CELL_M) + 1
        gx, gy = np.meshgrid((self._px0 + _PLANE_CELL_M * np.arange(nx)).astype(np.float32),
                             (self._py0 + _PLANE_CELL_M * np.arange(ny)).astype(np.float32))
        amb, sun = self.light.at(gx, gy)
        tile = (np.mod(gx, 0.6) < 0.025) | (np.mod(gy, 0.6) < 0.025)
        alb = np.where(tile, 0.8, 1.0).astype(np.float32)[..., None] * self._floor_albedo
        floor = alb * (amb[..., None] * self.light.artificial_bgr + (0.9 * sun)[..., None] * self.light.sun_bgr)
        lamp = (np.mod(gx, 2.4) < 0.6) & (np.mod(gy, 1.1) < 0.35)
        ceiling = self._ceiling_albedo * (amb[..., None] * self.light.artificial_bgr
                                          + (0.1 * sun)[..., None] * self.light.sun_bgr)
        ceiling[lamp] = 2.0
        # One atlas: floor raster, ceiling raster, then two rows that hold this frame's wall colors
        # (plain and trim), so the whole background is a single remap.
        width = max(nx, self.bw)
        atlas = np.zeros((2 * ny + 2, width, 3), dtype=np.uint8)
        atlas[:ny, :nx] = np.clip(floor * _RAD_SCALE, 0, 255)
        atlas[ny:2 * ny, :nx] = np.clip(ceiling * _RAD_SCALE, 0, 255)
        self._atlas = atlas
        self._atlas_n = (nx, ny)

    def _background(self, cam: np.ndarray, fwd: np.ndarray, right: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Radiance x _RAD_SCALE (bh, bw, 3) uint8, z-buffer (bh, bw), glare veil and hole probability per column."""
        dirs = fwd[None, :] + self._btan_u[:, None] * right[None, :]  # forward component 1: t is depth
        t, seg, along = ray_segments(cam, dirs, self.plan.segments)
        t = np.minimum(t, 200.0)
        mat = np.where(seg >= 0, self.plan.materials[np.maximum(seg, 0)], Material.WALL)
        hit = cam[None, :] + (t - 0.02)[:, None] * dirs
        amb_w, sun_w = self.light.at(hit[:, 0], hit[:, 1])
        # Walls: diffuse ambient with a little incidence falloff; glass shows the bright outside.
        e = self.plan.segments[np.maximum(seg, 0)]
        ev = e[:, 2:] - e[:, :2]
        n = np.stack([-ev[:, 1], ev[:, 0]], axis=1) / np.maximum(np.hypot(ev[:, 0], ev[:, 1]), 1e-9)[:, None]
        inc = np.abs((n * dirs).sum(axis=1)) / np.hypot(dirs[:, 0], dirs[:, 1])
        wall_light = (amb_w * (0.8 + 0.2 * inc))[:, None] * self.light.artificial_bgr + \
            (0.3 * sun_w)[:, None] * self.light.sun_bgr
        wall_rad = self._wall_albedo[mat] * wall_light
        panel = (np.mod(along, 1.0) < 0.06) | (np.mod(along, 1.0) > 0.94)
        wall_rad[(mat == Material.DOOR) & panel] *= 0.6
        glass = mat == Material.GLASS
        outside = self.light.levels.outside
        mullion = np.mod(along, 1.1) < 0.07
        wall_rad[glass] = np.where(mullion[glass, None], 0.12, outside * self._wall_albedo[Material.GLASS])
        # Veiling glare: light scattered in the lens from bright glass spreads across neighbouring columns.
        t32 = t.astype(np.float32)
        is_wall = t32[None, :] < self._row_z[:, None]  # (bh, bw)
        veil = np.zeros(self.bw, dtype=np.float32)
        if self.light.levels.glare > 0 and glass.any():
            glass_rows = is_wall.mean(axis=0) * glass
            k = max(3, self.bw // 6) | 1
            veil = (np.convolve(glass_rows * outside, np.ones(k) / k, mode="same") * self.light.levels.glare
                    ).astype(np.float32)
        nx, ny = self._atlas_n
        wall_u8 = np.clip(wall_rad * _RAD_SCALE, 0, 255).astype(np.uint8)
        self._atlas[2 * ny, :self.bw] = wall_u8
        self._atlas[2 * ny + 1, :self.bw] = wall_u8 // 3  # skirting board, transom across the glass
        # Floor and ceiling: the world point of every pixel, as coordinates in the atlas.
        zr = self._row_z[:, None]
        mx = (float(cam[0]) - self._px0) * _INV_CELL + zr * (dirs[None, :, 0] * _INV_CELL).astype(np.float32)
        my = (float(cam[1]) - self._py0) * _INV_CELL + zr * (dirs[None, :, 1] * _INV_CELL).astype(np.float32)
        np.clip(mx, 0, nx - 1, out=mx)
        np.clip(my, 0, ny - 1, out=my)
        my[:self._horizon] += ny  # ceiling rows read the ceiling raster
        wall_h = self.cam_h - self._btan_v[:, None] * t32[None, :]
        trim = np.where(glass[None, :], np.abs(wall_h - 2.1) < 0.05, wall_h < 0.1)
        np.copyto(mx, self._col_index, where=is_wall)
        np.copyto(my, np.float32(2 * ny) + trim, where=is_wall)
        rad = cv2.remap(self._atlas, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if veil.any():  # glare over the floor and ceiling too
            v8 = np.clip(veil * _RAD_SCALE, 0, 255).astype(np.uint8)
            cv2.add(rad, np.ascontiguousarray(np.broadcast_to(v8[None, :, None], rad.shape)), dst=rad)
        zb = np.where(is_wall, np.where(glass, _NO_DEPTH, t32)[None, :], self._row_z[:, None]).astype(np.float32)
        # Depth holes per column: base rate plus IR washed out where the sun is strong.
        sens = self.sensors
        hole_col = np.clip(sens.depth_holes + sens.depth_sun_holes * np.minimum(sun_w, 1.0), 0, 1)
        return rad, zb, veil, (hole_col * 255).astype(np.uint8)

    # -- people -------------------------------------------------------------------------------
    def _person(self, index: int, look: PersonLook, st: PersonState, cam: np.ndarray, fwd: np.ndarray,
                right: np.ndarray, color: np.ndarray, depth: np.ndarray, ids: np.ndarray, hole_p: np.ndarray,
                veil: np.ndarray, gain: float) -> tuple[PersonView, slice | None, slice | None]:
        k = self.intr
        rel0 = np.array([st.x, st.y]) - cam
        z0 = float(rel0 @ fwd)
        none = PersonView(index, z0, (0.0, 0.0, 0.0, 0.0), 0)
        if z0 < 0.25:
            return none, None, None
        centres, er, ef, a, b = parts_world(look, st)
        rel = centres - cam
        zc, xc = rel @ fwd, rel @ right
        if zc.min() < 0.1:
            return none, None, None
        dist = np.hypot(rel[:, 0], rel[:, 1])
        vd = rel / dist[:, None]
        perp = np.stack([-vd[:, 1], vd[:, 0]], axis=1)
        w = np.hypot(a * (perp @ er), b * (perp @ ef))
        half_depth = np.hypot(a * (vd @ er), b * (vd @ ef))
        u_lo = k.cx + k.fx * (xc - w) / zc
        u_hi = k.cx + k.fx * (xc + w) / zc
        c0, c1 = int(math.ceil(u_lo.min() - 0.5)), int(math.floor(u_hi.max() + 0.5))
        edges = band_edges_m(look, st)
        v_edges = k.cy + k.fy * (self.cam_h - edges) / z0  # decreasing with height
        r0, r1 = int(math.ceil(v_edges[-1])), int(math.floor(v_edges[0]))
        full_box = (c0 - 0.5, v_edges[-1], c1 + 0.5, v_edges[0])
        if c1 < c0 or r1 < r0:
            return none, None, None
        # Column profiles of every part over the unclipped columns.
        uu = np.arange(c0, c1 + 1)
        tan = (uu - k.cx) / k.fx
        q = (tan[None, :] * zc[:, None] - xc[:, None]) / w[:, None]  # (K, C) lateral position in half-widths
        inside = np.abs(q) < 1.0
        cosq = np.sqrt(np.clip(1.0 - q * q, 0.0, 1.0))
        dk = np.where(inside, zc[:, None] - half_depth[:, None] * cosq, np.inf)
        # Shading: ambient with cylinder falloff, plus the sun on the side that faces it.
        amb, sun = self.light.at(np.array(st.x), np.array(st.y))
        to_sun = self.light.to_sun
        lx, lz = float(to_sun @ right), float(to_sun @ fwd)
        sun_term = float(sun) * np.maximum(0.0, q * lx - cosq * lz)
        amb_term = float(amb) * (0.55 + 0.45 * cosq)
        slots = PART_SLOT.copy()
        if float(vd[HEAD_PART] @ ef) > 0.2:  # seen from behind: the head is hair
            slots[HEAD_PART] = HAIR
        alb = look.palette_bgr[slots]  # (K, 3)
        part_rad = alb[:, None, :] * (amb_term[..., None] * self.light.artificial_bgr
                                      + sun_term[..., None] * self.light.sun_bgr)  # (K, C, 3)
        # Per band, the nearest part in each column.
        member = PART_BAND[None, :] == np.arange(N_BANDS)[:, None]  # (B, K)
        db = np.where(member[:, :, None], dk[None, :, :], np.inf)  # (B, K, C)
        kbest = np.argmin(db, axis=1)  # (B, C)
        cidx = np.arange(len(uu))[None, :]
        band_depth = np.concatenate([db[np.arange(N_BANDS)[:, None], kbest, cidx], np.full((1, len(uu)), np.inf)])
        band_rad = np.concatenate([part_rad[kbest, cidx], np.zeros((1, len(uu), 3))]).astype(np.float32)
        # Round the head and the shoulders: a half-width limit per row, relative to the body's axis.
        lat = tan * z0 - float(rel0 @ right)
        covered = np.isfinite(band_depth[:N_BANDS])
        shoulder_w = float(np.abs(lat[covered[SHOULDER_BAND]]).max()) if covered[SHOULDER_BAND].any() else 0.0
        limit = _RowLimit(edges, float(w[HEAD_PART]), shoulder_w)
        fl = np.floor(v_edges)
        band_rows = fl[:-1] - fl[1:]  # rows per band, unclipped: i in (v_edges[b+1], v_edges[b]]
        full_px = int(np.sum(band_rows * covered.sum(axis=1)))
        for band in limit.bands:
            rows_b = np.arange(fl[band + 1] + 1, fl[band] + 1)
            absl = np.sort(np.abs(lat[covered[band]]))
            inside_n = np.searchsorted(absl, limit(self.cam_h - (rows_b - k.cy) * z0 / k.fy))
            full_px -= int(len(absl) * len(rows_b) - inside_n.sum())
        view = PersonView(index, z0, full_box, full_px)
        # Clip to the image.
        rr0, rr1, cc0, cc1 = max(r0, 0), min(r1, self.H - 1), max(c0, 0), min(c1, self.W - 1)
        if rr1 < rr0 or cc1 < cc0:
            return view, None, None
        rows_v = np.arange(rr0, rr1 + 1)
        h_rows = self.cam_h - (rows_v - k.cy) * z0 / k.fy
        band_of_row = np.searchsorted(edges, h_rows, side="right") - 1
        band_of_row = np.where((band_of_row >= 0) & (band_of_row < N_BANDS), band_of_row, N_BANDS)
        cs = slice(cc0 - c0, cc1 - c0 + 1)
        d_roi = band_depth[:, cs].astype(np.float32)[band_of_row]
        rows, cols = slice(rr0, rr1 + 1), slice(cc0, cc1 + 1)
        zview = depth[rows, cols]
        m = np.abs(lat[cs])[None, :] < limit(h_rows)[:, None]
        m &= np.isfinite(d_roi)
        view.in_image_px = int(np.count_nonzero(m))
        m &= d_roi < zview
        if not m.any():
            return view, rows, cols
        # Colors: one small table per (band, fold level) and column, so the ROI is a single uint8 gather.
        # Cloth folds shade rows in bands of ~7 cm, fixed to the body, on top of the cylinder shading.
        fold = 0.5 + 0.5 * np.sin(2.0 * np.pi * (h_rows - edges[0]) / 0.14 + 1.7 * index)
        sub_of_row = band_of_row * _FOLDS.size + np.minimum((fold * _FOLDS.size).astype(np.intp), _FOLDS.size - 1)
        table = (band_rad[:, None, cs, :] * _FOLDS[None, :, None, None] + veil[None, None, cols, None]) * (gain * 255.0)
        table = np.clip(table, 0, 255).astype(np.uint8).reshape(-1, cc1 - cc0 + 1, 3)
        np.copyto(zview, d_roi, where=m)
        np.copyto(ids[rows, cols], np.int16(index), where=m)
        np.copyto(color[rows, cols], table[sub_of_row], where=m[..., None])
        sens = self.sensors  # IR return of this body: washed out by sun, swallowed by black cloth
        p_hole = sens.depth_holes + sens.depth_sun_holes * min(float(sun), 1.0) + sens.depth_dark_holes * look.darkness
        np.copyto(hole_p[rows, cols], np.uint8(min(255, int(255 * p_hole))), where=m)
        return view, rows, cols

    def _measure(self, view: PersonView, ids_roi: np.ndarray, rows: slice, cols: slice) -> None:
        """Visible box and pixel count of a person from the final id buffer."""
        mask = ids_roi == view.index
        n = int(mask.sum())
        view.visible_px = n
        if n == 0:
            return
        ry = np.flatnonzero(mask.any(axis=1))
        cx = np.flatnonzero(mask.any(axis=0))
        view.box = (cols.start + cx[0] - 0.5, rows.start + ry[0] - 0.5, cols.start + cx[-1] + 0.5,
                    rows.start + ry[-1] + 0.5)

    # -- depth ---------------------------------------------------------------------------------
    def _depth_out(self, z: np.ndarray, ids: np.ndarray, hole_p: np.ndarray,
                   drawn: list[tuple[PersonView, slice, slice]], rng: np.random.Generator) -> np.ndarray:
        sens = self.sensors
        if not self.noise:
            z = np.where(z >= _NO_DEPTH, 0.0, z)
            return np.clip(z * 1000.0 + 0.5, 0, 65535).astype(np.uint16)
        dy, dx = rng.integers(0, _PAD, size=2)
        noisy = z * z
        noisy *= self._depth_noise[dy:dy + self.H, dx:dx + self.W]
        z = noisy.__iadd__(z)
        invalid = (z < sens.depth_min_m) | (z > sens.depth_max_m)
        dy, dx = rng.integers(0, _PAD, size=2)
        invalid |= self._uniform[dy:dy + self.H, dx:dx + self.W] < hole_p
        if sens.depth_shadow:
            self._shadows(z, ids, drawn, invalid)
        if rng.random() < sens.depth_dropout:
            h, w = int(self.H * rng.uniform(0.3, 0.8)), int(self.W * rng.uniform(0.3, 0.8))
            y0, x0 = int(rng.integers(0, self.H - h + 1)), int(rng.integers(0, self.W - w + 1))
            invalid[y0:y0 + h, x0:x0 + w] = True
        np.copyto(z, 0.0, where=invalid)
        return (z * 1000.0 + 0.5).astype(np.uint16)

    def _shadows(self, z: np.ndarray, ids: np.ndarray, drawn: list[tuple[PersonView, slice, slice]],
                 invalid: np.ndarray) -> None:
        """The projector, 7.5 cm to the side, casts an IR shadow on the background right of a person."""
        for view, rows, cols in drawn:
            if view.visible_px == 0:
                continue
            far = view.distance_m + 1.0
            width = int(self.intr.fx * _BASELINE_M * (1.0 / view.distance_m - 1.0 / far))
            if width < 1:
                continue
            c1 = min(self.W, cols.stop + width)
            mask = (ids[rows, cols.start:c1] == view.index).astype(np.uint8)
            kernel = np.ones((1, 2 * width + 1), dtype=np.uint8)
            kernel[0, width + 1:] = 0  # extend to the right only
            grown = cv2.dilate(mask, kernel, anchor=(width, 0)).astype(bool)
            shadow = grown & (mask == 0) & (z[rows, cols.start:c1] > view.distance_m + 0.3)
            invalid[rows, cols.start:c1] |= shadow
