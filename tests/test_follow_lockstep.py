"""End to end in lockstep: the simulated robot follows its target through the short scenario, with
perception and control on the workstation and on the robot, images JPEG/compressedDepth on the link.

short_follow: the target (blue, 175 cm) walks 8 m down the corridor past two volunteers in the same
shirt (185 cm left, 173 cm right) while a woman crosses between robot and target.
"""

from __future__ import annotations

import pytest

from bench.follow import follow_config, lockstep_follow
from common import keys

PLACEMENTS = ("workstation", "robot")


@pytest.fixture(scope="module")
def runs():
    return {p: lockstep_follow(follow_config(scenario="short_follow", placement=p), encode=True) for p in PLACEMENTS}


@pytest.mark.parametrize("placement", PLACEMENTS)
def test_the_robot_follows_the_true_target_to_the_destination(runs, placement: str) -> None:
    run = runs[placement]
    row = run.row
    assert row.success, row.reason
    # The oracle misses people as SSDLite does on these frames (docs/sim.md): this run names someone else in
    # 1 frame and tracks 0.970 of them (0 and 0.997 with the old, near-perfect oracle).
    assert row.wrong <= 0.01 * row.N           # hardly ever names anyone else
    assert row.rate >= 0.95 and row.N >= 250   # 30 fps from selection to the target's arrival
    # Closed up to the follow distance (2 m, kept to the body the depth sees; final_distance_m is centre to centre).
    assert row.collisions == 0 and row.final_distance_m < 2.3
    target = run.evaluator.last_truth.people[run.evaluator.last_truth.target_id]
    assert run.evaluator.last_truth.robot_x < target.x  # behind the target, not past it
    assert run.perception.selections == 1 and run.control.state.name == "following"


def test_placement_moves_the_stages_not_the_result(runs) -> None:
    ws, robot = runs["workstation"], runs["robot"]
    assert ws.row.as_dict() | {"fps": 0, "sim_ms": 0} == robot.row.as_dict() | {"fps": 0, "sim_ms": 0}


def test_with_perception_on_the_robot_no_image_crosses_the_network(runs) -> None:
    ws, robot = runs["workstation"].runner.link.bytes, runs["robot"].runner.link.bytes
    up = "robot→workstation"
    assert ws[(up, keys.COLOR.name)] > 0 and ws[(up, keys.DEPTH.name)] > 0
    assert {name for (_d, name) in robot} == {keys.TARGET.name, keys.DETECTIONS.name, keys.ODOM.name}
    assert runs["robot"].bytes_crossed() * 50 < runs["workstation"].bytes_crossed()


def test_a_run_whose_detector_sees_nobody_says_so_instead_of_a_bare_never_selected() -> None:
    blind = lockstep_follow(follow_config(scenario="short_follow", overrides=["oracle.miss_rate=1.0"]), max_s=2.0)
    reason = blind.row.reason
    assert not blind.row.success and reason.startswith("never selected: no person detected in 60 frames"), reason
    detectable = int(reason.split("the target was detectable in ")[1].split(")")[0])
    assert detectable > 50  # the target stood in plain view: the detector is what failed
