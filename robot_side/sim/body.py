"""A person's body as ellipsoids: an articulated skeleton in a walking gait, with a per-person build.

The skeleton follows standard anthropometric proportions (segment lengths as fractions of the
standing height, Drillis & Contini) and a simple sagittal-plane gait: the hips swing the thighs
back and forth once per stride, the knee bends most in mid-swing, the feet stay level, and the arms
swing opposite the legs with a slight bend at the elbow. Every body part is one ellipsoid (centre
and three semi-axis vectors) with a material, so the renderer can project it exactly in perspective
and ray-cast it per pixel, and the LiDAR can cut the shins at its scan height.

Coordinates: world x, y on the floor and z up (metres). A person's own frame has r to their right,
f forward (the heading) and z up, with its origin on the floor under the pelvis.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

# Materials of the parts (what colour and texture the renderer gives a pixel): cloth of one colour,
# skin, a head (face and hair), an upper arm in a short sleeve, the torso (neck, shirt, trousers), shoes.
SHIRT, TROUSERS, SKIN, HEAD, SLEEVE, TORSO, SHOES = range(7)
N_MATERIALS = 7

REFERENCE_HEIGHT_M = 1.75  # the proportions below are for this height; lengths scale with it


@dataclass(frozen=True)
class Build:
    """Per-person proportions: how wide, how thick, how long the limbs (1 = average)."""

    width: float = 1.0      # shoulders, chest, hips (the scenario's build_scale)
    girth: float = 1.0      # limb and torso thickness
    legs: float = 1.0       # leg length share of the height
    head: float = 1.0       # head size

    @classmethod
    def of(cls, name: str, build_scale: float) -> "Build":
        """A build from the scenario's width and small variations fixed by the person's name (deterministic)."""
        seed = sum((i + 1) * ord(c) for i, c in enumerate(name))
        rng = np.random.default_rng([seed, 0xB0D1])
        g, l, h = rng.uniform(-1.0, 1.0, 3)
        return cls(width=build_scale, girth=float(1.0 + 0.06 * g + 0.25 * (build_scale - 1.0)),
                   legs=float(1.0 + 0.025 * l), head=float(1.0 + 0.035 * h))


@dataclass(frozen=True)
class Pose:
    """Where a body is and what its limbs do: the inputs of :func:`bodies`."""

    x: float
    y: float
    heading: float    # radians, world
    height_m: float   # standing height
    bob_m: float      # the upper body's vertical offset now (≤ 0 while walking)
    phase: float      # gait phase, radians (one stride = two steps = 2π)
    gait: float       # 0 standing .. 1 a full walking stride


@dataclass(frozen=True, eq=False)
class TorsoShape:
    """The torso's cross-sections of one person, standing: sampled on a table of heights (fixed per person)."""

    bottom_m: float
    top_m: float
    half_width: np.ndarray   # (T,) along the person's right, at heights linspace(bottom_m, top_m, T)
    half_depth: np.ndarray   # (T,) along the heading
    width_slope: np.ndarray  # (T,) d half_width / dz
    depth_slope: np.ndarray  # (T,) d half_depth / dz
    stature_m: float

    @functools.cached_property
    def table(self) -> np.ndarray:
        """(6, T) float32 rows: 1/half_width, 1/half_depth, half_width, half_depth and their slopes."""
        return np.stack([1.0 / self.half_width, 1.0 / self.half_depth, self.half_width, self.half_depth,
                         self.width_slope, self.depth_slope]).astype(np.float32)

    def rows(self, z: np.ndarray, bob_m: float) -> np.ndarray:
        """Table row of each height z (m above the floor) when the upper body is ``bob_m`` up."""
        k = (len(self.half_width) - 1) / (self.top_m - self.bottom_m)
        return ((z - (self.bottom_m + bob_m)) * k + 0.5).astype(np.intp)


@dataclass(frozen=True)
class Torso:
    """Neck, shoulders, chest, waist and hips as one vertical surface of elliptic cross-sections.

    At height z the cross-section is an ellipse with the shape's half-width along the person's right
    and half-depth along their heading, centred on (x, y): a smooth body with sloping shoulders, a
    waist and hips, which a stack of ellipsoids is not.
    """

    x: float
    y: float
    heading: float
    bob_m: float   # the upper body's vertical offset now
    shape: TorsoShape

    @property
    def bottom_m(self) -> float:
        return self.shape.bottom_m + self.bob_m

    @property
    def top_m(self) -> float:
        return self.shape.top_m + self.bob_m

    def sample(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Half-width, half-depth and their slopes at heights z (nearest table row)."""
        t = np.take(self.shape.table, self.shape.rows(z, self.bob_m), axis=1, mode="clip")
        return t[2], t[3], t[4], t[5]


@dataclass(frozen=True)
class Bodies:
    """The bodies of P people in world coordinates: K ellipsoids each, of which part ``TORSO_PART`` only
    bounds the torso surface (for culling and depth order), and that surface."""

    centres: np.ndarray   # (P, K, 3)
    axes: np.ndarray      # (P, K, 3, 3): column j is semi-axis j as a world vector
    torsos: list[Torso]


# The parts in the order bodies() emits them, and their materials.
PART_NAMES = ("head", "torso", "l_upper_arm", "r_upper_arm", "l_forearm", "r_forearm", "l_hand", "r_hand",
              "l_thigh", "r_thigh", "l_shin", "r_shin", "l_foot", "r_foot")
PART_MATERIAL = np.array([HEAD, TORSO, SLEEVE, SLEEVE, SKIN, SKIN, SKIN, SKIN,
                          TROUSERS, TROUSERS, TROUSERS, TROUSERS, SHOES, SHOES])
TORSO_PART = 1
SHIN_PARTS = (10, 11)
N_PARTS = len(PART_NAMES)

# Torso cross-sections of a 1.75 m person of average build: height / H, half-width (m), half-depth (m).
# Chin, neck, collar, the trapezius sloping to the shoulders, chest, waist, hips, crotch.
TORSO_PROFILE = np.array([
    (0.885, 0.046, 0.050), (0.870, 0.051, 0.056), (0.852, 0.056, 0.062), (0.843, 0.072, 0.068),
    (0.835, 0.110, 0.074), (0.826, 0.148, 0.080), (0.815, 0.172, 0.086), (0.800, 0.182, 0.094),
    (0.775, 0.180, 0.102), (0.735, 0.170, 0.110), (0.690, 0.158, 0.108), (0.640, 0.146, 0.100),
    (0.600, 0.150, 0.099), (0.560, 0.163, 0.104), (0.525, 0.166, 0.104), (0.495, 0.150, 0.096),
    (0.470, 0.115, 0.080), (0.455, 0.070, 0.055)])
COLLAR = 0.846   # the shirt starts below this height / H (skin above)
HEM = 0.545      # and ends here (trousers below)
_TABLE_ROWS = 160

# Heights as fractions of the standing height, and arm segment lengths.
_HEAD_Z, _SHOULDER_Z, _HIP_Z, _ANKLE_Z = 0.935, 0.815, 0.525, 0.039
_UPPER_ARM, _FOREARM = 0.186, 0.150
# Gait amplitudes (radians) at a full stride.
_HIP_SWING, _KNEE_SWING, _KNEE_STANCE = math.radians(22.0), math.radians(55.0), math.radians(8.0)
_ARM_SWING, _ELBOW_BASE, _ELBOW_SWING = math.radians(17.0), math.radians(12.0), math.radians(18.0)
_ARM_SPREAD = math.radians(6.0)
_SIDE = np.array([-1.0, 1.0])   # left, right (r < 0 is the left)
_SIGN = np.array([1.0, -1.0])   # the left leg swings forward with +sin(phase)


@functools.lru_cache(maxsize=256)
def torso_shape(height_m: float, build: Build) -> TorsoShape:
    """The torso of a person of this height and build (cached: it never changes)."""
    s = height_m / REFERENCE_HEIGHT_M
    z = TORSO_PROFILE[::-1, 0] * height_m
    neck = TORSO_PROFILE[::-1, 0] > COLLAR - 0.005
    w = TORSO_PROFILE[::-1, 1] * s * np.where(neck, build.girth, build.width)
    d = TORSO_PROFILE[::-1, 2] * s * build.girth
    zt = np.linspace(float(z[0]), float(z[-1]), _TABLE_ROWS)
    wt, dt = PchipInterpolator(z, w)(zt), PchipInterpolator(z, d)(zt)
    return TorsoShape(float(z[0]), float(z[-1]), wt.astype(np.float32), dt.astype(np.float32),
                      np.gradient(wt, zt).astype(np.float32), np.gradient(dt, zt).astype(np.float32), height_m)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _limbs(a: np.ndarray, b: np.ndarray, radius_r: np.ndarray, radius_f: np.ndarray, overlap: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Ellipsoids spanning joints a → b (..., 3): centres and semi-axis columns (..., 3, 3), the first across
    the body (r), the second along the heading, the third along the limb lengthened by ``overlap``."""
    d = b - a
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    ax = d / length
    side = _unit(np.array([1.0, 0.0, 0.0]) - ax[..., :1] * ax)
    a0, a1, a2 = ax[..., 0], ax[..., 1], ax[..., 2]  # ax × side, written out (np.cross costs more than the body)
    s0, s1, s2 = side[..., 0], side[..., 1], side[..., 2]
    third = np.stack([a1 * s2 - a2 * s1, a2 * s0 - a0 * s2, a0 * s1 - a1 * s0], axis=-1)
    cols = [side * radius_r[..., None], third * radius_f[..., None], ax * (length / 2.0 + overlap[..., None])]
    return (a + b) / 2.0, np.stack(cols, axis=-1)


def _sagittal(angle: np.ndarray, spread: np.ndarray) -> np.ndarray:
    """Unit vectors pointing down, rotated forward by ``angle`` and out to the side by ``spread`` (..., 3)."""
    return _unit(np.stack([spread, np.sin(angle), -np.cos(angle)], axis=-1))


def _diag(*semi: np.ndarray) -> np.ndarray:
    out = np.zeros((*semi[0].shape, 3, 3))
    for j, v in enumerate(semi):
        out[..., j, j] = v
    return out


def _col(v: np.ndarray) -> np.ndarray:
    """A per-person value (P,) for both sides (P, 2)."""
    return np.repeat(v[:, None], 2, axis=1)


def _legs(H: np.ndarray, w: np.ndarray, g: np.ndarray, s: np.ndarray, legs: np.ndarray, up: np.ndarray,
          ph: np.ndarray, gait: np.ndarray, swing: np.ndarray) -> tuple:
    """Thighs and shins (centres, axes) and feet (centres, axes), (P, 2, ...): the hip swings the thigh, the knee
    bends most in mid-swing (the leg passing forward), the foot stays level."""
    zero = np.zeros(len(H))
    hip_z = _HIP_Z * H * legs + 0.6 * up
    hip = np.stack([_SIDE * _col(0.088 * w), _col(zero), _col(hip_z)], axis=-1)
    hip_a = swing * _HIP_SWING * gait[:, None]
    forward = np.maximum(0.0, _SIGN * np.cos(ph)[:, None])
    knee_a = (_KNEE_STANCE + _KNEE_SWING * forward ** 2) * gait[:, None]
    thigh_len = ((hip_z - _ANKLE_Z * H) / 2.0)[:, None, None]
    flat = np.zeros_like(hip_a)
    knee = hip + _sagittal(hip_a, flat) * thigh_len
    ankle = knee + _sagittal(hip_a - knee_a, flat) * thigh_len
    thigh = _limbs(hip, knee, _col(0.072 * g), _col(0.078 * g), _col(0.045 * s))
    shin = _limbs(knee, ankle, _col(0.050 * g), _col(0.055 * g), _col(0.03 * s))
    foot_c = ankle + np.stack([_col(zero), _col(0.055 * s), _col(-0.028 * s)], axis=-1)
    foot_a = _diag(_col(0.046 * s), _col(0.125 * s), _col(0.042 * s))
    return thigh, shin, foot_c, foot_a


def _scalars(poses: list[Pose], builds: list[Build]) -> tuple[np.ndarray, ...]:
    """Per person (P,): stature, scale, width, girth, head and leg factors, bob, gait phase and amplitude, swing."""
    H = np.array([p.height_m for p in poses])
    s = H / REFERENCE_HEIGHT_M
    ph = np.array([p.phase for p in poses])
    return (H, s, np.array([b.width for b in builds]) * s, np.array([b.girth for b in builds]) * s,
            np.array([b.head for b in builds]) * s, np.array([b.legs for b in builds]),
            np.array([p.bob_m for p in poses]), ph, np.array([p.gait for p in poses]), _SIGN * np.sin(ph)[:, None])


def local_parts(poses: list[Pose], builds: list[Build]) -> tuple[np.ndarray, np.ndarray]:
    """Centres (P, K, 3) and semi-axes (P, K, 3, 3) of the bodies in their own frames (r, f, z)."""
    H, s, w, g, hd, legs, up, ph, gait, swing = _scalars(poses, builds)
    n = len(poses)
    zero = np.zeros(n)
    head_c = np.stack([zero, zero + 0.004, _HEAD_Z * H + up], axis=1)
    head_a = _diag(0.077 * hd, 0.096 * hd, 0.116 * hd)
    torso_c = np.stack([zero, zero, 0.69 * H + up], axis=1)
    torso_a = _diag(0.17 * w, 0.105 * g, 0.21 * s)
    # Per side (P, 2): arms swing opposite the leg of their side, the elbow bending as the arm swings forward.
    shoulder = np.stack([_SIDE * _col(0.168 * w), _col(zero - 0.01), _col(_SHOULDER_Z * H + up - 0.038 * s)], axis=-1)
    arm_a = -swing * _ARM_SWING * gait[:, None]
    d_up = _sagittal(arm_a, np.broadcast_to(_SIDE * math.sin(_ARM_SPREAD), arm_a.shape))
    elbow = shoulder + d_up * (_UPPER_ARM * H)[:, None, None]
    fore_a = arm_a + _ELBOW_BASE + _ELBOW_SWING * gait[:, None] * np.maximum(0.0, -swing)
    d_fore = _sagittal(fore_a, np.broadcast_to(_SIDE * math.sin(_ARM_SPREAD * 0.5), fore_a.shape))
    wrist = elbow + d_fore * (_FOREARM * H)[:, None, None]
    upper = _limbs(shoulder, elbow, _col(0.049 * g), _col(0.052 * g), _col(0.03 * s))
    fore = _limbs(elbow, wrist, _col(0.040 * g), _col(0.043 * g), _col(0.02 * s))
    hand = _limbs(wrist - d_fore * _col(0.01 * s)[..., None], wrist + d_fore * _col(0.17 * s)[..., None],
                  _col(0.026 * s), _col(0.047 * s), _col(zero))
    thigh, shin, foot_c, foot_a = _legs(H, w, g, s, legs, up, ph, gait, swing)
    centres = np.concatenate([head_c[:, None], torso_c[:, None], upper[0], fore[0], hand[0], thigh[0], shin[0], foot_c],
                             axis=1)
    axes = np.concatenate([head_a[:, None], torso_a[:, None], upper[1], fore[1], hand[1], thigh[1], shin[1], foot_a],
                          axis=1)
    return centres, axes


def _rotations(poses: list[Pose]) -> tuple[np.ndarray, np.ndarray]:
    """Each person's rotation (P, 3, 3) — columns: where the local r, f, z axes point in the world (r is to the
    right of the heading f) — and floor offset (P, 3)."""
    c = np.cos([p.heading for p in poses])
    s = np.sin([p.heading for p in poses])
    rot = np.zeros((len(poses), 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = s, c, -c, s, 1.0
    return rot, np.array([[p.x, p.y, 0.0] for p in poses])


def bodies(poses: list[Pose], builds: list[Build]) -> Bodies:
    """Everyone's body parts in world coordinates (all people at once)."""
    if not poses:
        return Bodies(np.zeros((0, N_PARTS, 3)), np.zeros((0, N_PARTS, 3, 3)), [])
    centres, axes = local_parts(poses, builds)
    rot, offset = _rotations(poses)
    world_c = np.einsum("pij,pkj->pki", rot, centres) + offset[:, None, :]
    world_a = rot[:, None] @ axes
    torsos = [Torso(p.x, p.y, p.heading, p.bob_m, torso_shape(p.height_m, b)) for p, b in zip(poses, builds)]
    return Bodies(world_c, world_a, torsos)


def shins(poses: list[Pose], builds: list[Build], height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Where everyone's shins cross the horizontal plane at ``height_m`` (for the LiDAR): centres (2P, 2) and
    radii (2P,), as :func:`shin_circles` of the whole bodies gives them, computing the legs only."""
    H, s, w, g, _, legs, up, ph, gait, swing = _scalars(poses, builds)
    _, (shin_c, shin_a), _, _ = _legs(H, w, g, s, legs, up, ph, gait, swing)
    rot, offset = _rotations(poses)
    world_c = np.einsum("pij,pkj->pki", rot, shin_c) + offset[:, None, :]
    return _crossing(world_c.reshape(-1, 3), (rot[:, None] @ shin_a).reshape(-1, 3, 3), height_m)


def shin_circles(b: Bodies, height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Where each shin crosses the horizontal plane at ``height_m``: centres (2P, 2) and radii (2P,)."""
    return _crossing(b.centres[:, SHIN_PARTS].reshape(-1, 3), b.axes[:, SHIN_PARTS].reshape(-1, 3, 3), height_m)


def _crossing(c: np.ndarray, ax: np.ndarray, height_m: float) -> tuple[np.ndarray, np.ndarray]:
    long = ax[:, :, 2]
    t = np.clip((height_m - c[:, 2]) / np.where(np.abs(long[:, 2]) > 1e-9, long[:, 2], 1e-9), -1.0, 1.0)
    p = c + t[:, None] * long
    radius = (np.linalg.norm(ax[:, :2, 0], axis=1) + np.linalg.norm(ax[:, :2, 1], axis=1)) / 2.0
    return p[:, :2], radius
