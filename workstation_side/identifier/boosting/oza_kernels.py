"""OzaBoost's chains over its learners, and its learners' votes, compiled (numba).

Learner m's λ for a sample depends on what learners 0 … m − 1 made of it, and the next sample's chain
on the λ^sc, λ^sw this one left: S × L steps of a few float operations, each depending on the one
before, which no array operation can do at once. In Python they cost as much as everything else of a
frame together (bench/boosting.py); compiled, a microsecond. The arithmetic is that of
:meth:`OzaBoost._chain` with :func:`~.poisson.poisson_from_uniform`, in the same order, so the same k's
and λ's bit for bit (tests check the kernels against those Python functions).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workstation_side.identifier.boosting.poisson import MAX_K, NORMAL_ABOVE
from workstation_side.identifier.learners.stump_kernels import answer, learn_sample


@njit(cache=True)
def _normal_inv_cdf(p: float) -> float:
    """The standard normal's inverse CDF, transcribed from CPython's statistics._normal_dist_inv_cdf (Wichura's
    AS241) with mu = 0 and sigma = 1, so the same float operations in the same order."""
    mu, sigma = 0.0, 1.0
    # There is no closed-form solution to the inverse CDF for the normal
    # distribution, so we use a rational approximation instead:
    # Wichura, M.J. (1988). "Algorithm AS241: The Percentage Points of the
    # Normal Distribution".  Applied Statistics. Blackwell Publishing. 37
    # (3): 477–484. doi:10.2307/2347330. JSTOR 2347330.
    q = p - 0.5
    if math.fabs(q) <= 0.425:
        r = 0.180625 - q * q
        # Hash sum: 55.88319_28806_14901_4439
        num = (((((((2.50908_09287_30122_6727e+3 * r +
                     3.34305_75583_58812_8105e+4) * r +
                     6.72657_70927_00870_0853e+4) * r +
                     4.59219_53931_54987_1457e+4) * r +
                     1.37316_93765_50946_1125e+4) * r +
                     1.97159_09503_06551_4427e+3) * r +
                     1.33141_66789_17843_7745e+2) * r +
                     3.38713_28727_96366_6080e+0) * q
        den = (((((((5.22649_52788_52854_5610e+3 * r +
                     2.87290_85735_72194_2674e+4) * r +
                     3.93078_95800_09271_0610e+4) * r +
                     2.12137_94301_58659_5867e+4) * r +
                     5.39419_60214_24751_1077e+3) * r +
                     6.87187_00749_20579_0830e+2) * r +
                     4.23133_30701_60091_1252e+1) * r +
                     1.0)
        x = num / den
        return mu + (x * sigma)
    r = p if q <= 0.0 else 1.0 - p
    r = math.sqrt(-math.log(r))
    if r <= 5.0:
        r = r - 1.6
        # Hash sum: 49.33206_50330_16102_89036
        num = (((((((7.74545_01427_83414_07640e-4 * r +
                     2.27238_44989_26918_45833e-2) * r +
                     2.41780_72517_74506_11770e-1) * r +
                     1.27045_82524_52368_38258e+0) * r +
                     3.64784_83247_63204_60504e+0) * r +
                     5.76949_72214_60691_40550e+0) * r +
                     4.63033_78461_56545_29590e+0) * r +
                     1.42343_71107_49683_57734e+0)
        den = (((((((1.05075_00716_44416_84324e-9 * r +
                     5.47593_80849_95344_94600e-4) * r +
                     1.51986_66563_61645_71966e-2) * r +
                     1.48103_97642_74800_74590e-1) * r +
                     6.89767_33498_51000_04550e-1) * r +
                     1.67638_48301_83803_84940e+0) * r +
                     2.05319_16266_37758_82187e+0) * r +
                     1.0)
    else:
        r = r - 5.0
        # Hash sum: 47.52583_31754_92896_71629
        num = (((((((2.01033_43992_92288_13265e-7 * r +
                     2.71155_55687_43487_57815e-5) * r +
                     1.24266_09473_88078_43860e-3) * r +
                     2.65321_89526_57612_30930e-2) * r +
                     2.96560_57182_85048_91230e-1) * r +
                     1.78482_65399_17291_33580e+0) * r +
                     5.46378_49111_64114_36990e+0) * r +
                     6.65790_46435_01103_77720e+0)
        den = (((((((2.04426_31033_89939_78564e-15 * r +
                     1.42151_17583_16445_88870e-7) * r +
                     1.84631_83175_10054_68180e-5) * r +
                     7.86869_13114_56132_59100e-4) * r +
                     1.48753_61290_85061_48525e-2) * r +
                     1.36929_88092_27358_05310e-1) * r +
                     5.99832_20655_58879_37690e-1) * r +
                     1.0)
    x = num / den
    if q < 0.0:
        x = -x
    return mu + (x * sigma)


@njit(cache=True)
def poisson(u: float, lam: float) -> int:
    """:func:`~.poisson.poisson_from_uniform`, compiled: the smallest k with P(K ≤ k) ≥ u for K ~ Poisson(lam)."""
    if lam <= 0.0:
        return 0
    if lam > NORMAL_ABOVE:
        z = _normal_inv_cdf(min(max(u, 1e-12), 1 - 1e-12))
        return max(0, int(np.rint(lam + math.sqrt(lam) * z)))  # Python's round(): half to even
    p = math.exp(-lam)
    cdf, k = p, 0
    while u > cdf and k < MAX_K:
        k += 1
        p *= lam / k
        cdf += p
    return k


@njit(cache=True)
def _step(m: int, r: int, lam: float, lam_sc: np.ndarray, lam_sw: np.ndarray) -> float:
    """Oza's bookkeeping after learner m's outcome ``r`` (1 right, −1 wrong, 0 abstains); the next learner's λ."""
    if r == 1:
        a = lam_sc[m] + lam
        lam_sc[m] = a
        return lam * ((a + lam_sw[m]) / (2.0 * a))
    if r == -1:
        b = lam_sw[m] + lam
        lam_sw[m] = b
        return lam * ((lam_sc[m] + b) / (2.0 * b))
    return lam


@njit(cache=True)
def sequence(stats: np.ndarray, lam_sc: np.ndarray, lam_sw: np.ndarray, U: np.ndarray, lam0: np.ndarray,
             X: np.ndarray, y: np.ndarray, var_floor: float) -> None:
    """Oza's steps over the samples (X (S, F), labels y (S,), weights lam0 (S,)) in order: learner m learns
    sample s k ~ Poisson(λ) times (k from ``U[s, m]``) into the stump sums ``stats``, and its answer on the
    sample *after* that decides the next learner's λ."""
    S, L = U.shape
    for s in range(S):
        lam = lam0[s]
        if lam <= 0.0:
            continue
        for m in range(L):
            k = poisson(U[s, m], lam)
            if k:
                learn_sample(stats, m, X[s], y[s], float(k))
            lam = _step(m, answer(stats, m, X[s], y[s], var_floor), lam, lam_sc, lam_sw)


@njit(cache=True)
def frame_draws(U: np.ndarray, lam0: np.ndarray, outcomes: np.ndarray, lam_sc: np.ndarray, lam_sw: np.ndarray,
                ks: np.ndarray) -> None:
    """The frame-synchronous chains: every learner's outcome on every sample is known beforehand
    (``outcomes`` (S, L): 1 right, −1 wrong, 0 abstains). Runs each sample's chain in turn, updating
    ``lam_sc``/``lam_sw`` (L,) in place, and writes each learner's Poisson k for each sample (from ``U[s, m]``)
    into ``ks`` (S, L)."""
    S, L = U.shape
    for s in range(S):
        lam = lam0[s]
        for m in range(L):
            ks[s, m] = poisson(U[s, m], lam)
            if lam > 0.0:
                lam = _step(m, outcomes[s, m], lam, lam_sc, lam_sw)


@njit(cache=True)
def model_weights(lam_sc: np.ndarray, lam_sw: np.ndarray, prior: float, max_odds: float, out: np.ndarray) -> None:
    """Each learner's vote log((1 − ε)/ε) into ``out``: (1 − ε)/ε = (λsc + a)/(λsw + a) with ``prior`` a, capped
    at ``max_odds``; 0 where ε ≥ ½ (λsc ≤ λsw, which includes learners that never answered)."""
    for m in range(lam_sc.shape[0]):
        sc, sw = lam_sc[m], lam_sw[m]
        if sc > sw:
            odds = (sc + prior) / (sw + prior) if sw + prior > 0.0 else math.inf
            out[m] = math.log(min(odds, max_odds))
        else:
            out[m] = 0.0


def warm() -> None:
    """Load (or compile, the first time) every kernel, so the first frame does not wait for it."""
    one, lam, sums = np.zeros((1, 1)), np.ones(1), np.zeros((3, 2, 1, 1))
    frame_draws(one, lam, np.zeros((1, 1), dtype=np.int8), np.zeros(1), np.zeros(1), np.zeros((1, 1)))
    sequence(sums, np.zeros(1), np.zeros(1), one, lam, one, np.zeros(1, dtype=np.intp), 1e-4)
    model_weights(np.zeros(1), np.zeros(1), 1.0, 2.0, np.zeros(1))
    poisson(0.5, 60.0)


warm()
