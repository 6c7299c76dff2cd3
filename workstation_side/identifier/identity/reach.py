"""Where the target can be: who is physically reachable from where it was last seen, in the time elapsed.

A walker goes no faster than ``walk_speed_max``, changes velocity no faster than ``walk_accel_max``, and by no
more than ``velocity_change_max`` (stopping, turning a corner, speeding up). So ``dt`` seconds after the
target was last seen at p0 walking at v0, it is within ``walk_speed_max · dt`` of p0, and within
D(dt) of where its course would have taken it, p0 + v0·dt: D = ``walk_accel_max`` · dt² / 2 while the velocity
can still be changing (dt ≤ Δv/a), then Δv · dt − Δv² / (2a) (both discs hold every path within the limits).
What lies beyond a disc is measured against the noise: the
covariances of the last sighting and of the candidate's position, plus the velocity's uncertainty growing
with ``dt`` — within ``reach_sigmas`` (Mahalanobis) it could still be the target. At ``dt = 0`` this is
"could be the same person": two people that fail it are two people.
"""

from __future__ import annotations

import numpy as np

from common.config.identifier import IdentitySection
from workstation_side.identifier.memory import Whereabouts

VELOCITY_WINDOW_S = 1.0  # without a tracker's velocity: fitted over the sightings of this long


def seen(where: Whereabouts, now_s: float, xy: np.ndarray, cov: np.ndarray, velocity: np.ndarray | None,
         cfg: IdentitySection) -> None:
    """The target was seen at ``xy`` (covariance ``cov``) at ``now_s``: its whereabouts, and its velocity — the
    tracker's when given, else the least-squares slope of its sightings over the last ``VELOCITY_WINDOW_S``;
    no faster than a walker."""
    xy = np.asarray(xy, dtype=np.float64)
    if not np.isfinite(xy).all():
        return
    where.recent.append((now_s, float(xy[0]), float(xy[1])))
    while where.recent and now_s - where.recent[0][0] > VELOCITY_WINDOW_S:
        where.recent.popleft()
    if velocity is not None and np.isfinite(velocity).all():
        v = np.asarray(velocity, dtype=np.float64)
    elif len(where.recent) >= 3:
        t, x, y = np.array(where.recent).T
        t = t - t.mean()
        span = float(t @ t)
        v = np.array([t @ (x - x.mean()), t @ (y - y.mean())]) / span if span > 0 else np.zeros(2)
    else:
        v = np.zeros(2)
    speed = float(np.hypot(*v))
    where.velocity = v * (min(1.0, cfg.walk_speed_max / speed) if speed > 0 else 1.0)
    where.seen_s, where.xy = now_s, xy.copy()
    where.cov = np.nan_to_num(np.asarray(cov, dtype=np.float64), nan=1.0).copy()


def _beyond(xy: np.ndarray, centre: np.ndarray, radius: float, inv: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis length of each point's offset beyond a disc (0 inside it)."""
    d = xy - centre
    r = np.linalg.norm(d, axis=1)
    e = d * (np.maximum(r - radius, 0.0) / np.where(r > 0, r, 1.0))[:, None]
    return np.einsum("ni,nij,nj->n", e, inv, e)


def reachable(where: Whereabouts, now_s: float, xy: np.ndarray, cov: np.ndarray, cfg: IdentitySection) -> np.ndarray:
    """(N,) whether the target could be at each position ``xy`` (N, 2), covariance ``cov`` (N, 2, 2), by now.

    Unknown positions (NaN) and an unknown last position are not ruled out: reachability only ever says no.
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if not where.known or not len(xy):
        return np.ones(len(xy), dtype=bool)
    dt = max(now_s - where.seen_s, 0.0)
    total = np.nan_to_num(where.cov[None, :, :] + np.asarray(cov, dtype=np.float64).reshape(-1, 2, 2), nan=1.0)
    total = total + np.eye(2) * ((cfg.velocity_noise * dt) ** 2 + 1e-6)
    inv = np.linalg.inv(total)
    known = np.isfinite(xy).all(axis=1)
    p = np.where(known[:, None], xy, where.xy)
    gate = cfg.reach_sigmas ** 2
    ok = (_beyond(p, where.xy, cfg.walk_speed_max * dt, inv) <= gate) \
        & (_beyond(p, where.xy + where.velocity * dt, off_course_m(dt, cfg), inv) <= gate)
    return ok | ~known


def off_course_m(dt: float, cfg: IdentitySection) -> float:
    """How far from its course a walker can be ``dt`` seconds on (bounded acceleration, bounded change of velocity)."""
    a, dv = cfg.walk_accel_max, cfg.velocity_change_max
    return 0.5 * a * dt ** 2 if dt <= dv / a else dv * dt - dv ** 2 / (2.0 * a)
