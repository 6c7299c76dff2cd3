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
  copies, and the next learner's k depends on it. With stumps :meth:`StumpBank.lookahead` gives
  every learner's answer for k ≤ ``lookahead`` in one vectorised call, so the chain over the
  learners is a handful of float operations per learner.
* :meth:`OzaBoost.learn_stream` — exactly ``learn_one`` on each row in turn, bit for bit, computed
  learner by learner instead of sample by sample: learner m's λ for every sample is known once
  learner m − 1 is done, so its Poisson draws are one array, its answers after each sample one
  cumulative sum (:meth:`StumpBank.stream`) and its λ bookkeeping another. L vectorised steps
  instead of S × L small ones: the paper's 200 initial samples in one batch.
* :meth:`OzaBoost.learn_many` — a frame, frame-synchronously: every learner's answer on every sample
  is the one it gave before the frame (the people of one frame are simultaneous observations; the
  answers are the ones the frame was scored with). The λ chain runs sample after sample over plain
  floats, the Poisson draws of the whole frame are one array, and the stumps learn them in one update.
"""

from __future__ import annotations

import math

import numpy as np

from workstation_side.identifier.boosting.ensemble import LearnerFactory, WeakEnsemble, weighted_vote
from workstation_side.identifier.boosting.poisson import NORMAL_ABOVE, poisson_from_uniform, poisson_from_uniforms
from workstation_side.identifier.learners.base import FeatureVector, OnlineClassifier, as_matrix, as_vector
from workstation_side.identifier.learners.stump import RIGHT, WRONG, BinaryScores

_MIN_EPSILON = 1e-6
_MAX_ODDS = (1.0 - _MIN_EPSILON) / _MIN_EPSILON


class OzaBoost(OnlineClassifier):
    """Online boosting by Poisson resampling, seeded and reproducible."""

    def __init__(self, n_features: int, n_classes: int = 2, *, n_models: int = 40, base: LearnerFactory | None = None,
                 seed: int | None = 0, lookahead: int = 4, error_prior: float = 1.0) -> None:
        super().__init__(n_features, n_classes)
        self.weak = WeakEnsemble(n_models, n_features, n_classes, base)
        self.rng = np.random.default_rng(seed)
        self.lam_sc = np.zeros(n_models)
        self.lam_sw = np.zeros(n_models)
        self._ks = np.arange(lookahead + 1, dtype=np.float64)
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
        u = self.rng.random(self.n_models).tolist()
        if lam == 0.0:
            return
        self._learnt()
        bank = self.weak.bank
        if bank is None:
            def outcome(m: int, k: int) -> int:
                model = self.weak.models[m]
                if k:
                    model.learn_one(v, c, float(k))
                return model.verdict_one(v, c)
            self._chain(u, lam, outcome)
            return
        one = bank.samples(v, [c])
        row = bank.lookahead(one, self._ks).tolist()
        kmax = len(self._ks) - 1

        def looked_up(m: int, k: int) -> int:
            if k <= kmax:
                return row[m][k]
            return int(bank.lookahead(one, np.array([k]), np.array([m]))[0, 0])

        ks = self._chain(u, lam, looked_up)
        bank.learn(one, np.asarray(ks, dtype=np.float64)[None, :])

    def learn_stream(self, X: np.ndarray, Y: np.ndarray, weights: np.ndarray | None = None) -> None:
        """:meth:`learn_one` on each row of X in turn — the same result bit for bit, in L vectorised steps."""
        X, Y, lam = self._batch(X, Y, weights)
        U = self.rng.random((len(X), self.n_models))
        use = lam > 0
        if not use.all():
            X, Y, lam, U = X[use], Y[use], lam[use], U[use]
        if not len(X):
            return
        self._learnt()
        bank = self.weak.bank
        if bank is None:
            for s in range(len(X)):  # the generic learners have no stream path: Oza's steps one by one
                self._learn_generic(U[s].tolist(), X[s], int(Y[s]), float(lam[s]))
            return
        samples = bank.samples(X, Y)
        zero = np.zeros(1)
        with np.errstate(divide="ignore", invalid="ignore"):
            for m in range(self.n_models):
                outcome = bank.stream(m, samples, poisson_from_uniforms(U[:, m], lam))
                right, wrong = outcome == RIGHT, outcome == WRONG
                # λsc and λsw after each sample, accumulated in sample order as learn_one adds them
                sc = np.cumsum(np.concatenate([self.lam_sc[m:m + 1], np.where(right, lam, zero)]))[1:]
                sw = np.cumsum(np.concatenate([self.lam_sw[m:m + 1], np.where(wrong, lam, zero)]))[1:]
                lam = np.where(right, lam * ((sc + sw) / (2.0 * sc)), np.where(wrong, lam * ((sc + sw) / (2.0 * sw)), lam))
                self.lam_sc[m], self.lam_sw[m] = sc[-1], sw[-1]
        bank.settle()

    def learn_many(self, X: np.ndarray, Y: np.ndarray, weights: np.ndarray | None = None) -> None:
        """Learn the samples of one frame together (the identifier's per-frame update), frame-synchronously.

        Every learner's answer on every sample is the one it gave before the frame — if this very array
        was just scored by :meth:`predict_proba_many`, those answers are reused. Each sample's chain over
        the learners (Poisson draws from the frame's uniforms, λ^sc/λ^sw bookkeeping) then runs in turn
        over plain floats, and all the k's are learnt in one update.
        """
        X, Y, lam = self._batch(X, Y, weights)
        U = self.rng.random((len(X), self.n_models))
        if not len(X):
            return
        bank = self.weak.bank
        scores, self._scores = self._scores, None
        if bank is not None:
            table = bank.answers(X, Y, scores).tolist()
        else:
            table = [[m.verdict_one(X[s], int(Y[s])) for m in self.weak.models] for s in range(len(X))]
        ks = self._draws(U, lam.tolist(), table)
        self._learnt()
        if bank is not None:
            bank.learn(bank.samples(X, Y), ks)
            return
        for s in range(len(X)):
            for model, k in zip(self.weak.models, ks[s].tolist()):
                if k:
                    model.learn_one(X[s], int(Y[s]), k)

    def _batch(self, X: np.ndarray, Y: np.ndarray, weights: np.ndarray | None) -> tuple[np.ndarray, ...]:
        """X (S, F), labels (S,) checked, sample weights (S,) checked."""
        X = as_matrix(X, self.n_features)
        Y = np.asarray(Y, dtype=np.intp).reshape(-1)
        labels = Y.tolist()
        if len(Y) != len(X):
            raise ValueError(f"{len(X)} samples but {len(Y)} labels")
        if labels and not (0 <= min(labels) and max(labels) < self.n_classes):
            raise ValueError(f"labels must be in 0..{self.n_classes - 1}, got {sorted(set(labels))}")
        if weights is None:
            return X, Y, np.ones(len(X))
        lam = np.asarray(weights, dtype=np.float64).reshape(-1)
        if len(lam) != len(X) or not (np.isfinite(lam).all() and (lam >= 0).all()):
            raise ValueError("sample weights must be one finite, non-negative number per sample")
        return X, Y, lam

    def _draws(self, U: np.ndarray, lams: list[float], outcomes: list[list[int]]) -> np.ndarray:
        """Each learner's k for each sample (S, L) when every outcome is known beforehand (the frame-synchronous
        update): the chains run sample after sample, updating λ^sc and λ^sw.

        The same arithmetic as :meth:`_chain` with :func:`poisson_from_uniform`, over plain floats. Most draws
        are 0 (λ shrinks along a chain of learners that get the sample right): u ≤ e^−λ, which holds for sure
        while λ is below −ln u by more than rounding can move either — those skip the inversion.
        """
        S, L = U.shape
        ks = np.zeros((S, L))
        with np.errstate(divide="ignore"):
            sure_zero = (-np.log(U) * (1.0 - 1e-12) - 1e-12).tolist()
        uniforms = U.tolist()
        sc, sw = self.lam_sc.tolist(), self.lam_sw.tolist()
        exp = math.exp
        for s, (lam, row) in enumerate(zip(lams, outcomes)):
            if lam <= 0.0:
                continue
            below, u = sure_zero[s], uniforms[s]
            for m, r in enumerate(row):
                if lam > below[m]:
                    if lam > NORMAL_ABOVE:
                        ks[s, m] = poisson_from_uniform(u[m], lam)
                    else:
                        p = exp(-lam)
                        cdf, k, um = p, 0, u[m]
                        while um > cdf and k < 1000:
                            k += 1
                            p *= lam / k
                            cdf += p
                        if k:
                            ks[s, m] = k
                if r == RIGHT:
                    a = sc[m] + lam
                    sc[m] = a
                    lam *= (a + sw[m]) / (2.0 * a)
                elif r == WRONG:
                    b = sw[m] + lam
                    sw[m] = b
                    lam *= (sc[m] + b) / (2.0 * b)
        self.lam_sc[:], self.lam_sw[:] = sc, sw
        return ks

    def _learn_generic(self, u: list[float], v: np.ndarray, c: int, lam: float) -> None:
        def outcome(m: int, k: int) -> int:
            model = self.weak.models[m]
            if k:
                model.learn_one(v, c, float(k))
            return model.verdict_one(v, c)
        self._chain(u, lam, outcome)

    def _chain(self, u: list[float], lam: float, outcome) -> list[int]:
        """Oza's pass over the learners for one sample; returns each learner's Poisson k."""
        sc, sw = self.lam_sc.tolist(), self.lam_sw.tolist()
        ks = [0] * self.n_models
        for m in range(self.n_models):
            k = poisson_from_uniform(u[m], lam)
            ks[m] = k
            r = outcome(m, k)
            if r == RIGHT:
                sc[m] += lam
                lam *= (sc[m] + sw[m]) / (2.0 * sc[m])
            elif r == WRONG:
                sw[m] += lam
                lam *= (sc[m] + sw[m]) / (2.0 * sw[m])
        self.lam_sc[:], self.lam_sw[:] = sc, sw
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
        # (1 − ε)/ε = (λsc + a)/(λsw + a); ε < ½ exactly where λsc > λsw; ε ≥ 1e-6 caps the ratio
        a = self.error_prior
        with np.errstate(divide="ignore", invalid="ignore"):
            odds = (self.lam_sc + a) / (self.lam_sw + a)
        return np.where(self.lam_sc > self.lam_sw, np.log(np.minimum(odds, _MAX_ODDS)), 0.0)

    def predict_proba_many(self, X: np.ndarray) -> np.ndarray:
        X = as_matrix(X, self.n_features)
        bank = self.weak.bank
        if bank is not None and bank.binary:
            self._scores = scores = bank.binary_scores(X)  # learn_many on the same array reuses the answers
            p1 = bank.binary_vote(scores, self.model_weights())
            out = np.empty((len(X), 2))
            out[:, 1] = p1
            np.subtract(1.0, p1, out=out[:, 0])
            return out
        p, valid = self.weak.proba(X)
        return weighted_vote(p, valid, self.model_weights())

    def __repr__(self) -> str:
        kind = "stumps" if self.weak.bank is not None else type(self.weak.models[0]).__name__
        return f"OzaBoost({self.n_models} {kind}, {self.n_features} features, {self.n_classes} classes)"


def _weight(w: float) -> float:
    """A sample weight as λ: finite and non-negative, or refused."""
    lam = float(w)
    if not (math.isfinite(lam) and lam >= 0.0):
        raise ValueError(f"a sample weight must be finite and non-negative, not {w!r}")
    return lam
