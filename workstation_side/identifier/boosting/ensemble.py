"""The weak learners of a boosting ensemble: a vectorised stump bank, or any online learners."""

from __future__ import annotations

from typing import Callable

import numpy as np

from workstation_side.identifier.learners.base import OnlineClassifier
from workstation_side.identifier.learners.stump import StumpBank

LearnerFactory = Callable[[int, int], OnlineClassifier]


class WeakEnsemble:
    """L weak learners queried together. ``base=None`` means decision stumps in one :class:`StumpBank`."""

    def __init__(self, n_models: int, n_features: int, n_classes: int, base: LearnerFactory | None = None) -> None:
        if n_models < 1:
            raise ValueError("a boosting ensemble needs at least one weak learner")
        self.n_models, self.n_classes = n_models, n_classes
        self.bank = StumpBank(n_models, n_features, n_classes) if base is None else None
        self.models = [base(n_features, n_classes) for _ in range(n_models)] if base is not None else []

    def proba(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Class probabilities of every learner (N, L, C) and which learners answered (N, L)."""
        if self.bank is not None:
            return self.bank.proba(X)
        p = np.stack([m.predict_proba_many(X) for m in self.models], axis=1)
        return p, np.ones(p.shape[:2], dtype=bool)

    def learn(self, x: np.ndarray, y: int, weights: np.ndarray) -> None:
        """Learner l learns (x, y) with weight ``weights[l]``; 0 skips it."""
        if self.bank is not None:
            self.bank.learn(x[None, :], [y], np.asarray(weights)[None, :])
            return
        for model, w in zip(self.models, weights):
            if w > 0:
                model.learn_one(x, y, float(w))


def weighted_vote(p: np.ndarray, valid: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Σ_l α_l p_l(c|x) / Σ_l α_l over the learners that answered; uniform where none did."""
    w = valid * alpha[None, :]
    den = w.sum(axis=1, keepdims=True)
    num = np.einsum("nl,nlc->nc", w, p)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0 / p.shape[-1])
