"""Online boosting: a hand-traced OzaBoost, fast path = generic path, the other boosters, iris smoke."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workstation_side.identifier.boosting import (OneVsRest, OnlineGradientBoost, OnlineSmoothBoost, OzaBoost,
                                                  poisson_from_uniform, project_to_simplex)
from workstation_side.identifier.learners import DecisionStump

from learner_streams import separable_stream


def test_poisson_inversion():
    # P(K ≤ 0) = e^-1 = 0.368, P(K ≤ 1) = 0.736, P(K ≤ 2) = 0.920, P(K ≤ 3) = 0.981 for λ = 1
    assert [poisson_from_uniform(u, 1.0) for u in (0.3, 0.5, 0.9, 0.95, 0.99)] == [0, 1, 2, 3, 4]
    assert poisson_from_uniform(0.6, 0.5) == 0 and poisson_from_uniform(0.61, 0.5) == 1   # e^-0.5 = 0.6065
    assert poisson_from_uniform(0.6, 0.0) == 0
    assert abs(poisson_from_uniform(0.5, 400.0) - 400) <= 1


def test_ozaboost_matches_a_hand_traced_update():
    # The uniforms seed 3 gives, one row per sample (two learners):
    u = np.random.default_rng(3).random((3, 2))
    np.testing.assert_allclose(u, [[0.0856, 0.2368], [0.8013, 0.5822], [0.0941, 0.4331]], atol=1e-4)
    m = OzaBoost(1, 2, n_models=2, seed=3, error_prior=0.0)   # Oza's own ε = λsw / (λsc + λsw)
    # sample 1 (0.1, y=0), λ=1: k0 = 0 (0.0856 ≤ e^-1), k1 = 0: neither learner has data, both abstain
    m.learn_one([0.1], 0)
    assert m.lam_sc.tolist() == [0, 0] and m.lam_sw.tolist() == [0, 0]
    # sample 2 (0.9, y=1), λ=1: k0 = 2 (0.736 < 0.8013 ≤ 0.920): learner 0 knows only class 1, right:
    # λ0_sc = 1, λ ← 1·1/(2·1) = 0.5; learner 1: k1 = 0 (0.5822 ≤ e^-0.5 = 0.6065), abstains
    m.learn_one([0.9], 1)
    assert m.lam_sc.tolist() == [1, 0] and m.lam_sw.tolist() == [0, 0]
    assert m.weak.bank.w[:, 0, :].T.tolist() == [[0, 2], [0, 0]]   # (learner, class) of feature 0
    # sample 3 (0.3, y=0), λ=1: k0 = 0, learner 0 says 1, wrong: λ0_sw = 1, λ ← 1·2/(2·1) = 1;
    # learner 1: k1 = 1 (0.368 < 0.4331 ≤ 0.736), learns (0.3, 0), right: λ1_sc = 1
    m.learn_one([0.3], 0)
    assert m.lam_sc.tolist() == [1, 1] and m.lam_sw.tolist() == [1, 0]
    # ε0 = 1/2 → weight 0; ε1 = 0 → log((1 − 1e-6)/1e-6); only learner 1 (class 0 only) votes
    np.testing.assert_allclose(m.model_weights(), [0.0, math.log((1 - 1e-6) / 1e-6)])
    assert m.predict_proba_one([0.6]) == {0: 1.0, 1: 0.0}
    # with one pseudo-count each side: ε0 = (1 + 1)/(2 + 2) = ½ → 0, ε1 = (0 + 1)/(1 + 2) = ⅓ → log 2
    m.error_prior, m._alpha = 1.0, None
    np.testing.assert_allclose(m.model_weights(), [0.0, math.log(2.0)])


@pytest.mark.parametrize("frame_mode", [False, True])
def test_stump_bank_fast_path_equals_generic_learners(frame_mode):
    rng = np.random.default_rng(7)
    X = rng.random((80, 3))
    y = (X[:, 0] + 0.3 * X[:, 1] > 0.7).astype(int)
    fast = OzaBoost(3, 2, n_models=12, seed=11)
    slow = OzaBoost(3, 2, n_models=12, seed=11, base=DecisionStump)
    for t in range(0, 80, 4):
        if frame_mode:
            fast.learn_many(X[t:t + 4], y[t:t + 4])
            slow.learn_many(X[t:t + 4], y[t:t + 4])
        else:
            for s in range(t, t + 4):
                fast.learn_one(X[s], y[s])
                slow.learn_one(X[s], y[s])
    np.testing.assert_allclose(fast.lam_sc, slow.lam_sc)
    np.testing.assert_allclose(fast.predict_proba_many(X), slow.predict_proba_many(X), atol=1e-12)


def test_ozaboost_is_seeded():
    X, y = separable_stream(100, seed=1)
    runs = []
    for seed in (5, 5, 6):
        m = OzaBoost(2, 2, n_models=10, seed=seed)
        for x, c in zip(X, y):
            m.learn_one(x, c)
        runs.append(m.lam_sc.copy())
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


@pytest.mark.parametrize("make", [
    lambda: OzaBoost(2, 2, n_models=20),
    lambda: OnlineGradientBoost(2, 2, n_models=10),
    lambda: OnlineGradientBoost(2, 2, n_models=5, selector_size=3),
    lambda: OnlineSmoothBoost(2, 2, n_models=20),
    lambda: OnlineSmoothBoost(2, 2, n_models=20, combiner="ocp"),
    lambda: OnlineSmoothBoost(2, 2, n_models=20, combiner="exp"),
    lambda: OneVsRest(2, 2, lambda: OnlineSmoothBoost(2, 2, n_models=10)),
], ids=["oza", "ogb", "ogb-selectors", "osb", "osb-ocp", "osb-exp", "ovr"])
def test_boosters_learn_a_separable_stream(make):
    X, y = separable_stream(400, seed=2)
    model = make()
    for x, c in zip(X[:300], y[:300]):
        model.learn_one(x, c)
    assert np.mean(model.predict_many(X[300:]) == y[300:]) >= 0.95


def test_simplex_projection():
    np.testing.assert_allclose(project_to_simplex(np.array([0.5, 0.5, 0.5])), [1 / 3] * 3)
    np.testing.assert_allclose(project_to_simplex(np.array([2.0, 0.0])), [1.0, 0.0])
    np.testing.assert_allclose(project_to_simplex(np.array([0.6, 0.2])), [0.7, 0.3])


def test_iris_bench_smoke(tmp_path):
    """``python bench/boosting.py --quick`` runs and writes the figures the issue asks for (not their values: timings
    are the bench's business)."""
    pytest.importorskip("sklearn")
    pytest.importorskip("river")
    import json
    import subprocess
    import sys

    from conftest import REPO

    out = tmp_path / "b.json"
    run = subprocess.run([sys.executable, "bench/boosting.py", "--quick", "--json", str(out)], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    data = json.loads(out.read_text())
    assert data["dataset"]["tests"] == 105 * 45 == 4725
    assert set(data["boosting_vs_learners"]) == {"OzaBoost", "OGB", "OSB", "OSB.OCP", "OSB.EXP"}
    assert data["ozaboost"]["f1"] >= 0.95 and data["ozaboost"]["precision"] >= 0.95
    speed = data["speed"]
    assert speed["people"] == 5 and speed["learners"] == 40
    assert speed["ratio"] == pytest.approx(speed["river_us_per_frame"] / speed["heeler_us_per_frame"])
    fixed = data["boosting_fixed"]
    assert data["river_adaboost"]["learners"] == fixed["learners"] == data["ozaboost"]["learners"] == 40
    assert data["river_adaboost"]["mean_accuracy"] <= fixed["results"]["OzaBoost"]["mean_accuracy"]
    assert "OzaBoost (40 stumps)" in run.stdout
    from bench.boosting import FIGURES
    assert set(data["figures"]) == set(FIGURES)


def test_learning_a_frame_just_scored_in_one_call_is_the_step_by_step_update():
    """learn_many on the array predict_proba_many just scored (one compiled call) gives what the separate
    answers, chains and learning give (the path of a frame not just scored), bit for bit."""
    rng = np.random.default_rng(1)
    fused, steps = OzaBoost(4, 2, n_models=40, seed=3), OzaBoost(4, 2, n_models=40, seed=3)
    for _ in range(200):
        X = rng.random((int(rng.integers(1, 8)), 4))
        X[rng.random(X.shape) < 0.1] = np.nan
        Y = (rng.random(len(X)) < 0.3).astype(int)
        assert np.array_equal(fused.predict_proba_many(X), steps.predict_proba_many(X))
        fused.learn_many(X, Y)
        steps.learn_many(X.copy(), Y)  # another array: answered afresh, then chained and learnt step by step
    assert np.array_equal(fused.lam_sc, steps.lam_sc) and np.array_equal(fused.lam_sw, steps.lam_sw)
    assert np.array_equal(fused.weak.bank.sums, steps.weak.bank.sums)
