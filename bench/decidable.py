"""Is a scenario fair? Physically valid, and decidable by a careful person watching the robot's camera.

The stress bench (bench/stress.py) generates scenarios at random; every one passes these checks or is
drawn again. They work on the people's walks alone (the sim's :class:`robot_side.sim.people.Walk` knots,
sampled every ``dt_s``) and on *nominal followers*: a camera on the target's own trail ``lag_m`` behind
it (several lags, since a real robot falls behind at the door and in crowds), looking at the target.

**Seen.** A person is seen from a nominal camera when at least ``seen_share`` of their width (rays across
a ``body_radius_m`` disc) reaches them: not blocked by a wall or a nearer person, inside the horizontal
field of view, within ``max_range_m``. The target is *hidden* while it is unseen from *any* of the lags
(so: hidden from some plausible robot); a look-alike is *unseen* likewise.

**Physically valid** (:func:`physical_problems`, :func:`clearance_problems` for one person):

* no walk leaves ``wall_clear_m`` of clearance to a wall (the loader already refuses legs through walls);
* no two people come closer than ``people_clear_m`` (nobody walks through a standing or walking person);
* nobody but the target comes within ``robot_clear_m`` of anywhere a robot following the target may be:
  on its trail from ``robot_band_m[0]`` to ``robot_band_m[1]`` behind it (people in the simulator do not
  avoid the robot, which keeps 2 m but falls 3–4.5 m behind after the door; a crosser stepping into its
  way is no test of following).

**Decidable** (:func:`decidability_problems`), for each look-alike L (the target's shirt) and each
stretch the target is hidden (judged from ``grace_s`` before to ``grace_s`` after it). Everyone's
*plausible region* after being last seen is where they were, moved on at their velocity then (over
``velocity_s``), widened by ``noise_m`` + ``speed_change_mps`` per second since (a person may stop,
slow down, turn). Refused when (:func:`self_or_other`):

* L is seen again (or for the first time) while the target is hidden, inside the target's region, and is
  explained by the target no worse than by itself (squared distances over half the radii, within
  ``swap_margin``); a newcomer inside it is always refused — a look-alike stepping out where the hidden
  target would be;
* the target is seen again while L, seen in the stretch, is still unseen, and the target is explained by
  L no worse than by itself: the two may have swapped.

A look-alike seen throughout the target's absence is never a reason to refuse: a careful watcher keeps
them apart by continuity, and so must heeler (the issue's example: a look-alike standing 4 m from where
the hidden target walked). A look-alike whose path crosses the target's while one of them is out of
sight is refused by these tests, since a crossing makes the swapped assignment as plausible as the true
one. Every number is a field of :class:`Rules` with its reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from robot_side.sim.people import Walk
from robot_side.sim.scenario import Scenario


@dataclass(frozen=True)
class Rules:
    """The numbers of the checks (a careful watcher's, and the simulator's bodies)."""

    dt_s: float = 0.1                       # sampling of the walks
    lags_m: tuple[float, ...] = (1.5, 2.5, 4.0)  # nominal followers: the controller keeps 2 m; live robots fall behind
    hfov_deg: float = 60.0                  # the camera's (configs: camera.hfov_deg)
    max_range_m: float = 9.0                # the oracle's reach (oracle.max_distance_m)
    body_radius_m: float = 0.25             # a person's half width seen from any side (arms included)
    seen_share: float = 0.5                 # less of the width in view is not enough to know who it is
    rays: int = 7                           # rays across a person's width
    wall_clear_m: float = 0.28              # BODY_RADIUS_M 0.22 and a margin: walks keep off the walls
    people_clear_m: float = 0.55            # two bodies (2 × 0.22) and a margin
    robot_lag_m: float = 2.0                # where the robot is expected (control.follow_distance_m)
    robot_band_m: tuple[float, float] = (1.5, 4.5)  # where it may be: measured 2.9-4.4 m behind in the corridor
    robot_band_step_m: float = 0.25
    robot_clear_m: float = 0.6              # robot radius 0.25 + body 0.22 + a margin
    grace_s: float = 1.0                    # a hidden stretch is judged from this long before to this long after
    merge_s: float = 0.3                    # hidden stretches closer than this are one
    velocity_s: float = 0.5                 # last seen velocity over this long
    noise_m: float = 0.4                    # what a watcher's estimate of a position is off by
    speed_change_mps: float = 0.6           # how fast a plausible region grows: a walker may stop, slow or turn
    swap_margin: float = 1.0                # how much better (in squared distance / half-radius) the truth must explain


@dataclass
class Tracks:
    """Everyone's floor positions on a common time grid, and the nominal followers'."""

    t: np.ndarray            # (K,)
    xy: np.ndarray           # (P, K, 2)
    cams: np.ndarray         # (L, K, 2): nominal camera positions per lag
    heading: np.ndarray      # (L, K): nominal camera headings (toward the target)
    robot: np.ndarray        # (K, 2): the nominal robot at ``robot_lag_m``
    robot_heading: np.ndarray  # (K,)
    robot_band: np.ndarray   # (B, K, 2): the robot anywhere in ``robot_band_m`` behind the target
    end_k: int               # the target's arrival sample (nothing is judged after it)


def sample(scenario: Scenario, rules: Rules = Rules()) -> Tracks:
    """Sample every walk and the nominal followers of the target."""
    walks = [Walk(p) for p in scenario.people]
    target = walks[scenario.target_index]
    t = time_grid(scenario.spec.duration_s, rules)
    xy = np.stack([walk_xy(w, t) for w in walks])
    r = scenario.spec.robot
    followers = [follower((r.x, r.y), target, t, lag) for lag in rules.lags_m]
    robot, robot_heading = follower((r.x, r.y), target, t, rules.robot_lag_m)
    end_k = int(np.searchsorted(t, target.end_s, side="right"))
    return Tracks(t, xy, np.stack([c for c, _ in followers]), np.stack([h for _, h in followers]), robot,
                  robot_heading, robot_band((r.x, r.y), target, t, rules), min(end_k, len(t)))


def robot_band(start: tuple[float, float], target: Walk, t: np.ndarray, rules: Rules = Rules()) -> np.ndarray:
    """(B, K, 2) the robot at every ``robot_band_step_m`` of the band behind the target it may follow in."""
    lo, hi = rules.robot_band_m
    lags = np.arange(lo, hi + 1e-9, rules.robot_band_step_m)
    return np.stack([follower(start, target, t, lag)[0] for lag in lags])


def time_grid(duration_s: float, rules: Rules = Rules()) -> np.ndarray:
    return np.arange(0.0, duration_s + 1e-9, rules.dt_s)


def walk_xy(walk: Walk, t: np.ndarray) -> np.ndarray:
    """(K, 2) floor positions of a walk at times ``t`` (its knots joined by straight lines)."""
    return np.stack([np.interp(t, walk.t, walk.x), np.interp(t, walk.t, walk.y)], axis=-1)


def follower(start: tuple[float, float], target: Walk, t: np.ndarray, lag_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A nominal robot: positions (K, 2) ``lag_m`` behind the target along the trail from ``start`` through the
    target's path, and headings (K,) toward the target."""
    knots_xy = np.concatenate([[start], np.stack([target.x, target.y], axis=-1)])
    knots_s = np.concatenate([[0.0], math.dist(start, (target.x[0], target.y[0])) + target.s])
    s = np.clip(np.interp(t, target.t, target.s) + knots_s[1] - lag_m, 0.0, None)
    cam = np.stack([np.interp(s, knots_s, knots_xy[:, 0]), np.interp(s, knots_s, knots_xy[:, 1])], axis=-1)
    d = walk_xy(target, t) - cam
    return cam, np.arctan2(d[:, 1], d[:, 0])


def seen_shares(scenario: Scenario, tracks: Tracks, rules: Rules = Rules()) -> np.ndarray:
    """(L, P, K) share of each person's width each nominal camera sees (all samples at once)."""
    n_lag = tracks.cams.shape[0]
    return np.stack([shares_from(scenario.plan.segments, tracks.cams[li], tracks.heading[li], tracks.xy, rules)
                     for li in range(n_lag)])


def robot_shares(scenario: Scenario, tracks: Tracks, rules: Rules = Rules()) -> np.ndarray:
    """(1, P, K) the same from the nominal robot at ``robot_lag_m`` (what an occluder is measured by)."""
    return shares_from(scenario.plan.segments, tracks.robot, tracks.robot_heading, tracks.xy, rules)[None]


def shares_from(segs: np.ndarray, cam: np.ndarray, heading: np.ndarray, xy: np.ndarray, rules: Rules = Rules()
                ) -> np.ndarray:
    """(P, K) seen share of each person ``xy`` (P, K, 2) from a camera at ``cam`` (K, 2) facing ``heading`` (K,)."""
    r = rules.body_radius_m
    rel = xy - cam[None, :, :]                                            # (P, K, 2)
    dist = np.hypot(rel[..., 0], rel[..., 1])
    half = np.arcsin(np.clip(r / np.maximum(dist, 1e-6), 0.0, 1.0))
    ang = np.arctan2(rel[..., 1], rel[..., 0])[..., None] + np.linspace(-1.0, 1.0, rules.rays) * half[..., None]
    u = np.stack([np.cos(ang), np.sin(ang)], axis=-1)                     # (P, K, R, 2) unit rays
    reach = np.clip((rel[:, :, None, :] * u).sum(-1), 0.0, None)         # along each ray to its own person
    # Walls: the first segment each ray meets (every ray has its own origin).
    p0 = segs[:, :2]
    e = segs[:, 2:] - p0                                                  # (S, 2)
    w = p0[None, :, :] - cam[:, None, :]                                  # (K, S, 2)
    ux, uy = u[..., 0][..., None], u[..., 1][..., None]                   # (P, K, R, 1)
    denom = ux * e[:, 1] - uy * e[:, 0]                                   # (P, K, R, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, None, :, 0] * e[:, 1] - w[None, :, None, :, 1] * e[:, 0]) / denom
        sg = (w[None, :, None, :, 0] * uy - w[None, :, None, :, 1] * ux) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (sg >= 0.0) & (sg <= 1.0)
    wall = np.where(hit, t, np.inf).min(axis=-1)                          # (P, K, R)
    clear = wall >= reach
    # Nearer people: a ray passes through another's disc before it reaches its own person.
    proj = np.einsum("qkd,pkrd->pkrq", rel, u)                            # along ray (p, r) to person q
    perp = np.abs(np.einsum("qkd,pkrd->pkrq", rel, np.stack([-u[..., 1], u[..., 0]], axis=-1)))
    blocks = (proj > 0) & (perp < r) & (proj + 0.05 < reach[..., None])
    P = xy.shape[0]
    blocks[np.arange(P), :, :, np.arange(P)] = False
    clear &= ~blocks.any(axis=-1)
    off = np.abs((ang - heading[None, :, None] + np.pi) % (2 * np.pi) - np.pi)
    clear &= (off <= math.radians(rules.hfov_deg) / 2.0) & (dist[..., None] <= rules.max_range_m)
    return clear.mean(axis=-1)


def lookalikes(scenario: Scenario) -> list[int]:
    """Indices of the people in the target's shirt (other than the target)."""
    shirt = scenario.target.shirt
    return [i for i, p in enumerate(scenario.people) if i != scenario.target_index and p.shirt == shirt]


def physical_problems(scenario: Scenario, tracks: Tracks, rules: Rules = Rules()) -> list[str]:
    """What makes the scenario physically impossible (empty: valid)."""
    names = [p.name for p in scenario.people]
    problems = []
    for i, name in enumerate(names):
        problems += clearance_problems(name, tracks.xy[i], {n: tracks.xy[j] for j, n in enumerate(names) if j > i},
                                       scenario.plan.segments, tracks.t, rules,
                                       robot=None if i == scenario.target_index else tracks.robot_band[:, :tracks.end_k])
    return problems


def clearance_problems(name: str, xy: np.ndarray, others: dict[str, np.ndarray], segs: np.ndarray, t: np.ndarray,
                       rules: Rules = Rules(), *, robot: np.ndarray | None = None) -> list[str]:
    """Why one person's walk ``xy`` (K, 2) is impossible: too near a wall, another person, or the robot
    (``robot`` (B, K', 2): wherever it may be at each of the first K' samples)."""
    problems = []
    d = _wall_distance(xy, segs)
    k = int(np.argmin(d))
    if d[k] < rules.wall_clear_m:
        problems.append(f"{name} passes {d[k]:.2f} m from a wall at t = {t[k]:.1f} s")
    for other, oxy in others.items():
        d = np.hypot(*(xy - oxy).T)
        k = int(np.argmin(d))
        if d[k] < rules.people_clear_m:
            problems.append(f"{name} and {other} come {d[k]:.2f} m apart at t = {t[k]:.1f} s")
    if robot is not None and robot.shape[1]:
        rel = xy[None, :robot.shape[1]] - robot
        d = np.hypot(rel[..., 0], rel[..., 1]).min(axis=0)
        k = int(np.argmin(d))
        if d[k] < rules.robot_clear_m:
            problems.append(f"{name} walks into the following robot ({d[k]:.2f} m) at t = {t[k]:.1f} s")
    return problems


def decidability_problems(scenario: Scenario, tracks: Tracks, shares: np.ndarray,
                          rules: Rules = Rules()) -> list[str]:
    """Why a careful watcher of the camera could not tell the target from a look-alike (empty: decidable)."""
    ti, end = scenario.target_index, tracks.end_k
    seen = (shares >= rules.seen_share).all(axis=0)[:, :end]   # (P, K): seen from every nominal follower
    stretches = _stretches(~seen[ti], merge=round(rules.merge_s / rules.dt_s))
    grace = round(rules.grace_s / rules.dt_s)
    names = [p.name for p in scenario.people]
    problems = []
    for li in lookalikes(scenario):
        for k0, k1 in stretches:
            if k0 == 0:
                continue  # hidden from the start: it is selected only once seen
            w0, w1 = max(0, k0 - grace), min(end, k1 + grace)
            why = ""
            # The look-alike seen again (or for the first time) while the target is out of sight.
            for k in _reappearances(seen[li], range(k0, min(k1 + 1, w1))):
                why = self_or_other(tracks, seen, li, ti, k, w0, rules)
                if why:
                    why = f"look-alike {names[li]} {why}"
                    break
            # The target seen again while the look-alike, seen in this stretch, is out of sight.
            if not why and k1 < end and not seen[li, k1 - 1]:
                why = self_or_other(tracks, seen, ti, li, k1, w0, rules)
                why = why and f"the target {why} (look-alike {names[li]})"
            if why:
                problems.append(f"{why}; target hidden {tracks.t[k0]:.1f}-{tracks.t[min(k1, end - 1)]:.1f} s")
                break
    return problems


def self_or_other(tracks: Tracks, seen: np.ndarray, who: int, other: int, k: int, w0: int, rules: Rules) -> str:
    """Why ``who``, seen again at sample ``k``, could as well be ``other`` (out of sight then); "" if not.

    Each is predicted from where it was last seen (at its velocity then, within a radius growing with the
    time since). ``other`` must have been seen since ``w0`` (a stale sighting predicts nothing). Ambiguous
    when ``who`` is inside the other's region and, in squared distances over half the radius, explained by
    the other no worse than by itself plus ``swap_margin``; a newcomer inside it is always ambiguous."""
    last_other = _last_seen_before(seen[other], k)
    if last_other is None or last_other < w0:
        return ""
    d_sw, r_sw = _off_prediction(tracks, other, last_other, tracks.xy[who, k], k, rules)
    if d_sw > r_sw:
        return ""
    last_self = _last_seen_before(seen[who], k)
    where = f"at t = {tracks.t[k]:.1f} s {d_sw:.2f} m from where the other could be (< {r_sw:.2f} m)"
    if last_self is None:
        return f"appears for the first time {where}"
    d_id, r_id = _off_prediction(tracks, who, last_self, tracks.xy[who, k], k, rules)
    if (2.0 * d_sw / r_sw) ** 2 < (2.0 * d_id / r_id) ** 2 + rules.swap_margin:
        return f"is seen again {where}, {d_id:.2f} m from where it could be itself (< {r_id:.2f} m)"
    return ""


def hidden_stretches(scenario: Scenario, tracks: Tracks, shares: np.ndarray,
                     rules: Rules = Rules()) -> list[tuple[float, float]]:
    """(start, end) seconds of the target hidden from any of the cameras of ``shares`` (L, P, K) until it arrives."""
    ti, end = scenario.target_index, tracks.end_k
    hidden = ~(shares[:, ti, :end] >= rules.seen_share).all(axis=0)
    return stretches_s(hidden, tracks.t, rules)


def stretches_s(mask: np.ndarray, t: np.ndarray, rules: Rules = Rules()) -> list[tuple[float, float]]:
    """(start, end) seconds of the stretches where ``mask`` (over ``t``) holds, short gaps bridged."""
    return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in _stretches(mask, merge=round(rules.merge_s / rules.dt_s))]


# -- helpers ------------------------------------------------------------------------------------------

def _off_prediction(tracks: Tracks, who: int, last_k: int, xy: np.ndarray, k: int, rules: Rules) -> tuple[float, float]:
    """How far ``xy`` at sample ``k`` is from where ``who``, last seen at ``last_k``, would be by then walking on at
    its last velocity; and the radius of where it plausibly is (noise + speed change × time)."""
    p = tracks.xy[who]
    kv = max(0, last_k - round(rules.velocity_s / rules.dt_s))
    vel = (p[last_k] - p[kv]) / max(tracks.t[last_k] - tracks.t[kv], 1e-9)
    dt = tracks.t[k] - tracks.t[last_k]
    return float(np.hypot(*(xy - (p[last_k] + vel * dt)))), rules.noise_m + rules.speed_change_mps * dt


def _reappearances(seen: np.ndarray, ks: Sequence[int]) -> list[int]:
    """Samples of ``ks`` at which a person is seen and was not the sample before."""
    return [k for k in ks if k >= 1 and seen[k] and not seen[k - 1]]


def _last_seen_before(seen: np.ndarray, k: int) -> int | None:
    idx = np.flatnonzero(seen[:k])
    return int(idx[-1]) if len(idx) else None


def _stretches(mask: np.ndarray, *, merge: int) -> list[tuple[int, int]]:
    """[start, end) index ranges where ``mask`` holds, gaps of fewer than ``merge`` samples bridged."""
    idx = np.flatnonzero(mask)
    if not len(idx):
        return []
    out = [[int(idx[0]), int(idx[0]) + 1]]
    for k in idx[1:]:
        if k - out[-1][1] < merge:
            out[-1][1] = int(k) + 1
        else:
            out.append([int(k), int(k) + 1])
    return [(a, b) for a, b in out]


def _dilate(mask: np.ndarray, n: int) -> np.ndarray:
    if n <= 0 or not mask.any():
        return mask.copy()
    c = np.convolve(mask.astype(np.int32), np.ones(2 * n + 1, dtype=np.int32), mode="same")
    return c > 0


def _wall_distance(points: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 2) to the nearest segment (S, 4)."""
    p = segs[None, :, :2]
    e = segs[None, :, 2:] - p
    ll = np.maximum((e * e).sum(-1), 1e-12)
    u = np.clip(((points[:, None, :] - p) * e).sum(-1) / ll, 0.0, 1.0)
    c = p + u[..., None] * e
    return np.hypot(points[:, None, 0] - c[..., 0], points[:, None, 1] - c[..., 1]).min(axis=1)
