"""People's pixels in one compiled pass (numba): the ray cast against the part drawn there, its texture, its light.

robot_side.sim.people_layer decides which pixels are sampled and on which part; this module does what
each sample costs. With numpy that was some two hundred passes over the samples a frame (the ray
casts of ellipsoids and torso sections, the face, hair and cloth textures, the light), 4–5 ms; here
each sample is worked once, in the float32 operations the numpy expressions performed, in the same
order (numba neither reassociates nor fuses them without ``fastmath``).

* Ellipsoids (``ellipsoids.py``): the ray d = K⁻¹(u, v, 1) meets x = c + M·s at the z-depth t of
  |t·M⁻¹d − M⁻¹c|² = 1; the point s on the unit sphere gives the normal M⁻ᵀ·s and the texture place.
* The torso (``sections.py``): the ray's horizontal part meets the ellipse of the height it has there;
  two refinements of that height; the normal from the gradient of (r/A(z))² + (f/B(z))² − 1.
* Textures are functions of the point on each part (its own r, f, z axes), so they move with the body: a
  face (eyes, brows, mouth) on the front of the head, hair over its top, back and nape, ears; a short
  sleeve over the upper arm; the shirt between collar and hem over the torso, trousers below; cloth folds
  and grain. The same function for everyone: two people in the same shirt look the same in the shirt.
* Light: the scene's artificial light as a sky-like ambient (brighter from above) plus the ceiling lamps
  as a broad key light from above, and the sun from its direction, each Lambertian on the pixel's
  normal; a sheen on hair and skin.

Compiled once and cached beside this file (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.ndimage import gaussian_filter

from robot_side.sim import body

# Palette slots of robot_side.sim.people.PersonLook.palette_bgr.
SHIRT, TROUSERS, SKIN, HAIR, SHOES = range(5)
SLOT_OF = np.array([SHIRT, TROUSERS, SKIN, SKIN, SHIRT, SHIRT, SHOES], dtype=np.int64)  # per body material
TILE = 64
HEAD, SLEEVE, TORSO = body.HEAD, body.SLEEVE, body.TORSO
COLLAR, HEM = np.float32(body.COLLAR), np.float32(body.HEM)
FRONT_M = 0.09  # the first guess of where a ray meets the torso: this much before its axis
KEY = np.array([0.0, -0.93, -0.37], dtype=np.float32)  # towards the ceiling lamps: above, a little behind the camera
# The half vector of the key light and the view: float32 sum over a float64 norm (float64, as it always was).
KEY_HALF = (KEY + np.array([0.0, 0.0, -1.0], dtype=np.float32)) / np.linalg.norm(KEY + np.array([0.0, 0.0, -1.0]))
_F = np.float32


def _periodic_noise(rng: np.random.Generator, sigma: float) -> np.ndarray:
    """A tileable field of unit std: white noise blurred with wrap-around."""
    field = gaussian_filter(rng.normal(size=(TILE, TILE)), sigma, mode="wrap")
    return (field / field.std()).astype(np.float32)


def _tiles() -> tuple[np.ndarray, np.ndarray]:
    """Fold (soft, ~10 cm) and grain (fine) brightness fields, fixed for everyone."""
    rng = np.random.default_rng(0xF01D)
    return _periodic_noise(rng, 3.0), _periodic_noise(rng, 0.7)


FOLDS, GRAIN = _tiles()


@njit(cache=True, error_model="numpy", inline="always")
def _ellipsoid(a: float, b: float, g: np.ndarray, k: int) -> tuple:
    """Depth, point on the unit sphere and unit normal where ray (a, b, 1) meets ellipsoid k of table ``g``."""
    d0 = g[0, k] * a + g[1, k] * b + g[2, k]
    d1 = g[3, k] * a + g[4, k] * b + g[5, k]
    d2 = g[6, k] * a + g[7, k] * b + g[8, k]
    dd = d0 * d0 + d1 * d1 + d2 * d2
    de = d0 * g[9, k] + d1 * g[10, k] + d2 * g[11, k]
    root = de * de - dd * g[12, k]
    root = np.sqrt(np.maximum(root, _F(0.0)))
    t = (de - root) / dd
    s0, s1, s2 = d0 * t - g[9, k], d1 * t - g[10, k], d2 * t - g[11, k]
    n0 = g[0, k] * s0 + g[3, k] * s1 + g[6, k] * s2
    n1 = g[1, k] * s0 + g[4, k] * s1 + g[7, k] * s2
    n2 = g[2, k] * s0 + g[5, k] * s1 + g[8, k] * s2
    inv_len = _F(1.0) / np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    return t, s0, s1, s2, n0 * inv_len, n1 * inv_len, n2 * inv_len


@njit(cache=True, error_model="numpy", inline="always")
def _row(z: float, base: float, k: float, n: int) -> int:
    """The section table's row of height z (TorsoShape.rows, clipped as np.take(mode="clip") clips)."""
    i = int((z - base) * k + _F(0.5))
    return min(max(i, 0), n - 1)


@njit(cache=True, error_model="numpy", inline="always")
def _torso(m: float, bv: float, p: np.ndarray, table: np.ndarray) -> tuple:
    """Depth, (r/A, f/B, height share) and unit normal where ray (m, bv, 1) meets a torso; ``p`` its frame:
    er, ef, h_r, h_f, first depth guess, camera height, table base, rows per m, bob, 1/stature (float32)."""
    er0, er1, ef0, ef1, h_r, h_f, t0, cam_h, base, k, bob, inv_stature = (
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11])
    n = table.shape[1]
    g_r, g_f = m * er0 + er1, m * ef0 + ef1
    t = t0
    for _ in range(2):  # the height where the ray meets the surface, then the section of that height
        z = cam_h - bv * t
        i = _row(z, base, k, n)
        gr, gf = g_r * table[0, i], g_f * table[1, i]
        hr, hf = h_r * table[0, i], h_f * table[1, i]
        gg = gr * gr + gf * gf
        gh = gr * hr + gf * hf
        root = gh * gh - gg * (hr * hr + hf * hf - _F(1.0))
        root = np.maximum(root, _F(0.0))
        t = (gh - np.sqrt(root)) / gg
    z = cam_h - bv * t
    i = _row(z, base, k, n)
    q_r, q_f = t * g_r - h_r, t * g_f - h_f
    lr, lf = q_r * table[0, i], q_f * table[1, i]
    nr, nf = lr * table[0, i], lf * table[1, i]
    nz = -(lr * lr * table[4, i] * table[0, i] + lf * lf * table[5, i] * table[1, i])
    nx, ny = nr * er0 + nf * ef0, -nz
    nzc = nr * er1 + nf * ef1
    inv_len = _F(1.0) / np.sqrt(nx * nx + ny * ny + nzc * nzc)
    return t, lr, lf, (z - bob) * inv_stature, nx * inv_len, ny * inv_len, nzc * inv_len


@njit(cache=True, error_model="numpy", inline="always")
def _grain_index(v: float) -> int:
    return int(v) % TILE


@njit(cache=True, error_model="numpy", inline="always")
def _albedo_scale(material: int, person: int, r: float, f: float, z: float) -> tuple:
    """The palette slot of a point on a part, and its texture's brightness factor (the fold and grain tiles are
    the module's constants)."""
    folds, grain = FOLDS, GRAIN
    slot = SLOT_OF[material]
    scale = _F(1.0)
    if material == HEAD:
        ar = np.abs(r)
        hair = (z > _F(0.42) - _F(0.12) * ar) or ((f < _F(0.12)) and (z > _F(-0.12))) or \
            ((f < _F(-0.35)) and (z > _F(-0.78)))
        ear = (ar > _F(0.9)) and (np.abs(z + _F(0.05)) < _F(0.22)) and (np.abs(f) < _F(0.22))
        hair = hair and not ear
        front = f > _F(0.55)
        eye = front and (np.abs(ar - _F(0.36)) < _F(0.13)) and (np.abs(z - _F(0.10)) < _F(0.06))
        brow = front and (np.abs(ar - _F(0.36)) < _F(0.18)) and (np.abs(z - _F(0.24)) < _F(0.035))
        mouth = front and (ar < _F(0.24)) and (np.abs(z + _F(0.42)) < _F(0.045))
        under_nose = front and (ar < _F(0.12)) and (np.abs(z + _F(0.2)) < _F(0.05))
        slot = HAIR if (hair or brow) else SKIN
        if eye:
            scale = _F(0.25)
        if mouth:
            scale = _F(0.62)
        if under_nose:
            scale = _F(0.8)
        if hair:
            i = _grain_index((z + _F(1.0)) * _F(40.0))
            j = _grain_index((np.arctan2(r, f) + _F(np.pi)) * _F(20.0))
            scale *= _F(1.0) + _F(0.12) * grain[i, j]
    elif material == SLEEVE:
        slot = SHIRT if z < _F(0.15) else SKIN  # the part's long axis points from shoulder to elbow
    elif material == TORSO:  # local z is the height as a share of the stature
        slot = SKIN if z > COLLAR else (TROUSERS if z < HEM else SHIRT)
    if slot == SHIRT or slot == TROUSERS:
        around = _grain_index((np.arctan2(r, f) + _F(np.pi)) * _F(TILE / (2 * np.pi)))
        along = int(np.float64((z + _F(1.0)) * _F(14.0)) + 7.0 * material + 5.0 * person) % TILE
        scale *= _F(1.0) + _F(0.09) * folds[along, around] + _F(0.035) * grain[(along * 3) % TILE, (around * 2) % TILE]
    return slot, scale


@njit(cache=True, error_model="numpy", inline="always")
def _channel(sky: float, direct: float, gloss: float, albedo: float, artificial: float, sunlight: float,
             gain255: float, veil: float) -> np.uint8:
    """One color channel of a pixel: the light its albedo sends to the camera, times the gain, plus the glare
    veil, as ``cv2.convertScaleAbs`` turns it into 8 bits."""
    light = sky * artificial + direct * sunlight
    light *= albedo
    light = _F(np.float64(light) + gloss * np.float64(artificial))
    v = np.abs(light * gain255 + veil)
    return np.uint8(min(np.rint(v), _F(255.0)))


@njit(cache=True, error_model="numpy")
def draw(part_index: np.ndarray, windows: np.ndarray, zbuf: np.ndarray, ids: np.ndarray, depth: np.ndarray,
         color: np.ndarray, color_mask: np.ndarray, scene: tuple) -> None:
    """Everyone's pixels: where ``part_index`` holds one of a person's parts and the surface there is nearer
    than the background's ``zbuf``, write the person's index into ``ids``, its depth (m) into ``depth`` and its
    color into ``color`` (only where ``color_mask`` is set, black elsewhere); each of the three may be empty
    (not asked for; an empty mask: everywhere).

    ``windows`` (n, 6) rows: person index, rows v0..v1, columns u0..u1 (exclusive) of the image, and the
    shading step r: a pixel on the same part as its r × r cell's first pixel copies that pixel (the cells
    counted from the window's corner); the others are ray-cast and shaded. ``scene``: materials, parts per
    person, the torso's part, the ellipsoids' (13, P·K) table (M⁻¹ row-major, M⁻¹c, |M⁻¹c|² − 1), the
    torsos' frames (P, 12) and section tables (P, 6, T) (see :func:`_torso`), fx, fy, cx, cy, palettes,
    ambient and sun per person, the sun's direction, the artificial and sun colors, gain × 255, the veil per
    column."""
    (materials, n_parts, torso_part, ell, torso, tables, intr, palettes, ambient, sun, to_sun, artificial,
     sunlight, gain255, veil) = scene
    want_depth, want_color, masked = depth.size > 0, color.size > 0, color_mask.size > 0
    rgb = np.zeros(3, dtype=np.uint8)
    cx, cy, ifx, ify = intr[2], intr[3], 1.0 / intr[0], 1.0 / intr[1]
    zero, g = _F(0.0), _F(gain255)
    k1, k2, h1, h2 = KEY[1], KEY[2], KEY_HALF[1], KEY_HALF[2]
    ts0, ts1, ts2 = to_sun[0], to_sun[1], to_sun[2]
    art0, art1, art2 = artificial[0], artificial[1], artificial[2]
    sun0, sun1, sun2 = sunlight[0], sunlight[1], sunlight[2]
    for k in range(windows.shape[0]):
        index, v0, v1, u0, u1, r = windows[k]
        lo, hi = index * n_parts, (index + 1) * n_parts
        h, w = v1 - v0, u1 - u0
        zt = np.empty((h, w), dtype=np.float32) if r > 1 else np.empty((0, 0), dtype=np.float32)
        ct = np.empty((h, w, 3), dtype=np.uint8) if r > 1 and want_color else np.empty((0, 0, 3), dtype=np.uint8)
        oy = 0
        for yy in range(h):  # (oy, ox): the first pixel of this pixel's r x r cell (no integer division)
            y = v0 + yy
            if yy - oy == r:
                oy = yy
            ox = 0
            for xx in range(w):
                x = u0 + xx
                if xx - ox == r:
                    ox = xx
                part = part_index[y, x]
                if part < lo or part >= hi:
                    continue
                copy = r > 1 and (oy != yy or ox != xx) and part_index[v0 + oy, u0 + ox] == part
                lit = want_color and (not masked or color_mask[y, x])
                if copy:
                    t = zt[oy, ox]
                    if want_color:
                        for c in range(3):
                            rgb[c] = ct[oy, ox, c]
                else:
                    a = _F((x - cx) * ifx)
                    b = _F((y - cy) * ify)
                    if part - lo == torso_part:
                        t, rr, ff, zz, nx, ny, nz = _torso(a, b, torso[index], tables[index])
                    else:
                        t, rr, ff, zz, nx, ny, nz = _ellipsoid(a, b, ell, part)
                    rgb[0] = rgb[1] = rgb[2] = 0
                    if lit:
                        slot, scale = _albedo_scale(materials[part - lo], index, rr, ff, zz)
                        sheen = _F(0.22) if slot == HAIR else (_F(0.06) if slot == SKIN else zero)
                        amb, sn = ambient[index], sun[index]
                        key = np.maximum(zero, ny * k1 + nz * k2)
                        sky = (_F(0.52) - _F(0.26) * ny + _F(0.32) * key) * amb
                        direct = np.maximum(zero, nx * ts0 + ny * ts1 + nz * ts2) * sn
                        half = np.maximum(0.0, np.float64(ny) * h1 + np.float64(nz) * h2)
                        half *= half
                        gloss = np.float64(sheen) * half * half * half * np.float64(amb)
                        ve = veil[x]
                        rgb[0] = _channel(sky, direct, gloss, palettes[index, slot, 0] * scale, art0, sun0, g, ve)
                        rgb[1] = _channel(sky, direct, gloss, palettes[index, slot, 1] * scale, art1, sun1, g, ve)
                        rgb[2] = _channel(sky, direct, gloss, palettes[index, slot, 2] * scale, art2, sun2, g, ve)
                    if r > 1:
                        zt[yy, xx] = t
                        if want_color:
                            for c in range(3):
                                ct[yy, xx, c] = rgb[c]
                if t < zbuf[y, x]:
                    ids[y, x] = index
                    if want_depth:
                        depth[y, x] = t
                    if want_color:
                        for c in range(3):
                            color[y, x, c] = rgb[c]
