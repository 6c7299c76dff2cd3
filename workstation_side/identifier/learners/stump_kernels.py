"""The stump bank's loops, compiled (numba): which feature each stump answers with, its answer, scoring a
frame, learning.

A frame of the identifier is a few people and 40 stumps: every array is a few hundred numbers, so numpy
code spends its time calling numpy (~70 calls of a few µs each per frame, measured in bench/boosting.py),
not computing. These loops do the arithmetic in one call each. Compiled once and cached beside this file
(``cache=True``); importing the module loads them.

Sums are laid out as in :class:`.stump.StumpBank`: ``stats[t, c, f, l]``, t = Σ weight, Σ w·x, Σ w·x² of
class c on feature f seen by stump l. Where a class has no weight its sums are 0, so dividing by
max(w, TINY) gives its mean as 0 without a test. A feature value that is not finite (NaN: unknown; ±inf:
no measurement either) is neither learnt nor answered on.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TINY = 1e-300


@njit(cache=True)
def _log(x: float) -> float:
    return math.log(x) if x > 0.0 else -math.inf


@njit(cache=True)
def best_feature(stats: np.ndarray, lrn: int, var_floor: float, increasing: bool) -> tuple[int, float, float]:
    """Stump ``lrn``'s feature of largest Fisher ratio (between-class over pooled within-class scatter; the first
    on ties; −1 for a feature never seen), with its pooled variance and total weight. ``increasing`` (two
    classes; features that are similarities to class 1): only features on which class 1's mean is the higher
    are chosen — more of a similarity never means less of class 1; with none, total weight 0 (it abstains)."""
    C, F = stats.shape[1], stats.shape[2]
    best, at, at_var, at_tot = -math.inf, 0, 1.0, 0.0
    for j in range(F):
        wtot = sum1 = within = 0.0
        for c in range(C):
            w, a = stats[0, c, j, lrn], stats[1, c, j, lrn]
            wtot += w
            sum1 += a
            within += stats[2, c, j, lrn] - a * (a / max(w, TINY))
        safe = max(wtot, TINY)
        var = max(within / safe, var_floor)
        grand = sum1 / safe
        between = 0.0
        for c in range(C):
            w = stats[0, c, j, lrn]
            d = stats[1, c, j, lrn] / max(w, TINY) - grand
            between += w * (d * d)
        ratio = between / safe / var if wtot > 0.0 else -1.0
        if increasing and C == 2 and stats[1, 1, j, lrn] / max(stats[0, 1, j, lrn], TINY) \
                < stats[1, 0, j, lrn] / max(stats[0, 0, j, lrn], TINY):
            continue
        if ratio > best:
            best, at, at_var, at_tot = ratio, j, var, wtot
    return at, at_var, at_tot


@njit(cache=True)
def answer(stats: np.ndarray, lrn: int, x: np.ndarray, c: int, var_floor: float, increasing: bool) -> int:
    """RIGHT (1) / WRONG (−1) / ABSTAIN (0: its feature not finite, or nothing learnt) of stump ``lrn`` on sample
    ``x`` (F,) of class ``c``: at its best feature, the class of largest log w_c − (x − μ_c)²/(2σ²)."""
    at, var, wtot = best_feature(stats, lrn, var_floor, increasing)
    v = x[at]
    if not (math.isfinite(v) and wtot > 0.0):
        return 0
    top, guess = -math.inf, 0
    for k in range(stats.shape[1]):
        w = stats[0, k, at, lrn]
        d = v - stats[1, k, at, lrn] / max(w, TINY)
        logit = _log(w) - d * d / (2.0 * var)
        if k == 0 or logit > top:
            top, guess = logit, k
    return 1 if guess == c else -1


@njit(cache=True)
def choose_one(stats: np.ndarray, lrn: int, var_floor: float, f: np.ndarray, var_f: np.ndarray, params: np.ndarray,
               increasing: bool) -> None:
    """:func:`choose` of stump ``lrn`` alone."""
    at, var, wtot = best_feature(stats, lrn, var_floor, increasing)
    f[lrn], var_f[lrn] = at, var
    params[3, lrn] = wtot
    if stats.shape[1] == 2:
        w0, w1 = stats[0, 0, at, lrn], stats[0, 1, at, lrn]
        mu0, mu1 = stats[1, 0, at, lrn] / max(w0, TINY), stats[1, 1, at, lrn] / max(w1, TINY)
        params[0, lrn] = _log(w1) - _log(w0)   # NaN if nothing learnt: params[3] says it cannot answer
        params[1, lrn] = (mu1 - mu0) / var
        params[2, lrn] = (mu0 + mu1) * 0.5


@njit(cache=True)
def choose(stats: np.ndarray, var_floor: float, f: np.ndarray, var_f: np.ndarray, params: np.ndarray,
           increasing: bool) -> None:
    """Each stump's best feature into ``f`` (L,) and its pooled variance into ``var_f`` (L,); with two classes its
    answer as a log-odds of class 1 linear in the feature, bias + slope·(x − mid), into ``params`` (4, L):
    bias log(w1/w0), slope (μ1 − μ0)/σ², mid (μ0 + μ1)/2, and the weight it has seen (0: cannot answer)."""
    for lrn in range(stats.shape[3]):
        choose_one(stats, lrn, var_floor, f, var_f, params, increasing)


@njit(cache=True)
def choose_learnt(stats: np.ndarray, weights: np.ndarray, var_floor: float, f: np.ndarray, var_f: np.ndarray,
                  params: np.ndarray, increasing: bool) -> None:
    """:func:`choose` of the stumps that have just learnt (``weights`` (S, L) of :func:`learn_weighted`: a column
    not all 0); the others' sums, so their choice, are as they were."""
    for lrn in range(weights.shape[1]):
        for s in range(weights.shape[0]):
            if weights[s, lrn] != 0.0:
                choose_one(stats, lrn, var_floor, f, var_f, params, increasing)
                break


@njit(cache=True)
def _expit(v: float) -> float:
    if v >= 0.0:
        return 1.0 / (1.0 + math.exp(-v))
    e = math.exp(v)
    return e / (1.0 + e)


@njit(cache=True)
def score_two_class(X: np.ndarray, f: np.ndarray, params: np.ndarray, alpha: np.ndarray, log_odds: np.ndarray,
                    able: np.ndarray, p1: np.ndarray) -> None:
    """Every stump's log-odds of class 1 on every row of X into ``log_odds`` (N, L), whether it could answer
    (its feature known, something learnt) into ``able`` (N, L), and the α-weighted mean of the answering
    stumps' P(class 1) into ``p1`` (N,) (½ where none answered)."""
    N, L = X.shape[0], f.shape[0]
    for n in range(N):
        num = den = 0.0
        for lrn in range(L):
            x = X[n, f[lrn]]
            v = params[0, lrn] + params[1, lrn] * (x - params[2, lrn])
            log_odds[n, lrn] = v
            ok = params[3, lrn] > 0.0 and math.isfinite(x)
            able[n, lrn] = ok
            if ok:
                num += alpha[lrn] * _expit(v)
                den += alpha[lrn]
        p1[n] = num / den if den > 0.0 else 0.5


@njit(cache=True)
def score_two_class_proba(X: np.ndarray, f: np.ndarray, params: np.ndarray, alpha: np.ndarray, log_odds: np.ndarray,
                          able: np.ndarray, proba: np.ndarray) -> None:
    """:func:`score_two_class` with its P(class 1) written as class probabilities, ``proba[n] = (1 − p1, p1)``."""
    N = X.shape[0]
    p1 = np.empty(N)
    score_two_class(X, f, params, alpha, log_odds, able, p1)
    for n in range(N):
        proba[n, 1] = p1[n]
        proba[n, 0] = 1.0 - p1[n]


@njit(cache=True)
def answers_two_class(log_odds: np.ndarray, able: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """RIGHT (1) / WRONG (−1) / ABSTAIN (0) of every stump on every sample of labels ``y`` into ``out`` (S, L),
    from :func:`score_two_class`'s log-odds (class 1 where positive)."""
    S, L = log_odds.shape
    for s in range(S):
        positive = y[s] == 1
        for lrn in range(L):
            if not able[s, lrn]:
                out[s, lrn] = 0
            elif (log_odds[s, lrn] > 0.0) == positive:
                out[s, lrn] = 1
            else:
                out[s, lrn] = -1


@njit(cache=True)
def learn_sample(stats: np.ndarray, lrn: int, x: np.ndarray, c: int, k: float) -> None:
    """Stump ``lrn`` learns sample ``x`` (F,) of class ``c`` with weight ``k``; unknown features (NaN, or not finite:
    no measurement) are not learnt."""
    for j in range(x.shape[0]):
        v = x[j]
        if math.isfinite(v):
            stats[0, c, j, lrn] += k
            stats[1, c, j, lrn] += k * v
            stats[2, c, j, lrn] += k * (v * v)


@njit(cache=True)
def learn_weighted(stats: np.ndarray, X: np.ndarray, y: np.ndarray, weights: np.ndarray) -> None:
    """Stump l learns sample s (X[s], class y[s]) with weight ``weights[s, l]``, samples in order."""
    for s in range(X.shape[0]):
        for lrn in range(weights.shape[1]):
            k = weights[s, lrn]
            if k != 0.0:
                learn_sample(stats, lrn, X[s], y[s], k)


def warm() -> None:
    """Load (or compile, the first time) every kernel, so the first frame does not wait for it."""
    stats = np.zeros((3, 2, 1, 1))
    f, params, var = np.zeros(1, dtype=np.intp), np.zeros((4, 1)), np.zeros(1)
    X, y = np.zeros((1, 1)), np.zeros(1, dtype=np.intp)
    learn_weighted(stats, X, y, np.ones((1, 1)))
    choose(stats, 1e-4, f, var, params, False)
    choose_learnt(stats, np.ones((1, 1)), 1e-4, f, var, params, False)
    answer(stats, 0, X[0], 0, 1e-4, False)
    z, able = np.zeros((1, 1)), np.zeros((1, 1), dtype=np.bool_)
    score_two_class(X, f, params, np.zeros(1), z, able, np.zeros(1))
    answers_two_class(z, able, y, np.zeros((1, 1), dtype=np.int8))
    score_two_class_proba(X, f, params, np.zeros(1), z, able, np.zeros((1, 2)))


warm()
