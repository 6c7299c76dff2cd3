"""Poisson draws by inverting the CDF at a given uniform, so one seeded uniform per learner
fixes a whole boosting step (and a test can trace it by hand). :func:`.oza_kernels.poisson` is this
function compiled, for the chains that run there.
"""

from __future__ import annotations

import math
from statistics import NormalDist


_NORMAL = NormalDist()
NORMAL_ABOVE = 50.0  # above this λ the draw is the normal approximation
MAX_K = 1000         # where the inversion gives up (the CDF has reached 1 in floating point)


def poisson_from_uniform(u: float, lam: float) -> int:
    """The smallest k with P(K ≤ k) ≥ u for K ~ Poisson(lam); normal approximation above lam = 50."""
    if lam <= 0.0:
        return 0
    if lam > NORMAL_ABOVE:
        return max(0, int(round(lam + math.sqrt(lam) * _NORMAL.inv_cdf(min(max(u, 1e-12), 1 - 1e-12)))))
    p = math.exp(-lam)
    cdf, k = p, 0
    while u > cdf and k < MAX_K:
        k += 1
        p *= lam / k
        cdf += p
    return k
