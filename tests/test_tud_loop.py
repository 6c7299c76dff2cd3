"""TUD-Stadtmitte in the loop (bench/tud_loop.py): the packaged detector and tracker feed the identifier on
the 179 real street frames; each ground-truth id is selected as its best-overlapping track and followed.

What is checked is what the bench reports, not the issue's goals (named ≥ 0.8 of the ceiling frames,
someone else ≤ 0.05 of the visible frames), which the identifier does not reach yet: the counts are
consistent, each person is the target at their selection, and floors below the baseline measured at the
defaults with the sequence's own camera (calib.xml; docs/tracking.md: named 0.609 of the ceiling frames,
someone else 0.399 of the visible frames; with the robot's camera it was 0.610 and 0.360) catch a regression. The ground-truth-box figure (1.000) is tests/test_identifier_tud.py's.
"""

from __future__ import annotations

import pytest

from bench import tud_loop
from common.config import load_config
from conftest import data_path

FLOOR_NAMED = 0.55   # of the ceiling frames, pooled (0.609 measured)
CEIL_WRONG = 0.45    # of the visible frames, pooled (0.399 measured)


@pytest.fixture(scope="module")
def measured():
    images, truth = tud_loop.load(data_path("tud_stadtmitte"))
    cfg = tud_loop.sequence_config(load_config(None), data_path("tud_stadtmitte"))
    people = tud_loop.detected_people(cfg, images)
    results = [tud_loop.follow_person(cfg, p, images, people, truth)
               for p in sorted({int(i) for ids, _ in truth.values() for i in ids})]
    return truth, people, results


def test_each_person_is_selected_and_named_at_their_selection(measured) -> None:
    truth, people, results = measured
    assert len(results) == 10
    for r in results:
        assert r.selected_frame is not None, r
        assert r.ceiling <= r.visible and r.named <= r.ceiling and r.named + r.wrong <= r.visible
        ids, boxes = people[r.selected_frame]
        assert r.person in [tud_loop.shown(b, truth[r.selected_frame]) for b in boxes]
    # The ceiling is what the detector and tracker leave: close to the detector's recall (0.77 on TUD).
    s = tud_loop.summarise(results, truth)
    assert len(s["ids"]) == 9
    assert 0.6 <= s["ceiling_of_visible"] < 1.0


def test_pooled_shares_stay_above_the_measured_baseline(measured) -> None:
    truth, _, results = measured
    s = tud_loop.summarise(results, truth)
    assert s["named_of_ceiling"] >= FLOOR_NAMED, tud_loop.table(results, truth)
    assert s["wrong_of_visible"] <= CEIL_WRONG, tud_loop.table(results, truth)
