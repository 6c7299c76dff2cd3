"""The tracker on TUD-Stadtmitte's ground truth with 10 % of the boxes dropped and jitter added.

179 real frames, 10 people walking in and out of groups, crossing and occluding each other.
Floors are set from measurement (docs/detection.md): 0 ID switches and IDF1 0.931-0.939 over
the three seeds at the defaults.
"""

from __future__ import annotations

import pytest

from common.config.perception import TrackerSection
from conftest import data_path
from workstation_side.tracking import Tracker
from bench.mot_metrics import degrade, read_mot, track_sequence, tracking_score

FRAMES = range(1, 180)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ids_hold_on_degraded_ground_truth(seed):
    truth = read_mot(data_path("tud_stadtmitte", "gt.txt"))
    assert sorted(truth) == list(FRAMES)
    seen = degrade(truth, drop=0.1, jitter=0.05, seed=seed)
    score = tracking_score(truth, track_sequence(Tracker(TrackerSection()), seen, FRAMES))
    assert score.id_switches <= 2
    assert score.idf1 >= 0.90
