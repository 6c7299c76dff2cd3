"""Poisson draws by inverting the CDF at a given uniform, so one seeded uniform per learner
fixes a whole boosting step (and a test can trace it by hand).

:func:`poisson_from_uniforms` inverts many at once with the same arithmetic as
:func:`poisson_from_uniform` (the terms e^−λ·λ^k/k! as a running product, the CDF as a running
sum, both in the same order), so it gives the same k bit for bit.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

_NORMAL = NormalDist()
NORMAL_ABOVE = 50.0  # above this λ the draw is the normal approximation
_MAX_K = 1000        # where the inversion gives up (the CDF has reached 1 in floating point)


def poisson_from_uniform(u: float, lam: float) -> int:
    """The smallest k with P(K ≤ k) ≥ u for K ~ Poisson(lam); normal approximation above lam = 50."""
    if lam <= 0.0:
        return 0
    if lam > NORMAL_ABOVE:
        return max(0, int(round(lam + math.sqrt(lam) * _NORMAL.inv_cdf(min(max(u, 1e-12), 1 - 1e-12)))))
    p = math.exp(-lam)
    cdf, k = p, 0
    while u > cdf and k < _MAX_K:
        k += 1
        p *= lam / k
        cdf += p
    return k


def poisson_from_uniforms(u: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """:func:`poisson_from_uniform` of every (u, λ) pair, as float64 of u's shape.

    The CDF is tabulated up to a depth the largest λ (≤ 50) cannot plausibly reach; the rare
    draw beyond the table, and every λ above 50, is done one by one.
    """
    u = np.asarray(u, dtype=np.float64)
    lam = np.maximum(np.asarray(lam, dtype=np.float64), 0.0)
    flat_u, flat_lam = u.reshape(-1), lam.reshape(-1)
    top = float(flat_lam.max()) if flat_lam.size else 0.0
    small = min(top, NORMAL_ABOVE)
    depth = int(small + 8.0 * math.sqrt(small)) + 8
    terms = np.empty((flat_lam.size, depth + 1))
    terms[:, 0] = np.exp(-flat_lam)
    np.divide(flat_lam[:, None], np.arange(1, depth + 1, dtype=np.float64), out=terms[:, 1:])
    cdf = np.cumsum(np.cumprod(terms, axis=1), axis=1)
    k = np.count_nonzero(flat_u[:, None] > cdf, axis=1).astype(np.float64)
    redo = k > depth
    if top > NORMAL_ABOVE:
        redo |= flat_lam > NORMAL_ABOVE
    for i in np.flatnonzero(redo).tolist():
        k[i] = poisson_from_uniform(float(flat_u[i]), float(flat_lam[i]))
    return k.reshape(u.shape)
