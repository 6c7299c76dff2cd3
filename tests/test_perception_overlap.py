"""Live perception with detection overlapped (``detector.overlap``): the frames it publishes are the frames
inline perception returns, in order; a frame offered while the detector is busy replaces the one waiting."""

from __future__ import annotations

import dataclasses
import threading
import time

import cv2
import numpy as np
from conftest import data_path

from common import keys
from common import messages as m
from common.config import load_config
from common.frames import FRAME, CameraFrame
from workstation_side.perception.overlap import Overlap
from workstation_side.perception.stage import PerceptionStage


def _wait(cond, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "overlap threads made no progress"
        time.sleep(0.005)


def test_overlapped_perception_publishes_what_inline_perception_returns_frame_for_frame() -> None:
    color = cv2.imread(str(data_path("pcl_five_people", "rgb.png")))
    depth = cv2.imread(str(data_path("pcl_five_people", "depth_mm.png")), cv2.IMREAD_UNCHANGED)
    # The people walk across the view (the pair rolled sideways): boxes, tracks and the target change.
    frames = [CameraFrame(1_000_000_000 + i * 33_333_333, i + 1, np.ascontiguousarray(np.roll(color, 6 * i, axis=1)),
                          np.ascontiguousarray(np.roll(depth, 6 * i, axis=1)), "cam") for i in range(8)]
    cfg = load_config(None, overrides=['perception.auto_select="nearest"', "perception.auto_select_frames=2",
                                       "detector.overlap=true"])
    inline = PerceptionStage(cfg)
    assert inline.overlap is None                      # lockstep and tests: in line unless made live
    expected = [list(inline.handle(FRAME, f, f.stamp_ns)) for f in frames]
    live = PerceptionStage(cfg)
    published: list = []
    live.live(lambda topic, msg: published.append((topic, msg)))
    try:
        assert live.overlap is not None
        for f in frames:
            live.overlap.wait_ready()
            assert live.handle(FRAME, f, f.stamp_ns) == ()  # handed over; the outputs are published
        _wait(lambda: live.overlap.finished == len(frames))
        assert live.overlap.skipped == 0 and live.overlap.failures == 0
    finally:
        live.close()
    flat = [out for outs in expected for out in outs]
    assert [t.name for t, _ in published] == [t.name for t, _ in flat]
    states = set()
    for (topic, got), (_, want) in zip(published, flat):
        if topic.name == keys.TARGET.name:               # a selection's epoch is its wall-clock time
            got = dataclasses.replace(got, selection_epoch=want.selection_epoch)
            states.add(got.state)
        if topic.name in (keys.TARGET.name, keys.DETECTIONS.name):
            assert m.encode(got) == m.encode(want)      # the same bytes on the wire, frame for frame
    assert len(states) > 1                               # the run went through a selection
    assert live.timing.frames == len(frames) and live.timing.wall_s > 0


def test_overlap_off_leaves_a_live_stage_in_line() -> None:
    stage = PerceptionStage(load_config(None, overrides=["detector.overlap=false"]))
    stage.live(lambda topic, msg: None)
    assert stage.overlap is None


def test_a_frame_offered_while_the_detector_is_busy_replaces_the_one_waiting_and_order_is_kept() -> None:
    release = threading.Event()
    detected: list[int] = []

    def detect(frame: int) -> int:
        if frame == 1:
            release.wait(10.0)                           # the detector is busy with frame 1
        detected.append(frame)
        return frame * 10

    published: list = []
    ov = Overlap(detect, lambda frame, found: [("out", (frame, found))], lambda t, msg: published.append(msg))
    try:
        ov.offer(1)
        _wait(lambda: detected == [] and ov.wait_ready(0.0))  # frame 1 taken, the detector blocked
        for f in (2, 3, 4):
            ov.offer(f)                                  # 2 and 3 are replaced while 1 is detected
        release.set()
        _wait(lambda: ov.finished == 2)
    finally:
        ov.close()
    assert detected == [1, 4] and published == [(1, 10), (4, 40)]
    assert ov.offered == 4 and ov.skipped == 2
