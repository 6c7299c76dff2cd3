"""What a body's surface looks like at a point: its albedo (clothes, skin, face and hair) and the light it gets.

Each body part is an ellipsoid, and a pixel's point on it is known on the part's unit sphere
(``local``: the part's own r, f, z axes), so textures are functions of that point and move with
the body: a face with eyes, brows and mouth on the front of the head and hair over its top and
back, a short sleeve over the upper arm, the shirt's hem over the hips, and cloth folds and grain.
The same function for everyone, so two people in the same shirt look the same in the shirt.

Light: the scene's artificial light as a sky-like ambient (brighter from above) plus the ceiling
lamps as a broad key light from above, and the sun from its direction, each Lambertian on the
pixel's normal.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

from robot_side.sim import body

# Palette slots of robot_side.sim.people.PersonLook.palette_bgr.
SHIRT, TROUSERS, SKIN, HAIR, SHOES = range(5)
_SLOT_OF = np.array([SHIRT, TROUSERS, SKIN, SKIN, SHIRT, SHIRT, SHOES])  # per body material, before textures
_TILE = 64


def _periodic_noise(rng: np.random.Generator, sigma: float) -> np.ndarray:
    """A tileable field of unit std: white noise blurred with wrap-around."""
    field = gaussian_filter(rng.normal(size=(_TILE, _TILE)), sigma, mode="wrap")
    return (field / field.std()).astype(np.float32)


def _tiles() -> tuple[np.ndarray, np.ndarray]:
    """Fold (soft, ~10 cm) and grain (fine) brightness fields, fixed for everyone."""
    rng = np.random.default_rng(0xF01D)
    return _periodic_noise(rng, 3.0), _periodic_noise(rng, 0.7)


_FOLDS, _GRAIN = _tiles()


def albedo(material: np.ndarray, local: np.ndarray, person: np.ndarray, palettes: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) BGR albedo of pixels on parts of ``material`` at ``local`` points (``palettes`` (P, 5, 3)), and (N,)
    the sheen of each (hair and skin reflect some light specularly)."""
    r, f, z = local[0], local[1], local[2]
    slot = _SLOT_OF[material]
    scale = np.ones(len(material), dtype=np.float32)
    head = material == body.HEAD
    if head.any():
        hr, hf, hz = r[head], f[head], z[head]
        hair = (hz > 0.42 - 0.12 * np.abs(hr)) | ((hf < 0.12) & (hz > -0.12)) | ((hf < -0.35) & (hz > -0.78))
        ear = (np.abs(hr) > 0.9) & (np.abs(hz + 0.05) < 0.22) & (np.abs(hf) < 0.22)
        hair &= ~ear
        front = hf > 0.55
        eye = front & (np.abs(np.abs(hr) - 0.36) < 0.13) & (np.abs(hz - 0.10) < 0.06)
        brow = front & (np.abs(np.abs(hr) - 0.36) < 0.18) & (np.abs(hz - 0.24) < 0.035)
        mouth = front & (np.abs(hr) < 0.24) & (np.abs(hz + 0.42) < 0.045)
        under_nose = front & (np.abs(hr) < 0.12) & (np.abs(hz + 0.2) < 0.05)
        s = np.where(hair | brow, HAIR, SKIN)
        k = np.ones(len(hr), dtype=np.float32)
        k[eye] = 0.25
        k[mouth] = 0.62
        k[under_nose] = 0.8
        k[hair] *= 1.0 + 0.12 * _GRAIN[((hz[hair] + 1) * 40).astype(np.intp) % _TILE,
                                         ((np.arctan2(hr[hair], hf[hair]) + np.pi) * 20).astype(np.intp) % _TILE]
        slot[head] = s
        scale[head] = k
    sleeve = material == body.SLEEVE
    slot[sleeve] = np.where(z[sleeve] < 0.15, SHIRT, SKIN)  # the part's long axis points from shoulder to elbow
    torso = material == body.TORSO  # local z is the height as a share of the stature
    slot[torso] = np.where(z[torso] > body.COLLAR, SKIN, np.where(z[torso] < body.HEM, TROUSERS, SHIRT))
    cloth = (slot == SHIRT) | (slot == TROUSERS)
    if cloth.any():
        around = ((np.arctan2(r[cloth], f[cloth]) + np.pi) * (_TILE / (2 * np.pi))).astype(np.intp) % _TILE
        along = ((z[cloth] + 1.0) * 14.0 + 7.0 * material[cloth] + 5.0 * person[cloth]).astype(np.intp) % _TILE
        scale[cloth] *= 1.0 + 0.09 * _FOLDS[along, around] + 0.035 * _GRAIN[(along * 3) % _TILE, (around * 2) % _TILE]
    sheen = np.where(slot == HAIR, np.float32(0.22), np.where(slot == SKIN, np.float32(0.06), np.float32(0.0)))
    return palettes[person, slot] * scale[:, None], sheen


_KEY = np.array([0.0, -0.93, -0.37], dtype=np.float32)  # towards the ceiling lamps: above, a little behind the camera
_KEY_HALF = (_KEY + np.array([0.0, 0.0, -1.0], dtype=np.float32)) / np.linalg.norm(_KEY + np.array([0.0, 0.0, -1.0]))


def radiance(alb: np.ndarray, sheen: np.ndarray, normal: np.ndarray, ambient: np.ndarray, sun: np.ndarray,
             to_sun: np.ndarray, artificial_bgr: np.ndarray, sun_bgr: np.ndarray) -> np.ndarray:
    """(N, 3) BGR light leaving pixels of albedo ``alb`` and camera-frame ``normal`` towards the camera;
    ``ambient``/``sun`` (N,) levels where the person stands, ``to_sun`` the camera-frame direction of the sun."""
    nx, ny, nz = normal
    key = np.maximum(0.0, ny * _KEY[1] + nz * _KEY[2])
    sky = (0.52 - 0.26 * ny + 0.32 * key) * ambient
    direct = np.maximum(0.0, nx * to_sun[0] + ny * to_sun[1] + nz * to_sun[2]) * sun
    light = sky[:, None] * artificial_bgr + direct[:, None] * sun_bgr
    light *= alb
    half = np.maximum(0.0, ny * _KEY_HALF[1] + nz * _KEY_HALF[2])
    half *= half
    gloss = sheen * half * half * half * ambient
    light += gloss[:, None] * artificial_bgr
    return light
