"""A straightforward OzaBoost over online decision stumps, written from the algorithm and nothing else:
one object per stump, plain Python floats, one sample and one learner at a time. The tests hold
heeler's compiled and vectorised OzaBoost (workstation_side/identifier/boosting) to it.

It draws the same uniforms as heeler's (one per sample and learner, from numpy's default_rng(seed) in
sample order) so that same seeds give the same Poisson draws, and otherwise shares no code with it.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

VAR_FLOOR = 1e-4
MIN_EPSILON = 1e-6


def poisson(u: float, lam: float) -> int:
    """The smallest k with P(K ≤ k) ≥ u for K ~ Poisson(lam); the normal approximation above lam = 50."""
    if lam <= 0.0:
        return 0
    if lam > 50.0:
        return max(0, round(lam + math.sqrt(lam) * NormalDist().inv_cdf(min(max(u, 1e-12), 1 - 1e-12))))
    term = math.exp(-lam)
    cdf, k = term, 0
    while u > cdf and k < 1000:
        k += 1
        term *= lam / k
        cdf += term
    return k


class Stump:
    """Per feature and class: Σ weight, Σ w·x, Σ w·x² of the values seen. Answers with the feature of largest
    Fisher ratio, by Gaussian class posteriors with a pooled variance."""

    def __init__(self, n_features: int, n_classes: int) -> None:
        self.n_classes = n_classes
        self.sums = [[[0.0, 0.0, 0.0] for _ in range(n_classes)] for _ in range(n_features)]

    def learn(self, x, c: int, k: float) -> None:
        for f, v in enumerate(x):
            if math.isfinite(v):
                s = self.sums[f][c]
                s[0] += k
                s[1] += k * v
                s[2] += k * v * v

    def _feature(self) -> tuple[int, float, float]:
        """(feature, pooled variance, total weight) of the largest Fisher ratio; the first on ties."""
        best = None
        for f, classes in enumerate(self.sums):
            total = sum(w for w, _, _ in classes)
            if total > 0:
                means = [s1 / w if w > 0 else 0.0 for w, s1, _ in classes]
                grand = sum(s1 for _, s1, _ in classes) / total
                within = sum(s2 - s1 * mu for (_, s1, s2), mu in zip(classes, means)) / total
                var = max(within, VAR_FLOOR)
                between = sum(w * (mu - grand) ** 2 for (w, _, _), mu in zip(classes, means)) / total
                ratio = between / var
            else:
                var, ratio = 1.0, -1.0
            if best is None or ratio > best[0]:
                best = (ratio, f, var, total)
        return best[1], best[2], best[3]

    def logits(self, x) -> list[float] | None:
        """log w_c − (x − μ_c)²/(2σ²) at the stump's feature; None when it cannot answer."""
        f, var, total = self._feature()
        if total <= 0 or not math.isfinite(x[f]):
            return None
        return [(math.log(w) if w > 0 else -math.inf) - (x[f] - (s1 / w if w > 0 else 0.0)) ** 2 / (2 * var)
                for w, s1, _ in self.sums[f]]

    def answer(self, x) -> int | None:
        z = self.logits(x)
        return None if z is None else max(range(self.n_classes), key=lambda c: (z[c], -c))

    def proba(self, x) -> list[float] | None:
        z = self.logits(x)
        if z is None:
            return None
        top = max(z)
        e = [math.exp(v - top) for v in z]
        return [v / sum(e) for v in e]


class OzaBoost:
    """Oza & Russell's online boosting by Poisson resampling, with heeler's error prior and soft vote."""

    def __init__(self, n_features: int, n_classes: int, n_models: int, seed: int, error_prior: float = 1.0) -> None:
        self.n_classes, self.prior = n_classes, error_prior
        self.stumps = [Stump(n_features, n_classes) for _ in range(n_models)]
        self.rng = np.random.default_rng(seed)
        self.lam_sc = [0.0] * n_models
        self.lam_sw = [0.0] * n_models

    def _account(self, m: int, right: bool | None, lam: float) -> float:
        """λ^sc/λ^sw of learner m after its outcome (None: it could not answer), and the next learner's λ."""
        if right is None:
            return lam
        if right:
            self.lam_sc[m] += lam
            return lam * (self.lam_sc[m] + self.lam_sw[m]) / (2 * self.lam_sc[m])
        self.lam_sw[m] += lam
        return lam * (self.lam_sc[m] + self.lam_sw[m]) / (2 * self.lam_sw[m])

    def learn_one(self, x, y: int, w: float = 1.0) -> None:
        """Learner m learns k ~ Poisson(λ) copies, then its answer on the sample sets the next learner's λ."""
        u = self.rng.random(len(self.stumps)).tolist()
        lam = w
        if lam <= 0:
            return
        for m, stump in enumerate(self.stumps):
            k = poisson(u[m], lam)
            if k:
                stump.learn(x, y, k)
            guess = stump.answer(x)
            lam = self._account(m, None if guess is None else guess == y, lam)

    def learn_frame(self, X, Y) -> None:
        """Frame-synchronous: every learner's answers are those before the frame; chains run sample after sample;
        the k copies are learnt after all chains."""
        u = self.rng.random((len(X), len(self.stumps))).tolist()
        before = [[stump.answer(x) for stump in self.stumps] for x in X]
        ks = []
        for s, (x, y) in enumerate(zip(X, Y)):
            lam, row = 1.0, []
            for m in range(len(self.stumps)):
                row.append(poisson(u[s][m], lam))
                guess = before[s][m]
                lam = self._account(m, None if guess is None else guess == y, lam)
            ks.append(row)
        for (x, y), row in zip(zip(X, Y), ks):
            for stump, k in zip(self.stumps, row):
                if k:
                    stump.learn(x, y, k)

    def weights(self) -> list[float]:
        """log((1 − ε)/ε), ε = (λsw + a)/(λsc + λsw + 2a) at least 1e-6; 0 for ε ≥ ½ or no history."""
        out = []
        for sc, sw in zip(self.lam_sc, self.lam_sw):
            total = sc + sw + 2 * self.prior
            eps = (sw + self.prior) / total if sc + sw > 0 else 1.0
            out.append(math.log((1 - max(eps, MIN_EPSILON)) / max(eps, MIN_EPSILON)) if eps < 0.5 else 0.0)
        return out

    def predict_proba(self, x) -> list[float]:
        """Σ_m α_m p_m / Σ_m α_m over the learners that can answer; uniform when none can."""
        num, den = [0.0] * self.n_classes, 0.0
        for a, stump in zip(self.weights(), self.stumps):
            p = stump.proba(x)
            if p is not None and a > 0:
                num = [n + a * q for n, q in zip(num, p)]
                den += a
        return [n / den for n in num] if den > 0 else [1.0 / self.n_classes] * self.n_classes
