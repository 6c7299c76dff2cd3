"""The batched filter steps (one pass over every track) are each filter's own textbook Kalman step."""

from __future__ import annotations

import numpy as np

from workstation_side.tracking.floor_kalman import FloorKalman, _transition
from workstation_side.tracking.kalman import BoxKalman, KalmanNoise

NOISE = KalmanNoise(0.05, 0.00625, 0.15)


def textbook(x, p, f, q, h, r, z):
    """Predict with (f, q), then update with measurement z of h·x, noise r."""
    x, p = f @ x, f @ p @ f.T + q
    s = h @ p @ h.T + r
    k = p @ h.T @ np.linalg.inv(s)
    return x + k @ (z - h @ x), (np.eye(len(x)) - k @ h) @ p


def test_boxes_predicted_and_updated_together_are_each_ones_own_filter() -> None:
    rng = np.random.default_rng(3)
    boxes = rng.uniform(0, 300, (4, 2))
    boxes = np.concatenate([boxes, boxes + rng.uniform(20, 200, (4, 2))], axis=1)
    filters = [BoxKalman(b, NOISE) for b in boxes]
    for f in filters:                      # some history, so that velocities and covariances differ
        f.update(f.box + rng.normal(0, 3, 4))
    before = [(f.x.copy(), f.P.copy()) for f in filters]
    seen = boxes + rng.normal(0, 4, boxes.shape)
    predicted = BoxKalman.predict_all(filters)
    BoxKalman.update_all(filters, seen)
    fm = np.eye(8)
    fm[:4, 4:] = np.eye(4)
    h = np.eye(4, 8)
    for k, (x, p) in enumerate(before):
        w, hh = max(x[2], 1.0), max(x[3], 1.0)
        scale = np.array([w, hh, w, hh])
        q = np.diag(np.concatenate([NOISE.position * scale, NOISE.velocity * scale]) ** 2)
        xp = fm @ x
        np.testing.assert_allclose(predicted[k], [xp[0] - max(xp[2], 1) / 2, xp[1] - max(xp[3], 1) / 2,
                                                  xp[0] + max(xp[2], 1) / 2, xp[1] + max(xp[3], 1) / 2])
        ws = np.array([max(xp[2], 1.0), max(xp[3], 1.0)] * 2)
        r = np.diag((NOISE.measurement * ws) ** 2)
        z = np.array([(seen[k, 0] + seen[k, 2]) / 2, (seen[k, 1] + seen[k, 3]) / 2,
                      seen[k, 2] - seen[k, 0], seen[k, 3] - seen[k, 1]])
        want_x, want_p = textbook(x, p, fm, q, h, r, z)
        np.testing.assert_allclose(filters[k].x, want_x, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(filters[k].P, want_p, rtol=1e-9, atol=1e-9)


def test_floor_states_predicted_and_updated_together_are_each_ones_own_filter() -> None:
    rng = np.random.default_rng(4)
    filters = [FloorKalman(rng.normal(0, 3, 2), np.diag(rng.uniform(0.01, 0.5, 2)), accel_sigma=1.5,
                           speed_sigma=1.0, max_speed=2.5) for _ in range(5)]
    for f in filters:
        f.predict(0.1)
        f.update(f.xy + rng.normal(0, 0.2, 2), np.eye(2) * 0.04)
    before = [(f.x.copy(), f.P.copy()) for f in filters]
    xy = np.array([f.xy for f in filters]) + rng.normal(0, 0.1, (5, 2))
    a = rng.uniform(0.01, 0.2, (5, 2, 2))
    cov = a @ a.transpose(0, 2, 1) + np.eye(2) * 0.01
    FloorKalman.predict_all(filters, 0.04)
    FloorKalman.update_all(filters, xy, cov)
    fm, q = _transition(0.04, 1.5)
    for k, (x, p) in enumerate(before):
        want_x, want_p = textbook(x, p, fm, q, np.eye(2, 4), cov[k], xy[k])
        want_p = (want_p + want_p.T) / 2
        speed = np.hypot(*want_x[2:])
        if speed > 2.5:
            want_x[2:] *= 2.5 / speed
        np.testing.assert_allclose(filters[k].x, want_x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(filters[k].P, want_p, rtol=1e-9, atol=1e-12)


def test_one_box_update_is_the_batched_one() -> None:
    rng = np.random.default_rng(5)
    a, b = BoxKalman(np.array([10.0, 20.0, 60.0, 200.0]), NOISE), BoxKalman(np.array([10.0, 20.0, 60.0, 200.0]), NOISE)
    for _ in range(5):
        seen = np.array([10.0, 20.0, 60.0, 200.0]) + rng.normal(0, 3, 4)
        a.predict(), BoxKalman.predict_all([b])
        a.update(seen), BoxKalman.update_all([b], seen[None])
        np.testing.assert_allclose(a.x, b.x, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(a.P, b.P, rtol=1e-12, atol=1e-9)
