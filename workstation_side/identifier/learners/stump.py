"""Online weighted decision stumps, stored as one bank so a whole ensemble is learnt and queried at once.

A stump looks at ONE feature. For every feature it keeps, per class, the weighted count, sum
and sum of squares of the values it was shown. With a variance pooled over the classes the
class posteriors along a feature are 1-D Gaussians sharing a width, so for two classes the
decision is a single threshold between the class means (the online stump of Grabner & Bischof
2006); for C classes the axis is cut into C intervals. The stump answers with the feature that
separates the classes best so far, by Fisher's ratio (between-class over pooled within-class
scatter), which the kept sums give in closed form — nothing else has to be remembered.

:class:`StumpBank` holds L such stumps as one (3, C, F, L) array of sums. Its loops — choosing each
stump's feature, a stump's answer, learning, and for two classes scoring a frame — are compiled
(:mod:`.stump_kernels`), so a frame of a few people costs a few calls, whatever L; with two classes a
stump's answer is a log-odds linear in its feature, bias + slope·(x − mid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workstation_side.identifier.learners import stump_kernels as kernels
from workstation_side.identifier.learners.base import FeatureVector, OnlineClassifier, as_matrix, as_vector, softmax

ABSTAIN, WRONG, RIGHT = 0, -1, 1


@dataclass(frozen=True)
class BinaryScores:
    """What a two-class bank said about a frame (:meth:`StumpBank.score_frame`): each stump's log-odds of class 1
    (N, L), and which stumps could answer (N, L): a known feature and something learnt. :meth:`StumpBank.answers`
    on the same frame reuses it."""

    X: np.ndarray
    log_odds: np.ndarray
    able: np.ndarray


class StumpBank:
    """L online decision stumps over F features and C classes, learnt and queried together.

    The sums are one (3, C, F, L) array — Σ weight, Σ w·x, Σ w·x² per class, feature and learner
    (``w``, ``s1``, ``s2`` are views of shape (C, F, L)).
    """

    def __init__(self, n_learners: int, n_features: int, n_classes: int = 2, *, var_floor: float = 1e-4,
                 increasing: bool = False) -> None:
        """``increasing`` (two classes): every feature is a similarity to class 1, so more of it can never mean
        less of class 1 — a stump only splits on features whose class-1 mean is the higher (none: it abstains)."""
        self.shape = (n_learners, n_features, n_classes)
        self.var_floor = var_floor
        self.increasing = increasing and n_classes == 2
        self._stats = np.zeros((3, n_classes, n_features, n_learners))
        self.w, self.s1, self.s2 = self._stats            # views
        self._rows = np.arange(n_learners)
        self._f = np.zeros(n_learners, dtype=np.intp)
        self._var_f = np.ones(n_learners)
        self._params = np.zeros((4, n_learners))  # bias, slope, mid (two classes), weight seen
        self._refresh()

    @property
    def n_learners(self) -> int:
        return self.shape[0]

    @property
    def binary(self) -> bool:
        return self.shape[2] == 2

    @property
    def sums(self) -> np.ndarray:
        """The sums (3, C, F, L) themselves, for compiled learning loops (:mod:`..boosting.oza_kernels`); call
        :meth:`settle` after changing them."""
        return self._stats

    # -- what answers need ------------------------------------------------------------------------
    def _refresh(self) -> None:
        """Recompute what answers need (each stump's chosen feature and its parameters) after learning."""
        kernels.choose(self._stats, self.var_floor, self._f, self._var_f, self._params, self.increasing)
        self._general = None

    def settle(self) -> None:
        """Make answers reflect sums changed in place."""
        self._refresh()

    def chosen_features(self) -> np.ndarray:
        """The feature each stump currently answers with, shape (L,)."""
        return self._f.copy()

    # -- answers ----------------------------------------------------------------------------------
    def proba(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-learner class probabilities (N, L, C) and which learners could answer (N, L)."""
        if self._general is None:  # log w_c, μ_c, 1/(2σ²) of each stump's chosen feature
            w, s1 = self.w[:, self._f, self._rows], self.s1[:, self._f, self._rows]
            with np.errstate(divide="ignore"):
                self._general = (np.log(w).T, (s1 / np.maximum(w, kernels.TINY)).T, 0.5 / self._var_f)
        logw, mu, inv2var = self._general
        xm = X[:, self._f]                                                   # (N, L)
        valid = (self._params[3] > 0) & np.isfinite(xm)
        d = np.where(valid, xm, 0.0)[..., None] - mu
        p = softmax(logw - d * d * inv2var[:, None])
        return np.where(valid[..., None], p, 1.0 / self.shape[2]), valid

    def score_frame(self, X: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, BinaryScores]:
        """Two classes: P(class 1) of every row of X as Σ_l α_l p_l / Σ_l α_l over the stumps that answered (½
        where none did), and what each stump said."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        N, L = len(X), self.shape[0]
        log_odds, able, p1 = np.empty((N, L)), np.empty((N, L), dtype=np.bool_), np.empty(N)
        kernels.score_two_class(X, self._f, self._params, np.ascontiguousarray(alpha, dtype=np.float64),
                                log_odds, able, p1)
        return p1, BinaryScores(X, log_odds, able)

    def score_proba(self, X: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, BinaryScores]:
        """:meth:`score_frame` as class probabilities (N, 2): (1 − P(class 1), P(class 1)) per row, in one call.
        ``X`` must be C-contiguous float64 and ``alpha`` float64 (OzaBoost's own)."""
        N, L = len(X), self.shape[0]
        log_odds, able, proba = np.empty((N, L)), np.empty((N, L), dtype=np.bool_), np.empty((N, 2))
        kernels.score_two_class_proba(X, self._f, self._params, alpha, log_odds, able, proba)
        return proba, BinaryScores(X, log_odds, able)

    @property
    def choice(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The arrays :func:`.stump_kernels.choose` fills (each stump's feature, pooled variance, parameters), for a
        compiled loop that learns and settles in one call; call :meth:`settled` after it."""
        return self._f, self._var_f, self._params

    def settled(self) -> None:
        """The sums were changed and :attr:`choice` recomputed by compiled code: what else answers need goes."""
        self._general = None

    def answers(self, X: np.ndarray, Y: np.ndarray, scores: BinaryScores | None = None) -> np.ndarray:
        """RIGHT/WRONG/ABSTAIN of every learner on every sample as the bank is now, (S, L) int8.

        ``scores`` (two classes): :meth:`score_frame`'s of this X, if the frame was just scored."""
        Y = np.ascontiguousarray(Y, dtype=np.intp).reshape(-1)
        if self.binary:
            s = scores if scores is not None and scores.X is X else self.score_frame(X, np.zeros(self.shape[0]))[1]
            out = np.empty(s.able.shape, dtype=np.int8)
            kernels.answers_two_class(s.log_odds, s.able, Y, out)
            return out
        p, able = self.proba(X)
        right = np.argmax(p, axis=-1) == Y[:, None]
        return np.where(able, np.where(right, RIGHT, WRONG), ABSTAIN).astype(np.int8)

    def answer_one(self, learner: int, x: np.ndarray, y: int) -> int:
        """RIGHT/WRONG/ABSTAIN of one stump on one sample, as Oza's step judges it (:func:`.stump_kernels.answer`)."""
        return int(kernels.answer(self._stats, learner, np.ascontiguousarray(x, dtype=np.float64), y, self.var_floor,
                                  self.increasing))

    # -- learning ---------------------------------------------------------------------------------
    def learn(self, X: np.ndarray, Y: np.ndarray, weights: np.ndarray) -> None:
        """Learner l learns sample s (X (S, F), labels Y (S,)) with weight ``weights[s, l]`` (0 = not at all)."""
        X = np.ascontiguousarray(np.atleast_2d(X), dtype=np.float64)
        K = np.ascontiguousarray(weights, dtype=np.float64).reshape(len(X), -1)
        kernels.learn_weighted(self._stats, X, np.ascontiguousarray(Y, dtype=np.intp).reshape(-1), K)
        self._refresh()


class DecisionStump(OnlineClassifier):
    """One online weighted decision stump with the river-like API (a bank of one)."""

    def __init__(self, n_features: int, n_classes: int = 2, *, var_floor: float = 1e-4) -> None:
        super().__init__(n_features, n_classes)
        self.bank = StumpBank(1, n_features, n_classes, var_floor=var_floor)

    def learn_one(self, x: FeatureVector, y: int, w: float = 1.0) -> None:
        v = as_vector(x, self.n_features)
        self.bank.learn(v[None, :], [self._check_label(y)], np.array([[w]]))

    def predict_proba_many(self, X: np.ndarray) -> np.ndarray:
        p, _ = self.bank.proba(as_matrix(X, self.n_features))
        return p[:, 0, :]

    def verdict_one(self, x: np.ndarray, y: int) -> int:
        return self.bank.answer_one(0, as_vector(x, self.n_features), self._check_label(y))

    @property
    def feature(self) -> int:
        """The feature the stump currently splits on."""
        return int(self.bank.chosen_features()[0])
