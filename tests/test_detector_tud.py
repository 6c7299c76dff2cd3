"""Detector and tracker on the 179 real street frames of TUD-Stadtmitte against its ground truth.

Floors are set from measurement at the defaults (docs/detection.md, docs/tracking.md): precision 0.875,
recall 0.766 at IoU 0.5; tracking the detector's boxes, the image tracker 15 ID switches and IDF1 0.677;
the floor tracker (no depth: foot points and head tops through calib.xml's camera) 12 and 0.748.
"""

from __future__ import annotations

import cv2
import pytest

from common.config.perception import DetectorSection, TrackerSection
from conftest import data_path
from workstation_side.detection import make_detector
from workstation_side.tracking import FrameContext, Tracker
from bench.mot_metrics import detection_score, read_mot, track_sequence, tracking_score

FRAMES = range(1, 180)


@pytest.fixture(scope="module")
def sequence():
    folder = data_path("tud_stadtmitte")
    detector = make_detector(DetectorSection())
    found = {f: detector.detect(cv2.imread(str(folder / "frames" / f"{f:06d}.jpg"))) for f in FRAMES}
    return read_mot(folder / "gt.txt"), found


def test_precision_and_recall_at_iou_half(sequence):
    truth, found = sequence
    score = detection_score(truth, {f: d.boxes for f, d in found.items()})
    assert score.true_positives + score.false_negatives == 1156          # every truth box counted
    assert score.precision >= 0.85
    assert score.recall >= 0.74


def test_tracking_the_detector_boxes(sequence):
    truth, found = sequence
    score = tracking_score(truth, track_sequence(Tracker(TrackerSection()), found, FRAMES))
    assert score.id_switches <= 20
    assert score.idf1 >= 0.60
    assert score.mota >= 0.60


def test_tracking_the_detector_boxes_on_the_floor(sequence):
    from bench.tracker import TUD_PERIOD_NS, tud_floor_tracker
    from common.config import load_config

    truth, found = sequence
    folder = data_path("tud_stadtmitte", "frames")
    context = lambda f: FrameContext(f * TUD_PERIOD_NS, color=cv2.imread(str(folder / f"{f:06d}.jpg")))  # noqa: E731
    floor = tracking_score(truth, track_sequence(tud_floor_tracker(load_config(None)), found, FRAMES, context=context))
    image = tracking_score(truth, track_sequence(Tracker(TrackerSection()), found, FRAMES))
    assert floor.id_switches <= 14
    assert floor.idf1 >= 0.73
    assert floor.idf1 > image.idf1 and floor.id_switches <= image.id_switches
