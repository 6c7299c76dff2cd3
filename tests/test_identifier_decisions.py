"""The paper mode (``identifier.mode = "paper"``) on synthetic RGB-D sequences: three people in the same shirt,
175, 185 and 173 cm (paper §4.2), through a crossing, a 2 s disappearance, a wrong pick, and frames without
depth; and its rules added one incident at a time (the identity mode's tests: test_identifier_identity.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from common.camera import CameraModel
from common.config import load_config
from common.errors import SelectionError
from workstation_side.identifier import Observation, TargetIdentifier, Verdict
from workstation_side.identifier.features import pairwise_overlap
from workstation_side.identifier.memory import TargetMemory
from workstation_side.identifier.timing import FrameClock
from bench.synthetic_people import RED, Corridor, Person, Scene

CFG = load_config(None, overrides=['identifier.mode="paper"'])
CAMERA = CameraModel.from_config(CFG.camera)
TARGET, TALL, TWIN = 1, 2, 3


def trio() -> Scene:
    return Scene(CAMERA, [Person(TARGET, -0.6, 3.0, 1.75), Person(TALL, 1.2, 2.0, 1.85), Person(TWIN, 1.5, 4.0, 1.73)])


def run(scene: Scene, frames: int, step, *, cfg=CFG.identifier, depth: bool = True, seed: int = 1):
    """Select the target in frame 0, then call ``step(t, people)`` before each frame; per-frame records."""
    rng = np.random.default_rng(seed)
    ident = TargetIdentifier(cfg, CAMERA)

    def observe():
        color, d, ids, boxes, who = scene.render(rng)
        return Observation(color, d if depth else None, ids, boxes), who

    obs, _ = observe()
    ident.select(obs, track_id=TARGET)
    records = []
    for t in range(frames):
        step(t, scene.people)
        obs, who = observe()
        v = ident.update(obs)
        true_id = scene.people[0].track_id if 0 in who else None   # person 0 is the target, whatever its id
        records.append((t, v, true_id, obs.boxes))
    return ident, records


def wrong_picks(records) -> list[int]:
    return [t for t, v, truth, _ in records if v.target_track_id is not None and v.target_track_id != truth]


def missed(records) -> list[int]:
    return [t for t, v, truth, _ in records if truth is not None and v.target_track_id != truth]


def crossing(t: int, people: list[Person]) -> None:
    """The target walks right while the tall person walks left in front of it, hiding it for a while."""
    people[0].x = -0.6 + 1.2 * t / 150
    people[1].x = 1.2 - 2.4 * t / 150


def test_target_is_kept_through_a_crossing_with_overlapping_boxes():
    ident, records = run(trio(), 150, crossing)
    overlapped = [t for t, v, truth, boxes in records if truth is not None and v.target_index is not None
                  and pairwise_overlap(boxes)[v.target_index] > 0.3]
    assert overlapped, "the scenario must make the boxes overlap"
    assert any(truth is None for _, _, truth, _ in records), "and hide the target completely for a while"
    assert wrong_picks(records) == []
    assert len(missed(records)) <= 1
    assert records[-1][1].state == "tracking"


def test_reidentified_after_two_seconds_fully_hidden_with_a_new_track_id():
    def hide(t: int, people: list[Person]) -> None:
        people[0].visible = not (30 <= t < 90)        # 60 frames = 2 s at 30 fps
        if t == 90:
            people[0].track_id, people[0].x = 7, -0.3  # back 0.3 m further right, under a new id
    ident, records = run(trio(), 130, hide)
    assert all(v.state == "lost" and v.target_track_id is None for t, v, _, _ in records if 31 <= t < 90)
    assert records[89][1].frames_lost == 60
    assert wrong_picks(records) == []
    back = [t for t, v, _, _ in records if t >= 90 and v.target_track_id == 7]
    assert back and back[0] <= 90 + CFG.identifier.reid_frames
    assert back == list(range(back[0], 130))


def test_a_wrong_pick_is_corrected():
    """The tall person takes the hidden target's place and track id without depth (a tracker id
    hijack in a depth hole): following it is unavoidable. When depth comes back it is 10 cm too tall,
    and the identifier must return to the true target, who reappears under a new id."""
    def hijack(t: int, people: list[Person]) -> None:
        target, tall = people[0], people[1]
        if 40 <= t < 46:
            target.visible = False
            tall.track_id, tall.x, tall.z, tall.depth_valid = TARGET, -0.6, 3.0, False
        if t == 46:
            target.visible, target.track_id, target.x, tall.depth_valid = True, 9, -0.2, True
        if t >= 46:
            tall.x = -0.6 - 0.02 * (t - 46)
    ident, records = run(trio(), 120, hijack)
    wrong = wrong_picks(records)
    assert wrong and wrong[0] == 40, "the hijacker must have been followed"
    assert max(wrong) <= 46 + 2 * CFG.identifier.window_frames, "and the wrong pick reverted soon"
    assert all(v.target_track_id == 9 for t, v, _, _ in records if t > max(wrong))


def test_decides_without_any_depth():
    ident, records = run(trio(), 150, crossing, depth=False)
    decided = [v for _, v, truth, _ in records if truth is not None]
    assert all(np.isnan(v.height_m).all() and np.isnan(v.features[:, 1]).all() for v in decided)
    assert wrong_picks(records) == []
    assert len(missed(records)) <= 3


def test_two_feature_mode():
    cfg = replace(CFG.identifier, two_features=True)
    ident, records = run(trio(), 150, crossing, cfg=cfg)
    assert ident.classifier.n_features == 2
    assert wrong_picks(records) == []
    assert len(missed(records)) <= 3


def test_states_and_verdict_before_and_after_selection():
    scene = trio()
    rng = np.random.default_rng(0)
    color, depth, ids, boxes, _ = scene.render(rng)
    obs = Observation(color, depth, ids, boxes)
    ident = TargetIdentifier(CFG.identifier, CAMERA)
    v = ident.update(obs)
    assert isinstance(v, Verdict) and v.state == "waiting" and v.target_track_id is None
    assert np.isnan(v.scores).all() and v.features.shape == (3, 4) and not v.is_target.any()
    assert v.height_m[0] == pytest.approx(1.75, abs=0.03)   # measurements are there all the same
    with pytest.raises(SelectionError):
        ident.select(obs, track_id=42)
    with pytest.raises(SelectionError):
        ident.select(obs, pixel=(639.0, 0.0))
    u = (boxes[1, 0] + boxes[1, 2]) / 2
    v = ident.select(obs, pixel=(u, boxes[1, 1] + 40))
    assert v.state == "training" and v.target_track_id == TALL and v.is_target.tolist() == [False, True, False]
    states = [ident.update(obs).state for _ in range(CFG.identifier.training_frames)]
    # select() was training frame 1; the training_frames-th frame ends training
    assert states.index("tracking") == CFG.identifier.training_frames - 2 and states[0] == "training"
    v = ident.update(obs)
    assert v.target_index == 1 and v.confidence == pytest.approx(v.scores[1]) and v.confidence > 0.5
    assert v.scores[1] > max(v.scores[0], v.scores[2])
    ident.clear()
    assert ident.update(obs).state == "waiting"


def test_bad_observations_are_refused():
    img = np.zeros((48, 64, 3), dtype=np.uint8)
    with pytest.raises(ValueError):
        Observation(img, None, np.array([1, 2]), np.zeros((1, 4)))
    with pytest.raises(ValueError):
        Observation(img, None, np.array([1, 1]), np.zeros((2, 4)))
    with pytest.raises(ValueError):
        Observation(img, np.zeros((10, 10), dtype=np.uint16), np.array([1]), np.zeros((1, 4)))



def test_an_empty_frame_loses_the_target():
    scene = trio()
    color, depth, ids, boxes, _ = scene.render(np.random.default_rng(0))
    ident = TargetIdentifier(CFG.identifier, CAMERA)
    empty = Observation(color, None, np.zeros(0), np.zeros((0, 4)))
    assert ident.update(empty).state == "waiting"
    ident.select(Observation(color, depth, ids, boxes), track_id=TARGET)
    v = ident.update(empty)
    assert (v.state, v.target_track_id, v.frames_lost, len(v.scores)) == ("lost", None, 1, 0)
    v = ident.update(Observation(color, depth, ids, boxes))
    assert v.state == "tracking" and v.target_track_id == TARGET   # its own track is back at once


def test_noisy_corridor_with_a_same_shirt_crosser():
    """``synthetic.Corridor``: same-shirt volunteers of 185 and 173 cm near the path, a 173 cm person in
    the same shirt crossing between robot and target, missed detections, jitter, frames without depth,
    new ids after a few unseen frames. Tracking rate must stay ≥ 0.99, with no wrong pick."""
    ident = TargetIdentifier(CFG.identifier, CAMERA)
    hidden = tracked = correct = wrong = 0
    for t, f in enumerate(Corridor(CAMERA, seed=1)):
        obs = Observation(f.color, f.depth, f.track_ids, f.boxes)
        v = ident.select(obs, track_id=1) if t == 0 else ident.update(obs)
        hidden += f.target_hidden
        tracked += f.target_track_id is not None
        correct += f.target_track_id is not None and v.target_track_id == f.target_track_id
        wrong += v.target_track_id is not None and v.target_track_id != f.target_track_id
    assert hidden >= 5, "the crosser must hide the target for a while"
    assert wrong == 0
    assert correct / tracked >= 0.99


def test_its_id_handed_to_a_farther_look_alike_is_not_taken_back_on_the_targets_old_streak():
    """The tracker gives the target's id to a same-shirt person 1.5 m farther (a swap in a crossing) and
    the target a new id, shown once confirmed (3 frames). The id's streak of target-like scores is the
    target's; its depth jump says it is someone else now: the look-alike is never taken, the target is."""
    scene = Scene(CAMERA, [Person(TARGET, -0.3, 3.0, 1.75), Person(TWIN, -0.1, 4.5, 1.75)])  # behind it, half hidden
    NEW = 9

    def swap_at_100(t: int, people: list[Person]) -> None:
        if t == 100:
            people[0].track_id, people[1].track_id = NEW, TARGET
        people[0].visible = not 100 <= t < 103  # the new track is tentative for its first frames

    _ident, records = run(scene, 130, swap_at_100)
    assert not wrong_picks(records)
    assert [v.target_track_id for t, v, _truth, _boxes in records if t >= 110] == [NEW] * 20


def test_rates_per_frame_follow_the_measured_frame_rate():
    """At 10 fps a frame lasts three nominal (30 fps) frames: a lost target's angle slack grows three times
    as fast per frame, and its old box stops counting after a third of the frames."""
    clock = FrameClock()
    assert clock.scale == 1.0  # no stamps yet: the nominal rate
    stamp = 0
    for gap_ms in [100] * 5 + [400] + [100] * 5:  # one late frame does not move the median
        stamp += gap_ms * 1_000_000
        clock.tick(stamp)
    assert clock.interval_s == pytest.approx(0.1) and clock.scale == pytest.approx(3.0)

    def lost_for(frames: int, scale: float):
        memory = TargetMemory(60, 0.1)
        memory.observe(1, np.array([300.0, 100.0, 340.0, 400.0]), 2.0, continuous=False)
        for _ in range(frames):
            memory.missed(scale)
        return memory.reference(use_location=True, slack_per_frame_deg=0.5, max_slack_deg=30.0, iou_frames=8,
                                frame_scale=scale)

    at30, at10 = lost_for(4, 1.0), lost_for(4, 3.0)
    assert at30.angle_slack_deg == pytest.approx(2.0) and at10.angle_slack_deg == pytest.approx(6.0)
    assert at30.box is not None and at10.box is None  # 12 nominal frames lost > the 8 the box counts for


def test_its_id_handed_to_a_crosser_in_another_shirt_at_the_same_depth_is_given_up_for_the_target():
    """The tracker gives the target's id to a red-shirted crosser that steps into the target's place at the
    same depth, and the target, beside it, a new id: location, IoU and height all say the crosser (no depth
    jump either). Its shirt says otherwise: the id is given up within ``color_veto_frames``, never learnt
    from, and the target is re-identified under its new id (not refused as "seen beside" the crosser)."""
    scene = Scene(CAMERA, [Person(TARGET, -0.3, 3.0, 1.75), Person(5, 1.4, 3.0, 1.74, shirt=RED)])
    NEW = 9

    def swap_at_60(t: int, people: list[Person]) -> None:
        if t == 60:
            people[0].track_id, people[0].x = NEW, 0.9
            people[1].track_id, people[1].x = TARGET, -0.3

    cfg = CFG.identifier
    ident, records = run(scene, 130, swap_at_60)
    followed_crosser = wrong_picks(records)
    assert followed_crosser and followed_crosser[0] == 60, "the hijacking crosser must have been followed"
    assert max(followed_crosser) < 60 + cfg.color_veto_frames + 1
    assert NEW not in ident.memory.companions
    # Location and IoU outvote color in the classifier until the lost target's angle slack has grown
    # (about a second): then it is back, for good.
    assert [v.target_track_id for t, v, _truth, _boxes in records if t >= 100] == [NEW] * 30
    # Without the veto the crosser is followed to the end.
    again = Scene(CAMERA, [Person(TARGET, -0.3, 3.0, 1.75), Person(5, 1.4, 3.0, 1.74, shirt=RED)])
    _ident, records = run(again, 130, swap_at_60, cfg=replace(cfg, color_veto=0.0))
    assert [v.target_track_id for t, v, _truth, _boxes in records if t >= 60] == [TARGET] * 70


def test_when_the_followed_track_is_lost_tracks_born_just_before_are_not_companions():
    """A tracker swapping ids gives the target a new one just as the followed id goes to someone else:
    that new track was "seen beside" a followed track that was no longer the target's. Long-seen
    neighbours stay companions."""
    scene = trio()
    scene.people.append(Person(4, 0.4, 3.5, 1.75, visible=False))

    def newcomer(t: int, people: list[Person]) -> None:
        people[3].visible = t >= 36  # born 4 frames before the loss below

    ident, records = run(scene, 40, newcomer)
    assert {TALL, TWIN, 4} <= ident.memory.companions
    last = records[-1]
    obs = Observation(np.zeros((CAMERA.intrinsics.height, CAMERA.intrinsics.width, 3), np.uint8), None,
                      last[1].track_ids, last[3])
    frame = ident.mode.assess(obs, ident.frame_no + 1, 0.0, ident.memory, ident.clock)
    ident.rules.newcomers_unproven(frame, ident.memory, ident.frame_scale)
    assert 4 not in ident.memory.companions  # within window_frames of the loss
    assert {TALL, TWIN} <= ident.memory.companions  # beside the target for 40 frames
