"""The floor tracker: people kept on the floor through occlusions and the robot's turns, given back by
where they could be and what they look like."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common import keys
from common import messages as m
from common.config import load_config
from common.floor import Pose2D
from floor_scene import CAMERA, Person, view
from workstation_side.appearance import AppearanceExtractor
from workstation_side.detection.types import Detections
from workstation_side.tracking import FloorTracker, FrameContext, Tracker, make_tracker

PERIOD_NS = 33_333_333
RED, BLUE, GREEN = (30, 30, 200), (200, 60, 30), (40, 170, 40)


def floor_tracker(*overrides: str) -> FloorTracker:
    cfg = load_config(None, overrides=['tracker.kind="floor"', *overrides])
    return FloorTracker(cfg.tracker, CAMERA, cfg.appearance, AppearanceExtractor.from_config(cfg))


def step(tracker, frame: int, people: list[Person], pose: Pose2D = Pose2D()):
    dets, color, depth, _ = view(people, pose)
    return tracker.update(dets, FrameContext(frame * PERIOD_NS, color, depth, pose))


def ids_by_person(tracks) -> dict[int, int]:
    return {t.truth_id: t.track_id for t in tracks if t.visible and t.confirmed}


def test_a_walker_is_placed_on_the_floor_with_velocity_covariance_height_and_looks():
    tracker = floor_tracker()
    for k in range(45):
        (t,) = step(tracker, k, [Person(1, 3.0 + 0.04 * k, 0.5 - 0.02 * k, RED, height_m=1.80)])
    truth = np.array([3.0 + 0.04 * 44, 0.5 - 0.02 * 44])
    assert t.floor_xy == pytest.approx(truth, abs=0.1)
    assert t.floor_velocity == pytest.approx([1.2, -0.6], abs=0.25)            # m/s: 0.04 m per 1/30 s
    assert np.all(np.linalg.eigvalsh(t.floor_cov) > 0) and np.sqrt(np.linalg.eigvalsh(t.floor_cov)).max() < 0.15
    assert t.height_m == pytest.approx(1.80, abs=0.04)
    assert t.last_seen_ns == 44 * PERIOD_NS and t.unseen_s(46 * PERIOD_NS) == pytest.approx(2 * PERIOD_NS / 1e9)
    assert t.descriptor is not None and t.descriptor.valid.all()


def test_the_image_tracker_leaves_the_floor_fields_unknown():
    (t,) = Tracker(load_config(None).tracker).update(Detections(np.array([[10.0, 10.0, 60.0, 150.0]]), np.ones(1)))
    assert np.isnan(t.floor_xy).all() and np.isnan(t.floor_cov).all() and np.isnan(t.height_m)
    assert t.descriptor is None and t.last_seen_ns is None
    assert isinstance(make_tracker(load_config(None)), FloorTracker)          # the default
    assert isinstance(make_tracker(load_config(None, overrides=['tracker.kind="image"'])), Tracker)


def hidden_walk(tracker, *, hidden: range, turn_rad: float = 0.0, newcomer: Person | None = None) -> list[dict]:
    """A (red) walks across 5 m ahead at 1 m/s while B (blue) stands; A is unseen for the ``hidden`` frames
    while the robot turns by ``turn_rad``; ``newcomer`` steps in where A would be when A is due back."""
    out = []
    for k in range(hidden.stop + 25):
        a = Person(1, 5.0, 1.5 - k / 30.0, RED)
        b = Person(2, 4.0, -1.6, BLUE)
        pose = Pose2D(0.0, 0.0, turn_rad * min(max(k - hidden.start, 0) / len(hidden), 1.0))
        people = [b] + ([] if k in hidden else [newcomer if (newcomer is not None and k >= hidden.stop) else a])
        out.append(ids_by_person(step(tracker, k, people, pose)))
    return out


def test_a_person_hidden_while_the_robot_turns_gets_their_track_back():
    frames = hidden_walk(floor_tracker(), hidden=range(30, 66), turn_rad=-0.35)      # 1.2 s unseen, 20° turn
    assert {f[1] for f in frames if 1 in f} == {frames[29][1]}
    assert {f[2] for f in frames if 2 in f} == {frames[29][2]}
    # The image tracker, which tracks boxes, cannot: A comes back as someone new.
    image = hidden_walk(Tracker(load_config(None).tracker), hidden=range(30, 66), turn_rad=-0.35)
    assert len({f[1] for f in image if 1 in f}) == 2


def test_someone_who_looks_different_where_the_hidden_track_could_be_is_not_given_it():
    green = Person(3, 5.0, 1.5 - 66 / 30.0, GREEN)
    frames = hidden_walk(floor_tracker(), hidden=range(30, 66), newcomer=green)
    assert frames[-1][3] != frames[29][1]
    # Without the appearance gate, the floor alone would have given A's track away.
    frames = hidden_walk(floor_tracker("tracker.reid_distance=1.0", "tracker.appearance_weight=0.0"),
                         hidden=range(30, 66), newcomer=green)
    assert frames[-1][3] == frames[29][1]


def test_a_person_half_behind_a_missed_one_does_not_take_their_track():
    """B stands 4 m ahead, half behind A (1.6 m ahead), so B's torso patch shows A's coat; both wear the same
    (the simulator's corridor of blue shirts). The detector first finds B in frames where it misses A: B's
    patch depth is then A's distance, which is not B's and must not continue A's track with B's box."""
    tracker = floor_tracker()
    for k in range(40):
        a, b = Person(1, 1.6, 0.0, BLUE), Person(2, 4.0, 0.5, BLUE)
        dets, color, depth, ids = view([a, b])
        found = (dets.truth_ids != 2) if k < 20 else (dets.truth_ids != 1) if k < 23 else np.ones(len(dets), bool)
        keep = np.flatnonzero(found)
        tracks = tracker.update(Detections(dets.boxes[keep], dets.scores[keep], dets.truth_ids[keep]),
                                FrameContext(k * PERIOD_NS, color, depth))
        if k == 19:
            a_track = ids_by_person(tracks)[1]
        if k >= 19:
            assert a_track not in [t.track_id for t in tracks if t.visible and t.truth_id == 2]
    assert ids_by_person(tracks)[1] == a_track and ids_by_person(tracks)[2] != a_track


def test_a_track_coasts_for_coast_s_and_then_ends():
    tracker = floor_tracker("tracker.coast_s=1.0")
    for k in range(20):
        step(tracker, k, [Person(1, 4.0, 0.0, RED)])
    alive = [len(step(tracker, k, [])) for k in range(20, 70)]
    unseen_s = (np.arange(20, 70) - 19) * PERIOD_NS / 1e9
    assert all(n == 1 for n, s in zip(alive, unseen_s) if s <= 1.0 - 1e-6)
    assert all(n == 0 for n, s in zip(alive, unseen_s) if s > 1.0 + 1e-6)


def test_perception_feeds_the_floor_tracker_the_odometry_at_each_frame():
    from common.frames import FRAME, CameraFrame
    from workstation_side.perception.stage import PerceptionStage

    seen = view([Person(1, 1.0, 4.0, RED)], Pose2D(1.0, 0.0, math.pi / 2))   # 4 m ahead of the turned base

    class Boxes:
        def detect(self, image):
            return seen[0]

    stage = PerceptionStage(load_config(None, overrides=['tracker.kind="floor"']), detector=Boxes())
    assert keys.ODOM in stage.inputs  # (with either tracker: the identifier places people on the floor too)
    odom = keys.ODOM
    for stamp in (0, 100_000_000):
        stage.handle(odom, m.odometry(stamp, "odom", "base_link", 1.0, 0.0, math.pi / 2, 0.0, 0.0), stamp)
    for k in range(3):
        stage.handle(FRAME, CameraFrame(50_000_000 + k * PERIOD_NS, k, seen[1], seen[2]), 0)
    (t,) = stage.tracker.tracks
    # Seen 4 m ahead of the camera with the base at (1, 0) facing +y: at (1, 4) in odometry.
    assert t.floor_xy == pytest.approx([1.0, 4.0], abs=0.1)


def test_a_box_across_two_people_does_not_keep_the_track_when_the_persons_own_box_comes():
    """As on TUD-Stadtmitte (f86-93): the detector's only box on A spans A and half of B beside them; then A's
    own box comes, and the wide one stays, less confident. The wide box puts a person 0.12 m across the view
    from A's: two people cannot stand there, so it is weak evidence, and A's own box continues A's track
    instead of starting a new one (fails without the crowding rule: the track follows the wide box)."""
    tracker = floor_tracker()
    a, b = Person(1, 6.0, 0.0, RED), Person(2, 6.0, -0.7, BLUE)     # B 0.7 m to A's right
    tracked = []
    for k in range(30):
        a.x = b.x = 6.0 + 0.02 * k
        dets, color, _, ids = view([a, b])
        box_a, box_b = dets.boxes[ids.index(1)], dets.boxes[ids.index(2)]
        wide = np.array([box_a[0], box_a[1], (box_a[2] + (box_b[0] + box_b[2]) / 2) / 2, box_a[3]])
        boxes, scores, who = [wide, box_b], [0.9, 0.8], [1, 2]
        if k >= 15:                                 # A's own box; the wide one stays, less confident
            boxes, scores, who = [box_a, wide, box_b], [0.9, 0.7, 0.8], [1, 1, 2]
        d = Detections(np.array(boxes), np.array(scores), truth_ids=np.array(who))
        tracks = tracker.update(d, FrameContext(k * PERIOD_NS, color, None))
        tracked.append({t.detection_index: t.track_id for t in tracks if t.visible and t.confirmed})
    first = tracked[14][0]                          # A's track, on the wide box
    assert all(frame.get(0) == first for frame in tracked[15:]), tracked[15:]
    assert {tid for frame in tracked for tid in frame.values()} == {first, tracked[14][1]}   # no new track


def newcomer_beside_a_seldom_found_person(tracker) -> list[dict[int, int]]:
    """B (red) stands 6 m ahead; the detector finds B in the first 6 frames, then in every third frame only.
    From frame 40, A, in the same shirt but darker trousers, stands 0.5 m behind B and 0.2 m aside, and is
    found in every frame; frame 40 is one in which B is missed. Without depth (as on TUD-Stadtmitte)."""
    out = []
    for k in range(50):
        b, a = Person(2, 6.0, 0.0, RED), Person(1, 6.5, 0.2, RED, trousers=(40, 40, 40))
        dets, color, _, ids = view([b] + ([a] if k >= 40 else []))
        keep = np.array([i != 2 or k < 6 or k % 3 == 0 for i in ids], dtype=bool)
        d = Detections(dets.boxes[keep], dets.scores[keep], truth_ids=dets.truth_ids[keep])
        out.append(ids_by_person(tracker.update(d, FrameContext(k * PERIOD_NS, color, None))))
    return out


def test_a_newcomer_does_not_take_the_track_of_a_seldom_found_person_in_a_frame_they_are_missed():
    """B's track has learnt that B is often missed, so in a frame without B's box it is cheap to leave it
    without one: A's box, which overlaps B's predicted box, at B's floor place within the gate, in B's shirt,
    starts A's own track, and B keeps theirs. With every track's miss costed alike (``miss_weight`` 0, the
    rule before), A's box takes B's track in frame 40 and keeps it."""
    frames = newcomer_beside_a_seldom_found_person(floor_tracker())
    b_track = frames[39][2]
    assert all(f.get(1) != b_track for f in frames[40:]), frames[40:]
    assert {f[2] for f in frames if 2 in f} == {b_track}
    assert any(1 in f for f in frames[40:])
    before = newcomer_beside_a_seldom_found_person(floor_tracker("tracker.miss_weight=0"))
    assert before[40].get(1) == before[39][2]
