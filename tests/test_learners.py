"""Weak learners: hand-computed answers, separable streams, unknown features."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workstation_side.identifier.learners import DecisionStump, GaussianNB, HoeffdingTree, Perceptron, StumpBank
from workstation_side.identifier.learners.stump import ABSTAIN, RIGHT, WRONG

from learner_streams import separable_stream


def test_stump_posterior_matches_hand_computation():
    s = DecisionStump(1)
    for x, y in [(0.1, 0), (0.3, 0), (0.7, 1), (0.9, 1)]:
        s.learn_one([x], y)
    # means 0.2 / 0.8, pooled variance (4 × 0.01) / 4 = 0.01, equal priors:
    # logit0 − logit1 at x = 0.4 is (0.4² − 0.2²) / (2 × 0.01) = 6
    assert s.predict_proba_one([0.4])[1] == pytest.approx(1 / (1 + math.exp(6)), rel=1e-9)
    assert s.predict_proba_one([0.5])[1] == pytest.approx(0.5)
    assert s.predict_one([0.51]) == 1 and s.predict_one([0.49]) == 0


def test_stump_picks_the_separating_feature_and_abstains_without_it():
    X, y = separable_stream(200, seed=1)
    s = DecisionStump(2)
    for x, c in zip(X[:, ::-1], y):  # the deciding feature is now feature 1
        s.learn_one(x, c)
    assert s.feature == 1
    assert s.verdict_one(np.array([0.3, 0.9]), 1) == RIGHT
    assert s.verdict_one(np.array([0.3, 0.1]), 1) == WRONG
    assert s.verdict_one(np.array([0.3, np.nan]), 1) == ABSTAIN
    assert s.predict_proba_one([0.3, np.nan]) == {0: 0.5, 1: 0.5}


def test_stump_weight_equals_repeated_samples():
    a, b = DecisionStump(2), DecisionStump(2)
    a.learn_one([0.2, 0.4], 0, w=3.0)
    for _ in range(3):
        b.learn_one([0.2, 0.4], 0)
    a.learn_one([0.9, 0.1], 1)
    b.learn_one([0.9, 0.1], 1)
    X = np.random.default_rng(0).random((20, 2))
    np.testing.assert_allclose(a.predict_proba_many(X), b.predict_proba_many(X))


@pytest.mark.parametrize("make", [DecisionStump, Perceptron, GaussianNB, HoeffdingTree])
@pytest.mark.parametrize("n_classes", [2, 3])
def test_learners_learn_a_separable_stream(make, n_classes):
    X, y = separable_stream(600, seed=3, n_classes=n_classes)
    model = make(2, n_classes)
    for x, c in zip(X[:500], y[:500]):
        model.learn_one(x, c)
    acc = np.mean(model.predict_many(X[500:]) == y[500:])
    assert acc >= 0.95, f"{make.__name__}: {acc}"
    p = model.predict_proba_many(X[500:])
    np.testing.assert_allclose(p.sum(axis=1), 1.0)


def test_hoeffding_tree_splits_when_the_bound_allows():
    X, y = separable_stream(400, seed=5, n_classes=3)
    tree = HoeffdingTree(2, 3, grace_period=20, delta=1e-3)
    for x, c in zip(X, y):
        tree.learn_one(x, c)
    assert tree.n_leaves >= 2
    assert tree.root.feature == 0


def test_gaussian_nb_statistics_and_unknown_features():
    nb = GaussianNB(2)
    for x, c, w in [([1.0, 5.0], 0, 1.0), ([3.0, np.nan], 0, 3.0), ([10.0, 0.0], 1, 1.0), ([8.0, 1.0], 1, 1.0)]:
        nb.learn_one(x, c, w)
    assert nb.mean[0, 0] == pytest.approx((1 + 9) / 4) and nb.w[0, 1] == 1.0   # NaN not learnt
    assert nb.m2[0, 0] == pytest.approx(1 * (1 - 2.5) ** 2 + 3 * (3 - 2.5) ** 2)
    assert nb.predict_one([2.0, np.nan]) == 0 and nb.predict_one([9.0, np.nan]) == 1


def test_labels_are_checked():
    with pytest.raises(ValueError):
        DecisionStump(2).learn_one([0.1, 0.2], 2)
    with pytest.raises(ValueError):
        GaussianNB(2).learn_one([0.1], 0)
