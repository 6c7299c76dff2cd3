"""The perception stage on rendered frames: selection by pixel, by track, "nearest", auto-select, clear,
the resume it owes the robot's link guard, and a run with the real ONNX detector."""

from __future__ import annotations

import numpy as np
import pytest
from sim_util import scenario_dict, standing, world_of

from bench.evaluation import box_iou
from bench.follow import follow_config, lockstep_follow
from bench.lockstep import LockstepRunner
from common import keys
from common import messages as m
from workstation_side.perception import PerceptionStage
from workstation_side.perception.messages import state_name
from workstation_side.perception.stage import CLEAR, NEAREST, PIXEL

QUIET = ["oracle.jitter=0.0", "oracle.miss_rate=0.0", "oracle.false_positive_rate=0.0", "oracle.border_miss=0.0",
         "oracle.miss_near_per_m=0.0",
         "oracle.side_cut_share_50=0.0", 'detector.kind="oracle"']


def trio(*extra: str):
    """A (175 cm) 3 m straight ahead, B (185 cm) 2 m ahead on the left, C (173 cm) 4.5 m ahead on the right."""
    people = [standing("A", 13.0, 7.3), standing("B", 12.0, 7.9, height_cm=185.0),
              standing("C", 14.5, 6.8, height_cm=173.0)]
    return world_of(scenario_dict(people), *QUIET, *extra)


class Rig:
    """The perception stage alone on a still world, its outputs collected."""

    def __init__(self, world) -> None:
        self.stage = PerceptionStage(world.cfg)
        self.runner = LockstepRunner(world.cfg, [self.stage], world=world)
        self.targets: list = []
        self.resumes: list = []
        self.runner.bus.tap(keys.TARGET, self.targets.append)
        self.runner.bus.tap(keys.RESUME, self.resumes.append)

    def frames(self, n: int):
        self.runner.run(frames=n)
        return self.targets[-1]

    def select(self, mode: int, *, u: int = 0, v: int = 0, track_id: int = -1):
        self.runner.bus.publish(keys.SELECT, m.msg_class(m.SELECT_TARGET)(header=m.header(0), mode=mode, u=u, v=v,
                                                                          track_id=track_id))
        return self.frames(1)

    def truth_box(self, name: str) -> np.ndarray:
        p = next(p for p in self.runner.last_frame.truth.people if p.name == name)
        return np.array([p.u_min, p.v_min, p.u_max, p.v_max])


def _box(msg) -> np.ndarray:
    return np.array([msg.u_min, msg.v_min, msg.u_max, msg.v_max])


def test_selection_by_pixel_picks_the_person_under_that_pixel_and_resumes_the_robot() -> None:
    rig = Rig(trio())
    assert state_name(rig.frames(5)) == "waiting" and not rig.resumes  # tracks confirmed; nobody selected yet
    for name in ("B", "C", "A"):
        b = rig.truth_box(name)
        u, v = int((b[0] + b[2]) / 2), int(b[1] + 0.3 * (b[3] - b[1]))  # on the chest
        msg = rig.select(PIXEL, u=u, v=v)
        assert state_name(msg) == "training"
        assert box_iou(_box(msg), rig.truth_box(name)[None])[0] > 0.9, name
        others = [p for p in msg.people if not p.is_target]
        assert len(others) == 2 and sum(p.is_target for p in msg.people) == 1
        assert rig.resumes[-1].reason == m.RESUME_SELECTED and rig.resumes[-1].track_id == msg.track_id
    epochs = [r.epoch for r in rig.resumes]
    assert len(epochs) == 3 and len(set(epochs)) == 3  # each selection its own epoch: the robot accepts each
    assert rig.targets[-1].selection_epoch == epochs[-1]


def test_a_pixel_on_nobody_is_refused_and_the_target_stays() -> None:
    rig = Rig(trio())
    rig.frames(5)
    b = rig.truth_box("A")
    rig.select(PIXEL, u=int((b[0] + b[2]) / 2), v=int((b[1] + b[3]) / 2))
    msg = rig.select(PIXEL, u=2, v=2)  # the ceiling
    assert rig.stage.selection.errors == 0  # tried again on the next frames first
    msg = rig.frames(rig.stage.pcfg.select_retry_frames)
    assert rig.stage.selection.errors == 1 and len(rig.resumes) == 1
    assert state_name(msg) == "training" and box_iou(_box(msg), b[None])[0] > 0.9


def test_a_click_on_a_frame_without_that_persons_box_is_applied_on_the_next_that_has_it() -> None:
    """The operator clicks on someone they saw; the frame the click lands on may lack the box (a detector
    miss, or a track not yet confirmed, as here on the first frame)."""
    rig = Rig(trio("tracker.min_hits=3"))
    rig.frames(1)
    b = rig.truth_box("A")
    msg = rig.select(PIXEL, u=int((b[0] + b[2]) / 2), v=int(b[1] + 0.3 * (b[3] - b[1])))
    assert not msg.people and state_name(msg) == "waiting"  # the click's frame: no confirmed track yet
    msg = rig.frames(1)
    assert state_name(msg) == "training" and box_iou(_box(msg), b[None])[0] > 0.9
    assert rig.stage.selection.errors == 0 and [r.reason for r in rig.resumes] == [m.RESUME_SELECTED]


def test_nearest_asked_while_nobody_is_tracked_yet_is_applied_once_someone_is() -> None:
    rig = Rig(trio("tracker.min_hits=3"))
    msg = rig.select(NEAREST)  # the first frame: no confirmed track yet
    assert not msg.people and state_name(msg) == "waiting"
    msg = rig.frames(2)
    assert state_name(msg) == "training" and box_iou(_box(msg), rig.truth_box("A")[None])[0] > 0.9
    assert rig.stage.selection.errors == 0


def test_nearest_picks_the_nearest_person_near_the_image_centre_and_clear_forgets_it() -> None:
    rig = Rig(trio())
    rig.frames(5)
    msg = rig.select(NEAREST)
    # B is nearer (2 m) but 17° to the left, outside the central half of the image; A is 3 m straight ahead.
    assert box_iou(_box(msg), rig.truth_box("A")[None])[0] > 0.9
    assert state_name(rig.select(CLEAR)) == "waiting"


def test_auto_select_takes_the_nearest_central_person_once_steady() -> None:
    world = trio('perception.auto_select="nearest"', "perception.auto_select_frames=4")
    rig = Rig(world)
    states = [state_name(rig.frames(1)) for _ in range(8)]
    # Tracks are confirmed on their min_hits-th frame; the candidate of that frame and the 3 after is selected
    # on the last of the 4.
    chosen = world.cfg.tracker.min_hits + 4 - 1
    assert states[:chosen - 1] == ["waiting"] * (chosen - 1) and states[chosen - 1] == "training"
    assert box_iou(_box(rig.targets[-1]), rig.truth_box("A")[None])[0] > 0.9
    assert [r.reason for r in rig.resumes] == [m.RESUME_SELECTED]


def test_after_a_gap_in_the_frames_the_target_tracked_again_is_a_reconfirmation() -> None:
    """A lost link stops frames and latches the robot; perception owes it a Resume once it sees the target again."""
    rig = Rig(trio('perception.auto_select="nearest"', "perception.auto_select_frames=4"))
    assert wait_state(rig, "tracking", 60)
    selected = [r for r in rig.resumes if r.reason == m.RESUME_SELECTED]
    assert len(selected) == 1 and len(rig.resumes) == 1  # tracking on, no re-confirmation without a gap

    def unseen(frames: int) -> None:  # the world goes on; perception gets nothing (the link is down)
        handle, rig.stage.handle = rig.stage.handle, lambda *_a: ()
        rig.runner.run(frames=frames)
        rig.stage.handle = handle

    unseen(9)  # 0.3 s at 30 fps: shorter than reconfirm_gap_s (0.5 s)
    rig.frames(10)
    assert len(rig.resumes) == 1
    unseen(20)  # 0.67 s
    assert state_name(rig.frames(1)) == "tracking"
    assert [r.reason for r in rig.resumes] == [m.RESUME_SELECTED, m.RESUME_RECONFIRMED]
    again = rig.resumes[-1]
    assert again.epoch > selected[0].epoch and again.track_id == rig.targets[-1].track_id
    rig.frames(10)
    assert len(rig.resumes) == 2  # once per gap, never every frame


def wait_state(rig: Rig, name: str, frames: int) -> bool:
    return any(state_name(rig.frames(1)) == name for _ in range(frames))


def test_target_state_carries_every_persons_features_for_a_viewer() -> None:
    rig = Rig(trio())
    rig.frames(5)
    b = rig.truth_box("A")
    rig.select(PIXEL, u=int((b[0] + b[2]) / 2), v=int((b[1] + b[3]) / 2))
    msg = rig.frames(12)  # past training
    assert state_name(msg) == "tracking" and 0.5 < msg.confidence <= 1.0
    target = next(p for p in msg.people if p.is_target)
    assert target.height_m == pytest.approx(1.75, abs=0.05) and msg.target_height_m == pytest.approx(1.75, abs=0.05)
    assert msg.distance_m == pytest.approx(3.0 - 0.115, abs=0.05)  # forward depth of the back of the torso
    assert all(0.0 <= f <= 1.0 for f in (target.color, target.height))
    if rig.stage.cfg.identifier.mode == "paper":  # the identity mode has no location or IoU feature: NaN
        assert all(0.0 <= f <= 1.0 for f in (target.location, target.iou))
    else:
        assert np.isnan(target.location) and np.isnan(target.iou)
    b_person = max(msg.people, key=lambda p: p.u_max - p.u_min)  # B, the nearest, is the biggest box
    assert b_person.height < 0.7 and b_person.score < target.score  # 185 cm: 10 cm off


def test_a_run_with_the_onnx_detector_completes_and_reports() -> None:
    """Rendered figures may not be detected by a COCO model: the pipeline must run and report all the same."""
    cfg = follow_config(scenario="short_follow", detector="ssdlite")
    run = lockstep_follow(cfg, max_s=2.0)
    assert run.result.frames == 60 and run.perception.timing.frames == 60
    assert run.perception.timing.fps > 5.0           # the real model ran on every frame
    assert len(run.evaluator.records) == run.row.N  # frames judged once a target was selected (maybe none)
    assert run.row.reason                           # a row with its verdict, whatever it is
