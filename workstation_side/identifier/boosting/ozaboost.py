"""OzaBoost: online AdaBoost by Poisson resampling (Oza & Russell 2001).

For each sample, with λ = 1: every weak learner m in turn learns the sample k ~ Poisson(λ)
times (passed as weight k); if it then gets the sample right, λ_m^sc += λ and
λ ← λ·(λ_m^sc + λ_m^sw) / (2 λ_m^sc), else λ_m^sw += λ and λ ← λ·(λ_m^sc + λ_m^sw) / (2 λ_m^sw).
A learner that cannot answer (its feature is unknown for this sample) leaves λ as it is.
The ensemble answers Σ_m log((1−ε_m)/ε_m)·p_m(c|x) / Σ_m log(...) with ε_m = λ^sw/(λ^sc+λ^sw),
learners with ε_m ≥ ½ or that cannot answer left out: the multi-class rule of Oza's paper with
each weak learner's class probabilities instead of a hard vote (ties among look-alikes break on
the learners' confidence, not on the order of the people).

ε_m is estimated with ``error_prior`` pseudo-counts on each side, (λ^sw + a)/(λ^sc + λ^sw + 2a):
with a = 0 (Oza's ratio, ε = 0 clipped to 1e-6) a learner that has seen one or two samples of one
class and got them right gets ε = 0 and outvotes everyone, which ruins the first samples and
grows worse with more learners (the later ones see few samples); a = 1 (the default, Laplace's
rule) lets a learner's weight grow with the evidence for it.

Three ways to learn, all seeded by one uniform per (sample, learner) drawn in sample order:

* :meth:`OzaBoost.learn_one` — Oza's step: learner m's answer is the one *after* it learnt its k
  copies, and the next learner's k depends on it;
* :meth:`OzaBoost.learn_stream` — ``learn_one`` on each row in turn, in one call (the paper's 200
  initial samples, §4.1);
* :meth:`OzaBoost.learn_many` — a frame, frame-synchronously: every learner's answer on every sample
  is the one it gave before the frame (the people of one frame are simultaneous observations; the
  answers are the ones the frame was scored with, reused when the same array was just scored). The
  chains then run sample after sample, and the stumps learn the frame's k's in one update.

With decision stumps (``base=None``) the chains run compiled over the stumps' arrays
(:mod:`.oza_kernels`, :mod:`..learners.stump_kernels`): a chain is L steps that each depend on the step
before, a few float operations each, which no array operation can do at once. Any other weak learners
(``base=``) run the same chains in Python, one learner object at a time.
"""

from __future__ import annotations

import math

import numpy as np

from workstation_side.identifier.boosting.ensemble import LearnerFactory, WeakEnsemble, weighted_vote
from workstation_side.identifier.boosting.oza_kernels import (frame_draws,
                                                              learn_scored_frame_settled, model_weights, sequence, step)
from workstation_side.identifier.boosting.poisson import poisson_from_uniform
from workstation_side.identifier.learners.base import FeatureVector, OnlineClassifier, as_matrix, as_vector
from workstation_side.identifier.learners.stump import BinaryScores

_MIN_EPSILON = 1e-6
_MAX_ODDS = (1.0 - _MIN_EPSILON) / _MIN_EPSILON


class OzaBoost(OnlineClassifier):
    """Online boosting by Poisson resampling, seeded and reproducible."""

    def __init__(self, n_features: int, n_classes: int = 2, *, n_models: int = 40, base: LearnerFactory | None = None,
                 seed: int | None = 0, error_prior: float = 1.0, increasing: bool = False) -> None:
        """``increasing``: the features are similarities to class 1 (the stumps' :class:`StumpBank` option)."""
        super().__init__(n_features, n_classes)
        self.weak = WeakEnsemble(n_models, n_features, n_classes, base, increasing=increasing)
        self.rng = np.random.default_rng(seed)
        self.lam_sc = np.zeros(n_models)
        self.lam_sw = np.zeros(n_models)
        self.error_prior = error_prior
        self._alpha: np.ndarray | None = None
        self._scores: BinaryScores | None = None   # the last frame scored, for learn_many on the same array

    @property
    def n_models(self) -> int:
        return self.weak.n_models

    # -- learning -----------------------------------------------------------------------------------
    def learn_one(self, x: FeatureVector, y: int, w: float = 1.0) -> None:
        """Oza's step: learner m's answer is taken after it learnt its k copies."""
        v, c = as_vector(x, self.n_features), self._check_label(y)
        lam = _weight(w)
        u = self.rng.random(self.n_models)
        if lam == 0.0:
            return
        self._learnt()
        if self.weak.bank is None:
            self._learn_generic(u.tolist(), v, c, lam)
            return
        self._sequence(v[None, :], np.array([c], dtype=np.intp), np.array([lam]), u[None, :])

    def learn_stream(self, X: np.ndarray, Y: np.ndarray, weights: np.ndarray | None = None) -> None:
        """:meth:`learn_one` on each row of X in turn, in one call: the same result bit for bit."""
        X, Y, lam = self._batch(X, Y, weights)
        U = self.rng.random((len(X), self.n_models))
        if not len(X):
            return
        self._learnt()
        if self.weak.bank is None:
            for s in np.flatnonzero(lam > 0).tolist():
                self._learn_generic(U[s].tolist(), X[s], int(Y[s]), float(lam[s]))
            return
        self._sequence(X, Y, lam, U)

    def _sequence(self, X: np.ndarray, Y: np.ndarray, lam: np.ndarray, U: np.ndarray) -> None:
        bank = self.weak.bank
        sequence(bank.sums, self.lam_sc, self.lam_sw, U, lam, np.ascontiguousarray(X), Y, bank.var_floor,
                 bank.increasing)
        bank.settle()

    def learn_many(self, X: np.ndarray, Y: np.ndarray, weights: np.ndarray | None = None) -> None:
        """Learn the samples of one frame together (the identifier's per-frame update), frame-synchronously.

        Every learner's answer on every sample is the one it gave before the frame — if this very array
        was just scored by :meth:`predict_proba_many`, those answers are reused. Each sample's chain over
        the learners (Poisson draws from the frame's uniforms, λ^sc/λ^sw bookkeeping) then runs in turn,
        and all the k's are learnt in one update.
        """
        scores = self._scores
        if weights is None and scores is not None and scores.X is X:  # the array just scored: checked then
            Y, lam = self._labels(Y, len(X)), _ones(len(X))
        else:
            X, Y, lam = self._batch(X, Y, weights)
        U = self.rng.random((len(X), self.n_models))
        if not len(X):
            return
        bank = self.weak.bank
        self._scores = None
        if bank is not None and bank.binary and scores is not None and scores.X is X:
            # The frame just scored: its answers, chains and learning, the bank settling and the learners' new
            # votes in one compiled call.
            alpha = np.empty(self.n_models)
            learn_scored_frame_settled(bank.sums, self.lam_sc, self.lam_sw, U, lam, scores.log_odds, scores.able, X,
                                       Y, bank.var_floor, bank.increasing, *bank.choice, float(self.error_prior),
                                       _MAX_ODDS, alpha)
            bank.settled()
            self._alpha = alpha
            return
        if bank is not None:
            table = bank.answers(X, Y, scores)
        else:
            table = np.array([[m.verdict_one(X[s], int(Y[s])) for m in self.weak.models] for s in range(len(X))],
                             dtype=np.int8)
        ks = self._draws(U, lam, table)
        self._learnt()
        if bank is not None:
            bank.learn(X, Y, ks)
            return
        for s in range(len(X)):
            for model, k in zip(self.weak.models, ks[s].tolist()):
                if k:
                    model.learn_one(X[s], int(Y[s]), k)

    def _batch(self, X: np.ndarray, Y: np.ndarray, weights: np.ndarray | None) -> tuple[np.ndarray, ...]:
        """X (S, F), labels (S,) checked, sample weights (S,) checked."""
        X = as_matrix(X, self.n_features)
        Y = self._labels(Y, len(X))
        if weights is None:
            return X, Y, _ones(len(X))
        lam = np.asarray(weights, dtype=np.float64).reshape(-1)
        if len(lam) != len(X) or not (np.isfinite(lam).all() and (lam >= 0).all()):
            raise ValueError("sample weights must be one finite, non-negative number per sample")
        return X, Y, lam

    def _labels(self, Y: np.ndarray, n: int) -> np.ndarray:
        """The labels of n samples as an (n,) intp array, checked."""
        Y = np.asarray(Y, dtype=np.intp).reshape(-1)
        labels = Y.tolist()
        if len(Y) != n:
            raise ValueError(f"{n} samples but {len(Y)} labels")
        if labels and not (0 <= min(labels) and max(labels) < self.n_classes):
            raise ValueError(f"labels must be in 0..{self.n_classes - 1}, got {sorted(set(labels))}")
        return Y

    def _draws(self, U: np.ndarray, lam: np.ndarray, outcomes: np.ndarray) -> np.ndarray:
        """Each learner's k for each sample (S, L) when every outcome (S, L) is known beforehand (the frame-
        synchronous update), λ^sc and λ^sw updated as the chains run (:func:`.oza_kernels.frame_draws`)."""
        ks = np.empty(U.shape)
        frame_draws(U, lam, outcomes, self.lam_sc, self.lam_sw, ks)
        return ks

    def _learn_generic(self, u: list[float], v: np.ndarray, c: int, lam: float) -> None:
        def outcome(m: int, k: int) -> int:
            model = self.weak.models[m]
            if k:
                model.learn_one(v, c, float(k))
            return model.verdict_one(v, c)
        self._chain(u, lam, outcome)

    def _chain(self, u: list[float], lam: float, outcome) -> list[int]:
        """Oza's pass over the learners for one sample (``outcome(m, k)``: learner m learns k copies and answers);
        returns each learner's Poisson k. The bookkeeping is the compiled chains' (:func:`.oza_kernels.step`)."""
        ks = [0] * self.n_models
        for m in range(self.n_models):
            ks[m] = k = poisson_from_uniform(u[m], lam)
            lam = step(m, outcome(m, k), lam, self.lam_sc, self.lam_sw)
        return ks

    def _learnt(self) -> None:
        """What was computed from the learners no longer holds."""
        self._alpha = None
        self._scores = None

    # -- answers ------------------------------------------------------------------------------------
    def model_weights(self) -> np.ndarray:
        """log((1 − ε_m)/ε_m) per learner, 0 for learners with ε_m ≥ ½ or no history."""
        if self._alpha is None:
            self._alpha = self._model_weights()
        return self._alpha

    def _model_weights(self) -> np.ndarray:
        out = np.empty(self.n_models)
        model_weights(self.lam_sc, self.lam_sw, float(self.error_prior), _MAX_ODDS, out)
        return out

    def predict_proba_many(self, X: np.ndarray) -> np.ndarray:
        X = as_matrix(X, self.n_features)
        bank = self.weak.bank
        if bank is not None and bank.binary:
            X = np.ascontiguousarray(X)
            out, self._scores = bank.score_proba(X, self.model_weights())  # learn_many on this X reuses the answers
            return out
        p, valid = self.weak.proba(X)
        return weighted_vote(p, valid, self.model_weights())

    def __repr__(self) -> str:
        kind = "stumps" if self.weak.bank is not None else type(self.weak.models[0]).__name__
        return f"OzaBoost({self.n_models} {kind}, {self.n_features} features, {self.n_classes} classes)"


def _ones(n: int) -> np.ndarray:
    """n ones, the unit sample weights (``np.ones`` is Python around an empty array and a copy: a µs)."""
    out = np.empty(n)
    out.fill(1.0)
    return out


def _weight(w: float) -> float:
    """A sample weight as λ: finite and non-negative, or refused."""
    lam = float(w)
    if not (math.isfinite(lam) and lam >= 0.0):
        raise ValueError(f"a sample weight must be finite and non-negative, not {w!r}")
    return lam
