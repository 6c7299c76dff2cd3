"""The side-cut calibration (bench/truncation.py): the cut it makes, the fit, and a smoke run on real frames."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from bench import truncation
from common.config.perception import DetectorSection
from workstation_side.detection import make_detector


def test_a_cut_leaves_that_share_of_the_person_inside_the_image_side() -> None:
    image = np.zeros((480, 640, 3), dtype=np.uint8)
    image[100:400, 200:300] = 255  # the person: 100 px wide
    box = np.array([200.0, 100.0, 300.0, 400.0])
    for side in ("right", "left"):
        cut, part = truncation.cut_at_side(image, box, 0.3, side)
        columns = np.flatnonzero((cut[250] == 255).all(axis=1))
        assert len(columns) == 30 and (columns[-1] == 639 if side == "right" else columns[0] == 0)
        assert part[2] - part[0] == pytest.approx(30, abs=1) and part[1] == 100 and part[3] == 400
        assert part[2] == 640 if side == "right" else part[0] == 0
        filled = cut[250, :410] if side == "right" else cut[250, 370:]  # shifted by 410 (right) or 270 (left)
        assert (filled == truncation.GREY).all()  # where the image had nothing: the detector's letterbox grey


def test_the_fit_recovers_a_logistic() -> None:
    shares = np.array(truncation.SHARES)
    recall = 1.0 / (1.0 + np.exp(-(shares - 0.45) / 0.06))
    s50, spread = truncation.fit_logistic(shares, recall)
    assert s50 == pytest.approx(0.45, abs=0.006) and spread == pytest.approx(0.06, abs=0.004)


DATA = Path(os.environ.get("HEELER_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))


@pytest.mark.skipif(not (DATA / "tud_stadtmitte" / "gt.txt").is_file(),
                    reason="needs ../shared/data/tud_stadtmitte (set HEELER_DATA)")
def test_the_real_detector_misses_slivers_and_finds_most_of_a_person(monkeypatch) -> None:
    monkeypatch.setattr(truncation, "TUD", DATA / "tud_stadtmitte")
    recall, people = truncation.measure(make_detector(DetectorSection()), truncation.tud_frames(range(1, 180, 45)),
                                        (0.15, 0.9, 1.0))
    assert people >= 4
    assert recall[0] < 0.2 and recall[1] > 0.6 and recall[2] > 0.6
