"""OzaBoost's chains over its learners, and its learners' votes, compiled (numba).

Learner m's λ for a sample depends on what learners 0 … m − 1 made of it, and the next sample's chain
on the λ^sc, λ^sw this one left: S × L steps of a few float operations, each depending on the one
before, which no array operation can do at once. In Python they cost as much as everything else of a
frame together (bench/boosting.py); compiled, a microsecond. :func:`step` is the bookkeeping of one
learner, shared by every chain (the Python one of :meth:`OzaBoost._chain` too); tests check the kernels
against their Python source and against a plain OzaBoost.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workstation_side.identifier.boosting.poisson import poisson_from_uniform
from workstation_side.identifier.learners.stump_kernels import answer, choose_learnt, learn_sample, learn_weighted


@njit(cache=True)
def step(m: int, r: int, lam: float, lam_sc: np.ndarray, lam_sw: np.ndarray) -> float:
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
             X: np.ndarray, y: np.ndarray, var_floor: float, increasing: bool) -> None:
    """Oza's steps over the samples (X (S, F), labels y (S,), weights lam0 (S,)) in order: learner m learns
    sample s k ~ Poisson(λ) times (k from ``U[s, m]``) into the stump sums ``stats``, and its answer on the
    sample *after* that decides the next learner's λ."""
    S, L = U.shape
    for s in range(S):
        lam = lam0[s]
        if lam <= 0.0:
            continue
        for m in range(L):
            k = poisson_from_uniform(U[s, m], lam)
            if k:
                learn_sample(stats, m, X[s], y[s], float(k))
            lam = step(m, answer(stats, m, X[s], y[s], var_floor, increasing), lam, lam_sc, lam_sw)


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
            ks[s, m] = poisson_from_uniform(U[s, m], lam)
            if lam > 0.0:
                lam = step(m, outcomes[s, m], lam, lam_sc, lam_sw)


@njit(cache=True)
def learn_scored_frame(stats: np.ndarray, lam_sc: np.ndarray, lam_sw: np.ndarray, U: np.ndarray, lam0: np.ndarray,
                       log_odds: np.ndarray, able: np.ndarray, X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A two-class frame just scored (``log_odds``, ``able`` of :func:`..learners.stump_kernels.score_two_class`)
    learnt in one call: each stump's outcome on each sample as ``answers_two_class`` gives it, the chains of
    :func:`frame_draws`, and the stumps learning the k's (``learn_weighted``) — three calls of
    ``OzaBoost.learn_many``, in their order and arithmetic (the bank then settles). Returns the k's (S, L)."""
    S, L = U.shape
    ks = np.empty((S, L))
    for s in range(S):
        lam = lam0[s]
        positive = y[s] == 1
        for m in range(L):
            ks[s, m] = poisson_from_uniform(U[s, m], lam)
            if lam > 0.0:
                r = 0 if not able[s, m] else (1 if (log_odds[s, m] > 0.0) == positive else -1)
                lam = step(m, r, lam, lam_sc, lam_sw)
    learn_weighted(stats, X, y, ks)
    return ks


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


@njit(cache=True)
def learn_scored_frame_settled(stats: np.ndarray, lam_sc: np.ndarray, lam_sw: np.ndarray, U: np.ndarray,
                               lam0: np.ndarray, log_odds: np.ndarray, able: np.ndarray, X: np.ndarray, y: np.ndarray,
                               var_floor: float, increasing: bool, f: np.ndarray, var_f: np.ndarray,
                               params: np.ndarray, prior: float, max_odds: float, alpha: np.ndarray) -> None:
    """:func:`learn_scored_frame`, then what the next frame's answers need — the bank settling (each stump's
    feature and parameters, :func:`..learners.stump_kernels.choose`, redone for the stumps that learnt) and the
    learners' votes
    (:func:`model_weights` into ``alpha``) — in one call: the same three calls' arithmetic, in their order."""
    ks = learn_scored_frame(stats, lam_sc, lam_sw, U, lam0, log_odds, able, X, y)
    choose_learnt(stats, ks, var_floor, f, var_f, params, increasing)  # a stump that learnt nothing chose already
    model_weights(lam_sc, lam_sw, prior, max_odds, alpha)


def warm() -> None:
    """Load (or compile, the first time) every kernel, so the first frame does not wait for it."""
    one, lam, sums = np.zeros((1, 1)), np.ones(1), np.zeros((3, 2, 1, 1))
    frame_draws(one, lam, np.zeros((1, 1), dtype=np.int8), np.zeros(1), np.zeros(1), np.zeros((1, 1)))
    sequence(sums, np.zeros(1), np.zeros(1), one, lam, one, np.zeros(1, dtype=np.intp), 1e-4, False)
    model_weights(np.zeros(1), np.zeros(1), 1.0, 2.0, np.zeros(1))
    learn_scored_frame(sums, np.zeros(1), np.zeros(1), one, lam, one, np.zeros((1, 1), dtype=np.bool_), one,
                       np.zeros(1, dtype=np.intp))
    learn_scored_frame_settled(sums, np.zeros(1), np.zeros(1), one, lam, one, np.zeros((1, 1), dtype=np.bool_), one,
                               np.zeros(1, dtype=np.intp), 1e-4, False, np.zeros(1, dtype=np.intp), np.zeros(1),
                               np.zeros((4, 1)), 1.0, 2.0, np.zeros(1))
    step(0, 1, 1.0, np.zeros(1), np.zeros(1))  # from Python: the chains of other weak learners


warm()
