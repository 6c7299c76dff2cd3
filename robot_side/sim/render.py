"""The RGB-D camera: color, depth in mm and a person-id buffer, vectorised with numpy.

The camera is level, so every image column is one horizontal ray and walls (vertical,
floor to ceiling) cover one run of rows per column: the background is a column ray cast
plus per-row floor/ceiling planes, rendered at 1/``background_scale`` resolution and
upscaled, and kept for the last pose (the walls do not move: exact). People are
articulated bodies drawn by robot_side.sim.people_layer with exact depth and ids; the depth
image is what a structured-light sensor makes of the z-buffer (robot_side.sim.depth_sensor);
color gets sensor noise and the optics' blur.

What is rendered is the caller's choice (``render(..., color=..., depth=...)``): the ids and the
views (the truth) always; color and depth only when asked, and the same pixels either way.

Pixel convention: pixel i covers [i - 0.5, i + 0.5] with its centre at i, as the camera
model's ``cx = (w - 1)/2`` assumes; boxes are in those continuous coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from common.camera import Intrinsics
from common.config.camera import CameraSection
from robot_side.sim import background_kernels
from robot_side.sim.floorplan import FloorPlan, Material, ray_segments
from robot_side.sim.lighting import LightField
from robot_side.sim.people import PersonLook, PersonState, bodies_of
from robot_side.sim.depth_sensor import NO_DEPTH_M, HoleChances, StructuredLight
from robot_side.sim.people_layer import Crowd, PeopleLayer, PersonView
from robot_side.sim.viewpoint import CameraPose
from robot_side.sim.scenario import SensorSpec

# Albedos of the building, and what the glass shows.
_WALL_ALBEDO = {Material.WALL: (0.70, 0.68, 0.62), Material.LAB_WALL: (0.80, 0.80, 0.78),
                Material.DOOR: (0.45, 0.30, 0.18), Material.FRAME: (0.30, 0.26, 0.22), Material.GLASS: (0.85, 0.92, 1.0)}
_FLOOR_ALBEDO, _CEILING_ALBEDO = (0.46, 0.44, 0.40), (0.78, 0.78, 0.76)
_EXPOSURE_TARGET = 0.42  # mean radiance that maps to a well-exposed image
_EXPOSURE_SMOOTH = 0.25
_PAD = 48  # margin of the noise tiles, so each frame takes a random window
_RAD_SCALE = 100.0  # background radiance is kept as uint8/16 in hundredths
_PLANE_CELL_M = 0.025
_INV_CELL = 1.0 / _PLANE_CELL_M
# Baked floor/ceiling atlases by plan and light: a benchmark worker's runs of one map share one (0.4 s each).
_ATLASES: dict[tuple, tuple[np.ndarray, tuple[int, int], float, float]] = {}
_ATLASES_KEPT = 4


def _blur_radius(sigma: float) -> int:
    """Half the kernel OpenCV's GaussianBlur picks for 8-bit images at this sigma."""
    return (int(round(sigma * 3 * 2 + 1)) | 1) // 2 if sigma > 0 else 0


class _Windows:
    """Color regions: their pixel bounds, the larger windows whose pixels they depend on, and a mask of those."""

    def __init__(self, regions: Sequence[tuple[int, int, int, int]], width: int, height: int, margin: int) -> None:
        self.regions, self.work = [], []
        self.mask = np.zeros((height, width), dtype=bool)
        for u0, v0, u1, v1 in regions:
            c0, r0, c1, r1 = max(int(u0), 0), max(int(v0), 0), min(int(u1), width), min(int(v1), height)
            if c1 <= c0 or r1 <= r0:
                continue
            self.regions.append((r0, r1, c0, c1))
            work = (max(r0 - margin, 0), min(r1 + margin, height), max(c0 - margin, 0), min(c1 + margin, width))
            self.work.append(work)
            self.mask[work[0]:work[1], work[2]:work[3]] = True


@dataclass(frozen=True)
class _Background:
    """Walls, floor and ceiling from one pose, at 1/background_scale resolution."""

    radiance: np.ndarray  # (bh, bw, 3) uint8, radiance x _RAD_SCALE
    z: np.ndarray         # (bh, bw) float32 m (NO_DEPTH_M: glass)
    veil: np.ndarray      # (bw,) glare per column
    hole: np.ndarray      # (bw,) uint8 depth hole probability x 255 per column
    mean_radiance: float  # what the auto exposure sees


@dataclass
class Rendered:
    """One rendered frame (``color`` / ``depth_mm`` are None when they were not asked for)."""

    color: np.ndarray | None  # (H, W, 3) uint8 BGR
    depth_mm: np.ndarray | None  # (H, W) uint16, 0 = invalid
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
        self._wall_albedo = np.zeros((len(Material), 3), dtype=np.float32)
        for mat, rgb in _WALL_ALBEDO.items():
            self._wall_albedo[mat] = rgb[::-1]
        self._floor_albedo = np.array(_FLOOR_ALBEDO[::-1], dtype=np.float32)
        self._ceiling_albedo = np.array(_CEILING_ALBEDO[::-1], dtype=np.float32)
        self._horizon = int(np.argmax(self._row_floor)) if self._row_floor.any() else self.bh  # first floor row
        self._gain = 1.0
        self._exposure_primed = False
        self.people = PeopleLayer(self.intr, light)
        self._build_plane_raster()
        self._make_noise_tiles(seed)
        self.depth_sensor = StructuredLight(self.intr, sensors, seed=seed, noise=noise)
        self._cached: tuple[tuple[float, float, float], _Background] | None = None

    # -- noise tiles ------------------------------------------------------------------------
    def _make_noise_tiles(self, seed: int) -> None:
        """Random fields drawn once; each frame reads a window at a random offset (no per-frame RNG cost)."""
        rng = np.random.default_rng([seed, 0xC0105])
        shape = (self.H + _PAD, self.W + _PAD)
        n = rng.normal(0.0, self.sensors.color_noise, size=(*shape, 3)).round()
        self._noise_pos = np.clip(n, 0, 255).astype(np.uint8)
        self._noise_neg = np.clip(-n, 0, 255).astype(np.uint8)

    # -- the frame ----------------------------------------------------------------------------
    def render(self, pose: tuple[float, float, float], looks: list[PersonLook], states: list[PersonState],
               frame: int, *, color: bool = True, depth: bool = True,
               color_regions: Sequence[tuple[int, int, int, int]] | None = None,
               depth_regions: Sequence[tuple[int, int, int, int]] | None = None) -> Rendered:
        """Render the view from the robot pose (x, y, yaw) with people in the given states.

        The id buffer and the people's views (the truth) are always made; ``color`` and ``depth`` say whether
        to make those images too (None in the result when not). ``color_regions`` — boxes (u0, v0, u1, v1),
        pixel bounds with u1, v1 exclusive — asks for the color only there: inside them it is the same as a
        full render's, outside it is black; ``depth_regions`` the same for the depth (0 outside). What is made
        does not depend on what else is asked for: the same frame gives the same pixels either way."""
        rng = np.random.default_rng([self.seed, frame, 0xF4A3E])
        noise_at = rng.integers(0, _PAD, size=2)  # drawn first, whatever is rendered, so frames stay the same
        cam = np.array(pose[:2], dtype=np.float64)
        fwd = np.array([math.cos(pose[2]), math.sin(pose[2])])
        bg = self._background_of(pose)
        gain = self._expose(bg.mean_radiance)
        zb = cv2.resize(bg.z, (self.W, self.H), interpolation=cv2.INTER_NEAREST)
        img = None
        if color:
            img = cv2.resize(cv2.convertScaleAbs(bg.radiance, alpha=gain * 255.0 / _RAD_SCALE), (self.W, self.H),
                             interpolation=cv2.INTER_LINEAR)
        ids = np.full((self.H, self.W), -1, dtype=np.int16)
        veil_full = np.repeat(bg.veil, self.bs)[: self.W]
        campose = CameraPose(float(cam[0]), float(cam[1]), self.cam_h, fwd)
        palettes = np.stack([look.palette_bgr for look in looks]) if looks else np.zeros((0, 5, 3), np.float32)
        positions = np.array([[st.x, st.y] for st in states]).reshape(-1, 2)
        crowd = self.people.crowd(bodies_of(looks, states), palettes, positions)
        z = zb.copy() if depth else None
        windows = None if color_regions is None else _Windows(color_regions, self.W, self.H,
                                                               _blur_radius(self.sensors.color_blur_px) + 2)
        views = self.people.draw(campose, crowd, zb, color=img, depth=z, ids=ids, gain=gain, veil=veil_full,
                                 color_mask=None if windows is None else windows.mask)
        depth_mm = None
        if depth:
            depth_mm = self.depth_sensor.measure(z, self._hole_chances(bg, ids, looks, crowd, views), rng,
                                                 depth_regions)
        if img is not None:
            img = self._camera(img, noise_at, windows)
        return Rendered(img, depth_mm, ids, views, gain)

    def _camera(self, img: np.ndarray, noise_at: np.ndarray, windows: "_Windows | None") -> np.ndarray:
        """Sensor noise, then the optics' blur; over the whole image or only the asked-for windows."""
        dy, dx = noise_at
        noisy = self.noise and self.sensors.color_noise > 0
        blur = self.sensors.color_blur_px
        if windows is None:
            if noisy:
                cv2.add(img, self._noise_pos[dy:dy + self.H, dx:dx + self.W], dst=img)
                cv2.subtract(img, self._noise_neg[dy:dy + self.H, dx:dx + self.W], dst=img)
            return cv2.GaussianBlur(img, (0, 0), blur) if blur > 0 else img
        out = np.zeros_like(img)
        for (r0, r1, c0, c1), (w0, w1, x0, x1) in zip(windows.regions, windows.work):
            crop = img[w0:w1, x0:x1].copy()  # the region and a margin: the blur reads that far
            if noisy:
                cv2.add(crop, self._noise_pos[dy + w0:dy + w1, dx + x0:dx + x1], dst=crop)
                cv2.subtract(crop, self._noise_neg[dy + w0:dy + w1, dx + x0:dx + x1], dst=crop)
            if blur > 0:
                crop = self._blur_window(crop, (w0, w1, x0, x1))
            out[r0:r1, c0:c1] = crop[r0 - w0:r1 - w0, c0 - x0:c1 - x0]
        return out

    def _blur_window(self, crop: np.ndarray, window: tuple[int, int, int, int]) -> np.ndarray:
        """The blur of a window as the whole image's blur gives it inside (the image's own border reflects)."""
        w0, w1, x0, x1 = window
        r = _blur_radius(self.sensors.color_blur_px)
        # Where the window is the image's border, reflect as the full image does; elsewhere the margin is real.
        pad = (r if w0 == 0 else 0, r if w1 == self.H else 0, r if x0 == 0 else 0, r if x1 == self.W else 0)
        padded = cv2.copyMakeBorder(crop, *pad, cv2.BORDER_REFLECT_101)
        blurred = cv2.GaussianBlur(padded, (0, 0), self.sensors.color_blur_px)
        return blurred[pad[0]:pad[0] + crop.shape[0], pad[2]:pad[2] + crop.shape[1]]

    def _hole_chances(self, bg: "_Background", ids: np.ndarray, looks: list[PersonLook], crowd: Crowd,
                      views: list[PersonView]) -> HoleChances:
        """The chance that too little IR comes back: the background's per column, and each person's by the
        darkness of their clothes and the sun where they stand."""
        sens = self.sensors
        people = []
        for v in views:
            if v.visible_px:
                p = sens.depth_holes + sens.depth_sun_holes * min(float(crowd.sun[v.index]), 1.0) \
                    + sens.depth_dark_holes * looks[v.index].darkness
                people.append((v.index, int(np.clip(255.0 * p, 0, 255))))
        return HoleChances(np.repeat(bg.hole, self.bs)[: self.W], ids, people, len(views))

    def _expose(self, mean: float) -> float:
        """The camera's gain for a view of this mean radiance: auto exposure, smoothed over frames."""
        if not self.light.levels.auto_exposure:
            return 1.0
        want = float(np.clip(_EXPOSURE_TARGET / max(mean, 1e-3), 0.35, 2.5))
        if not self._exposure_primed:
            self._gain, self._exposure_primed = want, True
        else:
            self._gain += _EXPOSURE_SMOOTH * (want - self._gain)
        return self._gain

    # -- walls, floor, ceiling ---------------------------------------------------------------
    def _build_plane_raster(self) -> None:
        """This renderer's copy of the atlas of its plan and light (baked once per process: its rows of wall
        colors are rewritten every frame, the floor and ceiling never)."""
        plan = self.plan
        key = (plan.name, plan.segments.tobytes(), plan.materials.tobytes(), plan.zones, plan.ceiling_m,
               plan.sun_zone, plan.sun_x, self.light.levels, self.bw)
        if key not in _ATLASES:
            if len(_ATLASES) >= _ATLASES_KEPT:
                _ATLASES.pop(next(iter(_ATLASES)))
            _ATLASES[key] = self._bake_plane_raster()
        atlas, self._atlas_n, self._px0, self._py0 = _ATLASES[key]
        self._atlas = atlas.copy()

    def _bake_plane_raster(self) -> tuple[np.ndarray, tuple[int, int], float, float]:
        """Floor and ceiling radiance baked on a world raster: tiles, lamps, zone light and sun; the atlas, its
        raster size (nx, ny) and the raster's origin."""
        segs = self.plan.segments
        px0 = float(min(segs[:, 0].min(), segs[:, 2].min())) - 1.0
        py0 = float(min(segs[:, 1].min(), segs[:, 3].min())) - 1.0
        nx = int((max(segs[:, 0].max(), segs[:, 2].max()) + 1.0 - px0) / _PLANE_CELL_M) + 1
        ny = int((max(segs[:, 1].max(), segs[:, 3].max()) + 1.0 - py0) / _PLANE_CELL_M) + 1
        gx, gy = np.meshgrid((px0 + _PLANE_CELL_M * np.arange(nx)).astype(np.float32),
                             (py0 + _PLANE_CELL_M * np.arange(ny)).astype(np.float32))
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
        atlas.flags.writeable = False  # the cached original: renderers write into their own copies
        return atlas, (nx, ny), px0, py0

    def _background_of(self, pose: tuple[float, float, float]) -> "_Background":
        """The background of a pose; the last one is kept, as the walls do not move (exact, not approximate)."""
        key = (float(pose[0]), float(pose[1]), float(pose[2]))
        if self._cached is None or self._cached[0] != key:
            cam = np.array(key[:2])
            fwd = np.array([math.cos(key[2]), math.sin(key[2])])
            rad, zb, veil, hole = self._background(cam, fwd, np.array([fwd[1], -fwd[0]]))
            self._cached = (key, _Background(rad, zb, veil, hole, float(rad[::2, ::2].mean()) / _RAD_SCALE))
        return self._cached[1]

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
        # Floor and ceiling: the world point of every pixel, as coordinates in the atlas; walls: their row.
        mx = np.empty((self.bh, self.bw), dtype=np.float32)
        my = np.empty((self.bh, self.bw), dtype=np.float32)
        zb = np.empty((self.bh, self.bw), dtype=np.float32)
        background_kernels.maps(t32, glass, (dirs[:, 0] * _INV_CELL).astype(np.float32),
                                (dirs[:, 1] * _INV_CELL).astype(np.float32), self._row_z, self._btan_v, self._horizon,
                                (float(cam[0]) - self._px0) * _INV_CELL, (float(cam[1]) - self._py0) * _INV_CELL,
                                self.cam_h, nx, ny, NO_DEPTH_M, mx, my, zb)
        rad = cv2.remap(self._atlas, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if veil.any():  # glare over the floor and ceiling too
            background_kernels.add_veil(rad, np.clip(veil * _RAD_SCALE, 0, 255).astype(np.uint8))
        # Depth holes per column: base rate plus IR washed out where the sun is strong.
        sens = self.sensors
        hole_col = np.clip(sens.depth_holes + sens.depth_sun_holes * np.minimum(sun_w, 1.0), 0, 1)
        return rad, zb, veil, (hole_col * 255).astype(np.uint8)
