"""People: where each one is at time t, which way they face, and the shape of their body.

A walk is piecewise linear in time (stand until ``start_s``, walk each leg at ``speed``,
pause where a waypoint says so), then smoothed over a short window so corners are cut
and turns take a fraction of a second, as people do. While walking the upper body moves
up and down once per step (paper Fig. 10) and the legs and arms swing. The body is a set
of ellipsoids on an articulated skeleton (robot_side.sim.body); the renderer and the LiDAR both use it.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from robot_side.sim import colors
from robot_side.sim.body import Bodies, Build, Pose, bodies, shins
from robot_side.sim.scenario import PersonSpec

STEP_LENGTH_M = 0.62
SMOOTH_S = np.linspace(-0.35, 0.35, 5)  # smoothing window of the walk
BODY_RADIUS_M = 0.22  # for collisions with the robot
FULL_GAIT_MPS = 0.6  # walking this fast or faster swings arms and legs fully


class Walk:
    """The timed, piecewise-linear walk of one person."""

    def __init__(self, spec: PersonSpec) -> None:
        pts = [(float(p[0]), float(p[1])) for p in spec.path]
        pauses = [float(p[2]) if len(p) == 3 else 0.0 for p in spec.path]
        t = spec.start_s + pauses[0]
        ts, xs, ys, ss = [0.0], [pts[0][0]], [pts[0][1]], [0.0]
        heads = [math.radians(spec.yaw_deg) if spec.yaw_deg is not None else
                 (math.atan2(pts[1][1] - pts[0][1], pts[1][0] - pts[0][0]) if len(pts) > 1 else 0.0)]
        if t > 0:
            ts.append(t); xs.append(pts[0][0]); ys.append(pts[0][1]); ss.append(0.0); heads.append(heads[0])
        s = 0.0
        for (a, b), pause in zip(zip(pts, pts[1:]), pauses[1:]):
            d = math.dist(a, b)
            if d < 1e-9:
                continue
            t += d / spec.speed
            s += d
            head = math.atan2(b[1] - a[1], b[0] - a[0])
            ts.append(t); xs.append(b[0]); ys.append(b[1]); ss.append(s); heads.append(head)
            if pause > 0:
                t += pause
                ts.append(t); xs.append(b[0]); ys.append(b[1]); ss.append(s); heads.append(head)
        self.t = np.array(ts)
        self.x = np.array(xs)
        self.y = np.array(ys)
        self.s = np.array(ss)
        self.heading_knots = np.array(heads)
        self.length_m = s
        self.end_s = float(self.t[-1])
        # The knots as Python floats: at() runs at the base's rate for everyone, where numpy's per-call
        # overhead on five points costs more than the arithmetic.
        self._knots = (self.t.tolist(), self.x.tolist(), self.y.tolist(), self.s.tolist(), self.heading_knots.tolist())

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        """(x, y, heading, speed, walked metres) at time t, smoothed: the mean over ``SMOOTH_S`` around t of
        the piecewise-linear path. The same numbers as ``np.interp`` and ``ndarray.mean`` give (its formula,
        its summation order), in Python floats."""
        ts, xk, yk, sk, hk = self._knots
        tt = [t + o for o in _SMOOTH]
        js = [bisect.bisect_right(ts, q) - 1 for q in tt]
        xs = [_interp(ts, xk, q, j) for q, j in zip(tt, js)]
        ys = [_interp(ts, yk, q, j) for q, j in zip(tt, js)]
        k = bisect.bisect_right(ts, t) - 1
        walked = _interp(ts, sk, t, k)
        span = tt[-1] - tt[0]
        vx, vy = (xs[-1] - xs[0]) / span, (ys[-1] - ys[0]) / span
        speed = math.hypot(vx, vy)
        if speed > 0.08:
            heading = math.atan2(vy, vx)
        else:  # standing: face the way of the last leg walked (or the initial facing)
            heading = hk[max(0, min(k, len(hk) - 1))]
        return _mean(xs), _mean(ys), heading, speed, walked


_SMOOTH = SMOOTH_S.tolist()


def _interp(ts: list[float], fs: list[float], q: float, j: int) -> float:
    """np.interp(q, ts, fs) given j = bisect_right(ts, q) - 1: its cases and its slope formula."""
    if j < 0:
        return fs[0]
    if j >= len(ts) - 1:
        return fs[-1]
    if ts[j] == q:
        return fs[j]
    return (fs[j + 1] - fs[j]) / (ts[j + 1] - ts[j]) * (q - ts[j]) + fs[j]


def _mean(values: list[float]) -> float:
    """The mean summed in order, as numpy sums a few values."""
    total = values[0]
    for v in values[1:]:
        total += v
    return total / len(values)


@dataclass(frozen=True)
class PersonLook:
    """A person's body and clothes as the renderer needs them."""

    name: str
    role: str
    height_m: float
    sway_m: float
    build: float
    palette_bgr: np.ndarray  # (5, 3) float32: shirt, trousers, skin, hair, shoes
    darkness: float  # 1 for black cloth, 0 for white: how much IR the shirt swallows
    proportions: Build = Build()

    @classmethod
    def of(cls, spec: PersonSpec) -> "PersonLook":
        shirt = colors.resolve(spec.shirt, colors.CLOTHES, "shirt")
        pal = np.stack([colors.bgr(shirt), colors.bgr(colors.resolve(spec.trousers, colors.CLOTHES, "trousers")),
                        colors.bgr(colors.SKIN[spec.skin]), colors.bgr(colors.HAIR[spec.hair]), colors.bgr(colors.SHOES)])
        return cls(spec.name, spec.role, spec.height_cm / 100.0, spec.sway_cm / 100.0, spec.build_scale,
                   pal.astype(np.float32), float(1.0 - max(shirt)), Build.of(spec.name, spec.build_scale))


@dataclass(frozen=True)
class PersonState:
    """One person at one instant."""

    x: float
    y: float
    heading: float
    speed: float
    walked_m: float
    top_m: float  # head top above the floor, with sway
    phase: float  # gait phase, radians: one stride (two steps) is 2π
    gait: float  # 0 standing .. 1 full arm and leg swing


def person_state(walk: Walk, look: PersonLook, t: float) -> PersonState:
    x, y, heading, speed, walked = walk.at(t)
    phase = math.pi * walked / STEP_LENGTH_M
    gait = min(1.0, speed / FULL_GAIT_MPS)
    sway = -look.sway_m * (1.0 - math.cos(2.0 * phase)) * gait  # 0 .. -2·sway, lowest with the legs apart
    return PersonState(x, y, heading, speed, walked, look.height_m + sway, phase, gait)


def pose_of(look: PersonLook, state: PersonState) -> Pose:
    return Pose(state.x, state.y, state.heading, look.height_m, state.top_m - look.height_m, state.phase, state.gait)


def bodies_of(looks: list[PersonLook], states: list[PersonState]) -> Bodies:
    """Everyone's body parts in the world."""
    return bodies([pose_of(look, st) for look, st in zip(looks, states)], [look.proportions for look in looks])


def leg_circles(looks: list[PersonLook], states: list[PersonState], height_m: float = 0.25
                ) -> tuple[np.ndarray, np.ndarray]:
    """Centres (2P, 2) and radii (2P,) of everyone's shins where they cross ``height_m``, for the LiDAR."""
    if not states:
        return np.zeros((0, 2)), np.zeros(0)
    return shins([pose_of(look, st) for look, st in zip(looks, states)], [look.proportions for look in looks], height_m)
