"""heeler's OzaBoost (compiled chains, stumps as one array) against a straightforward one (tests/reference_ozaboost.py):
same seeds, same streams → the same learner bookkeeping and predictions, to float tolerance."""

from __future__ import annotations

import numpy as np
import pytest

import reference_ozaboost as ref
from workstation_side.identifier.boosting import OzaBoost, poisson_from_uniform
from workstation_side.identifier.boosting import oza_kernels
from workstation_side.identifier.learners import StumpBank

TOL = dict(rtol=1e-9, atol=1e-12)


def random_stream(n: int, n_features: int, n_classes: int, seed: int, *, unknown: float = 0.1):
    """Classes that overlap (no learner is ever sure), some features unknown (NaN)."""
    rng = np.random.default_rng(seed)
    y = rng.integers(0, n_classes, n)
    X = rng.normal(size=(n, n_features)) * 0.3 + 0.4 * y[:, None] * rng.random(n_features)
    X[rng.random(X.shape) < unknown] = np.nan
    return X, y


def assert_same(ours: OzaBoost, theirs: ref.OzaBoost, X: np.ndarray) -> None:
    np.testing.assert_allclose(ours.lam_sc, theirs.lam_sc, **TOL)
    np.testing.assert_allclose(ours.lam_sw, theirs.lam_sw, **TOL)
    np.testing.assert_allclose(ours.predict_proba_many(X), [theirs.predict_proba(x) for x in X], **TOL)


@pytest.mark.parametrize("n_classes, n_models, seed", [(2, 40, 0), (2, 7, 1), (3, 12, 2)])
def test_learn_one_is_ozas_step(n_classes, n_models, seed):
    X, y = random_stream(150, 4, n_classes, seed)
    ours, theirs = OzaBoost(4, n_classes, n_models=n_models, seed=seed), ref.OzaBoost(4, n_classes, n_models, seed)
    for t, (x, c) in enumerate(zip(X, y)):
        ours.learn_one(x, int(c))
        theirs.learn_one(x.tolist(), int(c))
        if t % 50 == 49:
            assert_same(ours, theirs, X[:20])
    assert (ours.lam_sw > 0).any() and (ours.model_weights() > 0).sum() >= 2  # the stream taught something


@pytest.mark.parametrize("n_classes", [2, 3])
def test_frames_are_learnt_frame_synchronously(n_classes):
    X, y = random_stream(210, 4, n_classes, seed=5)
    ours, theirs = OzaBoost(4, n_classes, n_models=40, seed=9), ref.OzaBoost(4, n_classes, 40, 9)
    ours.learn_stream(X[:60], y[:60])                   # the identifier: an initial stream, then frames
    for x, c in zip(X[:60], y[:60]):
        theirs.learn_one(x.tolist(), int(c))
    for t in range(60, 210, 5):
        frame = np.ascontiguousarray(X[t:t + 5])
        ours.predict_proba_many(frame)                  # scored first: learn_many reuses those answers
        ours.learn_many(frame, y[t:t + 5])
        theirs.learn_frame(frame.tolist(), y[t:t + 5].tolist())
    assert_same(ours, theirs, X[:30])


def test_values_that_are_not_finite_are_unknown():
    """±inf is no measurement: learnt and answered as NaN is, so it cannot poison the stumps' sums."""
    X, y = random_stream(80, 3, 2, seed=8, unknown=0.0)
    bad = X.copy()
    bad[::3, 1], bad[1::3, 2] = np.inf, -np.inf
    nan = np.where(np.isfinite(bad), bad, np.nan)
    a, b = OzaBoost(3, 2, n_models=10, seed=2), OzaBoost(3, 2, n_models=10, seed=2)
    a.learn_stream(bad[:40], y[:40])
    b.learn_stream(nan[:40], y[:40])
    a.predict_proba_many(bad[40:])
    a.learn_many(bad[40:], y[40:])
    b.learn_many(nan[40:], y[40:])
    assert np.isfinite(a.weak.bank.sums).all()
    np.testing.assert_array_equal(a.weak.bank.sums, b.weak.bank.sums)
    np.testing.assert_array_equal(a.predict_proba_many(bad), b.predict_proba_many(nan))


def test_a_frame_not_scored_first_learns_the_same():
    X, y = random_stream(100, 3, 2, seed=6)
    scored, unscored = OzaBoost(3, 2, n_models=20, seed=4), OzaBoost(3, 2, n_models=20, seed=4)
    for t in range(0, 100, 4):
        scored.predict_proba_many(X[t:t + 4])
        scored.learn_many(X[t:t + 4], y[t:t + 4])
        unscored.learn_many(X[t:t + 4].copy(), y[t:t + 4])
    np.testing.assert_array_equal(scored.lam_sc, unscored.lam_sc)
    np.testing.assert_array_equal(scored.weak.bank.sums, unscored.weak.bank.sums)


@pytest.mark.parametrize("n_classes", [2, 3])
def test_learn_stream_is_learn_one_row_by_row(n_classes):
    X, y = random_stream(200, 4, n_classes, seed=3)
    w = np.random.default_rng(0).choice([0.0, 0.5, 1.0, 3.0], len(X))
    batch, stepped = OzaBoost(4, n_classes, n_models=40, seed=1), OzaBoost(4, n_classes, n_models=40, seed=1)
    batch.learn_stream(X, y, w)
    for x, c, wt in zip(X, y, w):
        stepped.learn_one(x, int(c), wt)
    np.testing.assert_array_equal(batch.lam_sc, stepped.lam_sc)
    np.testing.assert_array_equal(batch.lam_sw, stepped.lam_sw)
    np.testing.assert_array_equal(batch.weak.bank.sums, stepped.weak.bank.sums)
    np.testing.assert_array_equal(batch.predict_proba_many(X), stepped.predict_proba_many(X))
    assert batch.rng.random() == stepped.rng.random()   # the same uniforms were used up


def test_poisson_draws_are_the_python_ones():
    """The compiled inversion (and its transcription of CPython's normal inverse CDF above λ = 50) gives what
    plain Python gives, the reference's statistics.NormalDist included."""
    rng = np.random.default_rng(2)
    u = np.concatenate([rng.random(2000), [0.0, 1e-300, 1e-13, 1 - 1e-16, 0.36787944117144233]])
    for lam in [0.0, 1e-9, 0.3, 1.0, 2.5, 17.0, 49.9, 50.0, 50.1, 80.0, 1e4]:
        drawn = [poisson_from_uniform(v, lam) for v in u]
        assert drawn == [poisson_from_uniform.py_func(v, lam) for v in u], lam
        assert drawn == [ref.poisson(v, lam) for v in u], lam
    # k = 0 is decided without exp below (1 − λ)(1 − 4ε): uniforms at that bound and at e^−λ, and their neighbours.
    for lam in [1e-300, 1e-17, 1e-9, 1e-3, 0.3, 0.9999999999, 1.0]:
        edges = [(1.0 - lam) * (1.0 - 4.0 * 2.0 ** -52), 1.0 - lam, float(np.exp(-lam))]
        u = [x for e in edges for x in (np.nextafter(np.nextafter(e, 0.0), 0.0), np.nextafter(e, 0.0), e,
                                        np.nextafter(e, 1.0), np.nextafter(np.nextafter(e, 1.0), 1.0))]
        assert [poisson_from_uniform(v, lam) for v in u] == [ref.poisson(v, lam) for v in u], lam


def test_compiled_chains_are_the_python_ones():
    """frame_draws and sequence, run uncompiled (their Python source), give the compiled results bit for bit."""
    rng = np.random.default_rng(7)
    S, L = 6, 15
    U, lam = rng.random((S, L)), rng.choice([0.0, 1.0, 2.0], S)
    outcomes = rng.choice(np.array([-1, 0, 1], dtype=np.int8), (S, L))
    results = []
    for run in (oza_kernels.frame_draws, oza_kernels.frame_draws.py_func):
        sc, sw, ks = rng.random(L) * 0 + 0.5, np.full(L, 0.25), np.empty((S, L))
        run(U, lam, outcomes, sc, sw, ks)
        results.append((sc, sw, ks))
    for a, b in zip(*results):
        np.testing.assert_array_equal(a, b)
    X, y = random_stream(S, 3, 2, seed=1)
    results = []
    for run in (oza_kernels.sequence, oza_kernels.sequence.py_func):
        bank = StumpBank(L, 3, 2)
        sc, sw = np.zeros(L), np.zeros(L)
        run(bank.sums, sc, sw, U, lam, X, y, bank.var_floor, False)
        results.append((sc, sw, bank.sums.copy()))
    for a, b in zip(*results):
        np.testing.assert_array_equal(a, b)
