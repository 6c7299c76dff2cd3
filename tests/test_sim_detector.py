"""The packaged detector sees the simulator's people; the detector-in-the-sim bench matches boxes as it says."""

from __future__ import annotations

import numpy as np
from sim_util import scenario_dict, standing, world_of

from bench import sim_detector
from common.config import load_config
from common.config.perception import DetectorSection
from workstation_side.detection import make_detector


def test_the_packaged_detector_finds_the_person_standing_three_metres_ahead():
    detector = make_detector(DetectorSection())
    for yaw in (0.0, 180.0):  # seen from behind (followed) and from the front
        f = world_of(scenario_dict([standing("A", 13.0, 7.3, yaw_deg=yaw)]), seed=3).render(1)
        p = f.truth.people[0]
        truth = np.array([p.u_min, p.v_min, p.u_max, p.v_max])
        found = detector.detect(f.color)
        iou = sim_detector.box_iou(truth, found.boxes) if len(found.boxes) else np.zeros(1)
        assert len(found.boxes) and iou.max() >= 0.5, (yaw, found.boxes, truth)
        assert found.scores[int(np.argmax(iou))] >= 0.5, (yaw, found.scores)


def test_the_bench_matches_one_to_one_and_ignores_people_it_does_not_count():
    cfg = load_config(None)
    # Two people: A 3 m ahead (counted), B 8 m ahead (detectable, but beyond the 6 m the bench counts).
    f = world_of(scenario_dict([standing("A", 13.0, 7.1), standing("B", 18.0, 7.6)]), "sim.noise=false").render(1)
    a, b = f.truth.people
    box_a = np.array([a.u_min, a.v_min, a.u_max, a.v_max])
    box_b = np.array([b.u_min, b.v_min, b.u_max, b.v_max])
    stray = np.array([10.0, 10.0, 60.0, 150.0])
    tally = sim_detector.Tally()
    sim_detector.judge(f.truth, np.array([box_a, box_a + 2.0, box_b, stray]), cfg, "test", 0, 6.0, tally)
    counted = tally.counted()
    assert [p.distance_m for p in counted] == [a.distance_m] and counted[0].found
    assert tally.true_positives == 1
    assert tally.false_positives == 2  # the duplicate of A and the stray box; the box on B is neither
    assert tally.precision == 1 / 3 and tally.recall == 1.0
