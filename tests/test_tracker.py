"""The multi-person tracker on hand-made scenes: crossings, occlusions, misses, lifetimes."""

from __future__ import annotations

import numpy as np
import pytest

from common.config.perception import TrackerSection
from workstation_side.detection.types import Detections
from workstation_side.tracking import CentreDistanceCost, Tracker, assign
from workstation_side.tracking.kalman import BoxKalman, KalmanNoise

W, H = 60.0, 160.0


def box(cx: float, top: float = 100.0, w: float = W, h: float = H) -> list[float]:
    return [cx - w / 2, top, cx + w / 2, top + h]


def frame(*people: tuple[int, list[float]], score: float = 0.9) -> Detections:
    """Detections of (truth id, box) pairs."""
    if not people:
        return Detections.empty()
    ids, boxes = zip(*people)
    return Detections(np.array(boxes), np.full(len(ids), score), truth_ids=np.array(ids))


def visible_ids(tracks) -> dict[int, int]:
    """truth id → track id of the confirmed tracks seen this frame."""
    return {t.truth_id: t.track_id for t in tracks if t.visible and t.confirmed}


def test_two_people_crossing_keep_their_ids_through_overlap_and_occlusion():
    """A walks right, B walks left, same size (same clothes do not matter: only geometry is used).

    Their boxes overlap for a dozen frames; while they overlap most, B is hidden behind A and
    not detected at all for 5 frames; then both walk on. Each keeps its own id throughout.
    """
    tracker = Tracker(TrackerSection())
    ids_seen: dict[int, set[int]] = {1: set(), 2: set()}
    hidden = 0
    for k in range(50):
        a, b = 100.0 + 8.0 * k, 500.0 - 8.0 * k
        people = [(1, box(a))]
        if abs(a - b) > 40.0:                     # B is behind A while the centres are this close
            people.append((2, box(b, top=104.0, h=150.0)))   # B a little farther away
        else:
            hidden += 1
        for truth, track in visible_ids(tracker.update(frame(*people))).items():
            ids_seen[truth].add(track)
    assert hidden == 5
    assert ids_seen == {1: {1}, 2: {2}}


def test_partially_occluded_neighbours_with_overlapping_boxes_are_not_swapped():
    """Two people side by side whose boxes overlap by IoU 0.4, drifting together with noise."""
    rng = np.random.default_rng(3)
    tracker = Tracker(TrackerSection())
    seen: dict[int, set[int]] = {1: set(), 2: set()}
    for k in range(60):
        x = 200.0 + 3.0 * k
        jitter = rng.normal(0.0, 3.0, (2, 4))
        people = [(1, list(np.array(box(x)) + jitter[0])), (2, list(np.array(box(x + 26.0)) + jitter[1]))]
        if k % 7 == 3:                            # the rear one is missed now and then
            people = people[:1]
        for truth, track in visible_ids(tracker.update(frame(*people))).items():
            seen[truth].add(track)
    assert seen == {1: {1}, 2: {2}}


def test_a_short_miss_keeps_the_id_and_coasts_on_the_velocity():
    tracker = Tracker(TrackerSection(max_misses=5))
    for k in range(20):
        tracks = tracker.update(frame((7, box(100.0 + 5.0 * k))))
    assert [t.track_id for t in tracks] == [1] and tracks[0].confirmed
    for k in range(20, 25):                       # five frames without a detection
        (t,) = tracker.update(Detections.empty())
        assert t.misses == k - 19 and t.detection_index == -1 and not t.visible
        centre = (t.box[0] + t.box[2]) / 2
        assert centre == pytest.approx(100.0 + 5.0 * k, abs=2.0)   # predicted where A would be
    (t,) = tracker.update(frame((7, box(100.0 + 5.0 * 25))))
    assert (t.track_id, t.misses, t.detection_index, t.truth_id) == (1, 0, 0, 7)
    assert t.velocity[0] == pytest.approx(5.0, abs=0.5)


def test_a_long_miss_ends_the_track_and_a_new_id_follows():
    tracker = Tracker(TrackerSection(max_misses=3))
    for _ in range(5):
        tracker.update(frame((1, box(300.0))))
    for k in range(3):
        assert [t.misses for t in tracker.update(Detections.empty())] == [k + 1]
    assert tracker.update(Detections.empty()) == []          # the fourth miss is one too many
    (t,) = tracker.update(frame((1, box(300.0))))
    assert t.track_id == 2 and not t.confirmed


def test_tracks_are_confirmed_after_min_hits_and_one_off_boxes_vanish():
    tracker = Tracker(TrackerSection(min_hits=3))
    assert [t.confirmed for t in tracker.update(frame((1, box(100.0)), (-1, box(400.0))))] == [False, False]
    assert [t.confirmed for t in tracker.update(frame((1, box(102.0))))] == [False]   # the stray is gone
    (t,) = tracker.update(frame((1, box(104.0))))
    assert t.confirmed and t.hits == 3 and t.track_id == 1


def test_weak_detections_continue_tracks_but_never_start_one():
    tracker = Tracker(TrackerSection(new_track_score=0.5, min_hits=1))
    assert tracker.update(frame((1, box(100.0)), score=0.4)) == []
    tracker.update(frame((1, box(100.0)), score=0.8))
    (t,) = tracker.update(frame((1, box(104.0)), score=0.35))
    assert t.track_id == 1 and t.visible and t.score == pytest.approx(0.35)


def test_a_weak_detection_does_not_steal_a_track_from_a_confident_one():
    """Confident boxes are assigned first; a weak, better-overlapping one only gets what is left."""
    tracker = Tracker(TrackerSection(new_track_score=0.5, min_hits=1))
    tracker.update(frame((1, box(100.0))))
    dets = Detections(np.array([box(112.0), box(101.0)]), np.array([0.9, 0.3]))
    (t,) = tracker.update(dets)
    assert t.detection_index == 0


def test_the_injected_cost_function_decides_what_matches():
    calls = []

    class Never:
        limit = 1.0

        def __call__(self, predicted, detected):
            calls.append((len(predicted), len(detected)))
            return np.full((len(predicted), len(detected)), np.inf)

    tracker = Tracker(TrackerSection(), cost=Never())
    for k in range(3):
        tracks = tracker.update(frame((1, box(100.0 + k))))
    assert [t.track_id for t in tracks] == [3]     # nothing ever continued; stale tentatives dropped
    assert calls == [(1, 1), (1, 1)]


def test_centre_distance_cost_tracks_small_fast_boxes_that_never_overlap():
    """Boxes 10 px wide moving 12 px per frame never overlap frame to frame: IoU would lose them."""
    cfg = TrackerSection(cost="centre", max_centre_distance=1.0, min_hits=1)
    by_centre = Tracker(cfg)
    by_iou = Tracker(TrackerSection(min_hits=1))
    for k in range(10):
        d = frame((1, box(100.0 + 12.0 * k, w=10.0, h=30.0)))
        centre_ids = {t.track_id for t in by_centre.update(d) if t.visible}
        iou_ids = {t.track_id for t in by_iou.update(d) if t.visible}
    assert centre_ids == {1}
    assert iou_ids != {1}
    assert isinstance(by_centre.cost, CentreDistanceCost)


def test_assign_minimises_total_cost_not_the_number_of_pairs():
    # Track 0 fits detection 0 well; pairing 0-1 and 1-0 would form two poor pairs instead.
    pairs, lone_rows, lone_cols = assign(np.array([[0.2, 0.6], [0.7, np.inf]]), 0.8)
    assert pairs.tolist() == [[0, 0]] and lone_rows.tolist() == [1] and lone_cols.tolist() == [1]
    pairs, _, _ = assign(np.array([[0.1, 0.5], [0.5, 0.1]]), 0.8)
    assert pairs.tolist() == [[0, 0], [1, 1]]
    pairs, lone_rows, lone_cols = assign(np.array([[0.85, 0.9]]), 0.8)       # nothing under the limit
    assert pairs.size == 0 and lone_rows.tolist() == [0] and lone_cols.tolist() == [0, 1]
    pairs, lone_rows, lone_cols = assign(np.zeros((0, 3)), 0.8)
    assert pairs.shape == (0, 2) and lone_cols.tolist() == [0, 1, 2]


def test_assign_leaves_alone_cheaply_the_rows_that_are_cheap_to_leave_alone():
    # One detection, two tracks: track 0 fits it better, but track 0's person is likely missed this frame
    # (leaving it alone is cheap) while track 1's is not: the detection goes to track 1.
    cost = np.array([[0.2], [0.3]])
    pairs, lone_rows, _ = assign(cost, 0.8)
    assert pairs.tolist() == [[0, 0]] and lone_rows.tolist() == [1]
    pairs, lone_rows, _ = assign(cost, 0.8, lone_rows=np.array([0.05, 0.6]))
    assert pairs.tolist() == [[1, 0]] and lone_rows.tolist() == [0]
    # A pair matches only below the sum of its two costs of being alone, whatever the limit.
    pairs, _, _ = assign(np.array([[0.85]]), 0.8, lone_rows=np.array([0.6]))           # 0.85 < 0.6 + 0.4
    assert pairs.tolist() == [[0, 0]]
    pairs, _, _ = assign(np.array([[0.3]]), 0.8, lone_rows=np.array([0.0]), lone_cols=np.array([0.25]))
    assert pairs.size == 0


def test_kalman_learns_a_constant_velocity():
    k = BoxKalman(np.array(box(100.0)), KalmanNoise(0.05, 0.00625, 0.15))
    for i in range(1, 30):
        k.predict()
        k.update(np.array(box(100.0 + 4.0 * i, top=100.0 - 1.0 * i)))
    k.predict()
    assert k.velocity == pytest.approx([4.0, -1.0], abs=0.2)
    np.testing.assert_allclose(k.box, box(220.0, top=70.0), atol=1.5)


def test_tracks_carry_no_truth_without_truth_ids():
    tracker = Tracker(TrackerSection(min_hits=1))
    (t,) = tracker.update(Detections(np.array([box(100.0)]), np.array([0.9])))
    assert t.truth_id is None and t.track_id == 1 and t.confirmed
