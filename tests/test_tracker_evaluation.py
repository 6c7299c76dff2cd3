"""The tracking and detection metrics on cases small enough to count by hand."""

from __future__ import annotations

import numpy as np

from bench.mot_metrics import detection_score, read_mot, tracking_score

A = [0.0, 0.0, 10.0, 20.0]
B = [50.0, 0.0, 60.0, 20.0]


def frames(*rows):
    """rows of (frame, [(id, box), ...])"""
    return {f: (np.array([i for i, _ in items], dtype=int), np.array([b for _, b in items]).reshape(-1, 4))
            for f, items in rows}


TRUTH = frames(*[(f, [(1, A), (2, B)]) for f in range(1, 5)])


def test_a_perfect_tracker():
    s = tracking_score(TRUTH, TRUTH)
    assert (s.id_switches, s.idf1, s.mota, s.matches) == (0, 1.0, 1.0, 8)


def test_two_tracks_swapping_halfway():
    hyp = frames(*[(f, [(7, A), (8, B)]) for f in (1, 2)], *[(f, [(8, A), (7, B)]) for f in (3, 4)])
    s = tracking_score(TRUTH, hyp)
    # Frame 3: both truths change partner → 2 switches. Best global pairing keeps 2 + 2 of 8 boxes.
    assert s.id_switches == 2
    assert s.idf1 == 2 * 4 / (8 + 8)
    assert s.mota == 1 - 2 / 8


def test_a_fragmented_track_and_a_false_track():
    far = [80.0, 0.0, 90.0, 20.0]
    hyp = frames((1, [(7, A), (8, B)]), (2, [(7, A)]), (3, [(9, A), (8, B)]), (4, [(9, A), (8, B), (5, far)]))
    s = tracking_score(TRUTH, hyp)
    # Truth 1: 7, 7, 9, 9 → one switch. Truth 2 missed once. One false box.
    assert s.id_switches == 1
    assert (s.truth_boxes, s.track_boxes, s.matches) == (8, 8, 7)
    assert s.mota == 1 - (1 + 1 + 1) / 8
    # IDTP: 1↔7 (2 frames) or 1↔9 (2), 2↔8 (3) → 5; IDF1 = 10 / 16.
    assert s.idf1 == 10 / 16 and s.idp == 5 / 8 and s.idr == 5 / 8


def test_overlap_below_half_is_no_match():
    shifted = [6.0, 0.0, 16.0, 20.0]                 # IoU with A = 4/16 = 0.25
    d = detection_score({1: TRUTH[1]}, {1: np.array([shifted, B])})
    assert (d.true_positives, d.false_positives, d.false_negatives) == (1, 1, 1)
    assert d.precision == 0.5 and d.recall == 0.5


def test_read_mot_uses_one_based_pixels(tmp_path):
    path = tmp_path / "gt.txt"
    path.write_text("1,3,11,21,30,60,1,-1,-1,-1\n2,3,13,21,30,60,1,-1,-1,-1\n2,4,100,50,10,20,1,-1,-1,-1\n")
    gt = read_mot(path)
    assert sorted(gt) == [1, 2]
    assert gt[1][0].tolist() == [3] and gt[1][1].tolist() == [[10, 20, 40, 80]]
    assert gt[2][0].tolist() == [3, 4] and gt[2][1][1].tolist() == [99, 49, 109, 69]
