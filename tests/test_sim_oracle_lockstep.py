"""The oracle detector's noise, and the lockstep runner's determinism with stages on the bus."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np
import pytest
from sim_util import scenario_dict, standing, world_of

from bench.evaluation import detectable
from bench.lockstep import LockstepRunner
from common import keys
from common import messages as m
from common.config import load_config
from common.config.sim import OracleSection
from common.frames import FRAME
from robot_side.sim.body import torso_shape
from workstation_side.detection.oracle import OracleDetector, TruthMatcher, side_cut_recall, width_share


def _truth(*people, frame: int = 1, seed: int = 3):
    P = m.msg_class("heeler_msgs/msg/SimPerson")
    ps = [P(id=i, u_min=b[0], v_min=b[1], u_max=b[2], v_max=b[3], visibility=vis, height_m=1.75, distance_m=d,
            x=0.0, y=0.0, yaw=0.0, top_m=1.75, full_u_min=0.0, full_v_min=0.0, full_u_max=0.0, full_v_max=0.0,
            in_image=1.0, speed_mps=0.0, walked_m=0.0, role="", name=str(i)) for i, (b, vis, d) in enumerate(people)]
    return m.msg_class(m.SIM_TRUTH)(
        header=m.header(5_000_000_000 + frame), frame=frame, target_id=0, robot_x=0.0, robot_y=0.0, robot_yaw=0.0,
        people=ps, sim_time_s=0.0, scenario="t", seed=seed, goal_x_min=0.0, goal_y_min=0.0, goal_x_max=1.0,
        goal_y_max=1.0, target_path_m=1.0, target_walked_m=0.0, robot_travelled_m=0.0, collisions=0, last_collision="")


BOX = (270.0, 190.0, 370.0, 470.0)


def test_noise_free_oracle_returns_the_truth_boxes_and_ids():
    quiet = OracleSection(jitter=0.0, miss_rate=0.0, miss_occlusion=0.0, false_positive_rate=0.0, border_miss=0.0,
                          side_cut_share_50=0.0)
    det = OracleDetector(quiet).detect(_truth((BOX, 1.0, 3.0), ((10.0, 10.0, 40.0, 90.0), 0.9, 5.0)))
    assert np.array_equal(det.boxes, np.array([BOX, (10.0, 10.0, 40.0, 90.0)]))
    assert list(det.truth_ids) == [0, 1] and np.all((det.scores > 0.5) & (det.scores < 1.0))
    hidden = OracleDetector(quiet).detect(_truth((BOX, 0.05, 3.0), (BOX, 1.0, 12.0)))  # occluded; too far
    assert len(hidden) == 0


def test_oracle_noise_jitters_misses_with_occlusion_and_adds_false_positives_repeatably():
    # The figures below are for these settings (the defaults are fitted to SSDLite and change with it).
    cfg = OracleSection(false_positive_rate=0.5, miss_rate=0.01, miss_occlusion=0.6, jitter=0.02, miss_near_per_m=0.0)
    det = OracleDetector(cfg)
    frames = [det.detect(_truth((BOX, 1.0, 3.0), (BOX, 0.45, 3.0), frame=f)) for f in range(400)]
    found = np.array([[i in d.truth_ids for i in (0, 1)] for d in frames]).mean(axis=0)
    assert found[0] > 0.95 and 0.5 < found[1] < 0.9  # misses grow with occlusion
    edges = np.array([d.boxes[list(d.truth_ids).index(0)] for d in frames if 0 in d.truth_ids]) - BOX
    assert 0.7 * 0.02 * 280 < edges.std() < 1.3 * 0.02 * 280  # jitter: 2 % of the box height per edge
    fps = sum(int((d.truth_ids == -1).sum()) for d in frames) / len(frames)
    assert 0.35 < fps < 0.65
    again = det.detect(_truth((BOX, 1.0, 3.0), (BOX, 0.45, 3.0), frame=7))
    assert np.array_equal(again.boxes, frames[7].boxes)  # noise of a frame depends only on (seed, frame)


def _cut_at_right(share: float, frame: int):
    """One person 100 px wide whose unclipped box runs past the image's right side but for ``share`` of it."""
    u0 = 640.0 - 100.0 * share
    truth = _truth(((u0, 190.0, 640.0, 470.0), 1.0, 3.0), frame=frame)
    p = truth.people[0]
    p.full_u_min, p.full_v_min, p.full_u_max, p.full_v_max = u0, 190.0, u0 + 100.0, 470.0
    return truth


def test_a_person_cut_by_the_image_side_is_found_as_often_as_the_real_detector_finds_them():
    cfg = OracleSection()
    det = OracleDetector(cfg)
    frames = 800
    for share in (0.15, 0.35, 0.5, 0.65, 0.9):
        found = np.mean([0 in det.detect(_cut_at_right(share, f)).truth_ids for f in range(frames)])
        expected = (1.0 - cfg.miss_rate) * side_cut_recall(share, cfg)
        assert abs(found - expected) <= 4 * np.sqrt(expected * (1 - expected) / frames) + 0.01, (share, found, expected)
    # The calibration's shape (bench/truncation.py, SSDLite on TUD-Stadtmitte): no sliver, half at half, most above.
    assert side_cut_recall(0.15, cfg) < 0.02 and 0.4 < side_cut_recall(0.5, cfg) < 0.65 and side_cut_recall(0.8, cfg) > 0.95
    assert side_cut_recall(0.1, OracleSection(side_cut_share_50=0.0)) == 1.0  # the switch to turn it off
    assert width_share(_cut_at_right(0.3, 1).people[0], 640) == pytest.approx(0.3)


def test_the_evaluator_does_not_expect_the_target_named_while_only_a_sliver_of_them_is_in_view():
    cfg = OracleSection()
    assert not detectable(_cut_at_right(0.3, 1).people[0], cfg)
    assert detectable(_cut_at_right(0.6, 1).people[0], cfg)
    assert detectable(_truth((BOX, 1.0, 3.0)).people[0], cfg)  # no unclipped box in the truth: not cut


def test_truth_matcher_pairs_a_frame_with_the_nearest_truth_within_tolerance():
    tm = TruthMatcher(tolerance_s=0.01)
    for f in (1, 2, 3):
        tm.add(dataclasses.replace(_truth(frame=f), header=m.header(f * 33_000_000)))
    assert tm.match(2 * 33_000_000 + 400_000).frame == 2
    assert tm.match(10 * 33_000_000) is None


class _Recorder:
    """Stage: hashes frames and keeps the oracle's detections, and steers a little."""

    name = "recorder"
    inputs = (FRAME, keys.SIM_TRUTH)
    outputs = (keys.CMD_VEL,)

    def __init__(self, cfg) -> None:
        self.oracle = OracleDetector(cfg.oracle)
        self.hash = hashlib.sha256()
        self.detections: list = []
        self.truth_stamps: list[int] = []
        self.frame_stamps: list[int] = []

    def handle(self, topic, msg, now_ns):
        if topic.name == keys.SIM_TRUTH.name:
            self.truth_stamps.append(m.stamp_ns(msg.header.stamp))
            self.detections.append(self.oracle.detect(msg).boxes.round(3).tolist())
            return ()
        self.frame_stamps.append(msg.stamp_ns)
        self.hash.update(msg.color.tobytes())
        self.hash.update(msg.depth.tobytes())
        return [(keys.CMD_VEL, m.twist(0.3, 0.1 * np.sin(now_ns / 1e9)))]


def _lockstep(seed: int):
    cfg = load_config(None, overrides=[f"sim.seed={seed}"])
    rec = _Recorder(cfg)
    runner = LockstepRunner(cfg, [rec])
    res = runner.run(frames=15)
    return rec, runner, res


def test_lockstep_is_deterministic_for_a_seed_and_frames_share_stamps_with_truth():
    (a, ra, res), (b, rb, _), (c, _, _) = _lockstep(11), _lockstep(11), _lockstep(12)
    assert res.frames == 15 and abs(res.sim_s - 0.5) < 1e-9
    assert a.hash.hexdigest() == b.hash.hexdigest() and a.detections == b.detections
    assert ra.world.pose() == rb.world.pose() and ra.world.pose() != (0.9, 0.6, 0.0)
    assert a.hash.hexdigest() != c.hash.hexdigest()
    assert a.truth_stamps == a.frame_stamps  # one clock: truth and frame have the same stamp
    assert np.allclose(np.diff(a.frame_stamps), 1e9 / 30, atol=1)


def test_lockstep_with_encoded_streams_pairs_them_back_into_frames():
    from common.frames import FramePairer

    world = world_of(scenario_dict([standing("A", 13.0, 7.3)]), "sim.noise=false")
    got = []

    class Sink:
        name, inputs, outputs = "sink", (FRAME,), ()

        def handle(self, topic, frame, now_ns):
            got.append(frame)
            return ()

    LockstepRunner(world.cfg, [FramePairer(), Sink()], world=world, encode=True).run(frames=3)
    assert len(got) == 3 and got[0].depth is not None and got[0].color.shape == (480, 640, 3)
    look = world.looks[0]  # lossless depth: the back of the torso 3 m ahead, at row 300's height (1.12 m)
    shape = torso_shape(look.height_m, look.proportions)
    fy = 240.0 / np.tan(np.radians(49.5 / 2))
    back_mm = 1000.0 * (3.0 - np.interp(1.47 - (300 - 239.5) * 3.0 / fy, np.linspace(shape.bottom_m, shape.top_m,
                                                                                      len(shape.half_depth)),
                                        shape.half_depth))
    assert abs(int(got[0].depth[300, 320]) - back_mm) < 10


def test_an_oracle_only_run_renders_no_images_and_its_truth_is_the_same():
    cfg = load_config(None, overrides=["sim.seed=5"])

    class Boxes:
        name, outputs = "boxes", ()

        def __init__(self, *inputs) -> None:
            self.inputs, self.truths = inputs, []

        def handle(self, topic, msg, now_ns):
            if topic.name == keys.SIM_TRUTH.name:
                self.truths.append(msg)
            return ()

    only, framed = Boxes(keys.SIM_TRUTH), Boxes(keys.SIM_TRUTH, FRAME)
    bare = LockstepRunner(cfg, [only])
    bare.run(frames=12)
    full = LockstepRunner(cfg, [framed])
    full.run(frames=12)
    assert bare.images == (False, False) and bare.last_frame.color is None and bare.last_frame.depth_mm is None
    assert full.images == (True, True) and full.last_frame.color.shape == (480, 640, 3)
    assert only.truths == framed.truths and any(p.u_max > p.u_min for p in only.truths[-1].people)


def test_what_a_far_host_is_handed_by_reference_is_what_the_wire_would_carry():
    from bench.follow import follow_config, lockstep_follow

    run = lockstep_follow(follow_config(scenario="short_follow", seed=2), max_s=1.0)
    truth, link = run.evaluator.last_truth, run.runner.link
    assert link.messages[("robot→workstation", keys.SIM_TRUTH.name)] == run.result.frames
    assert link.messages[("robot→workstation", keys.ODOM.name)] > 0 and not link.bytes  # nothing needed coding
    assert m.decode(m.encode(truth), m.SIM_TRUTH) == truth  # float32 fields already hold float32 values
    assert truth.people[truth.target_id].visibility > 0.5
    # The scan crosses by reference too (control takes it): built wire-exact, CDR gives it back unchanged.
    scan = m.laser_scan(7, "laser", angle_min=-math.pi, angle_increment=2 * math.pi / 720,
                        ranges=np.linspace(0.1, 12.0, 720), scan_time=0.1, range_min=0.15, range_max=12.0)
    back_scan = m.decode(m.encode(scan), m.LASER_SCAN)
    scalars = ("angle_min", "angle_max", "angle_increment", "time_increment", "scan_time", "range_min", "range_max")
    assert all(getattr(back_scan, k) == getattr(scan, k) for k in scalars) and back_scan.header == scan.header
    assert np.array_equal(back_scan.ranges, scan.ranges) and np.array_equal(back_scan.intensities, scan.intensities)
    odom = m.odometry(5, "odom", "base_link", 0.1, 0.2, 0.3, 0.4, 0.5)
    back = m.decode(m.encode(odom), m.ODOMETRY)
    assert m.cdr_exact(m.ODOMETRY) and back.pose.pose == odom.pose.pose and back.twist.twist == odom.twist.twist
    assert np.array_equal(back.pose.covariance, odom.pose.covariance) and back.header == odom.header
    target = m.msg_class(m.TARGET_STATE)(header=m.header(5), frame=1, state=2, track_id=3, u_min=0.1, v_min=0.2,
                                         u_max=0.3, v_max=0.4, distance_m=1.1, angle_rad=0.1, confidence=0.7,
                                         people=[], target_height_m=1.7, frames_lost=0, selection_epoch=0,
                                         predicted=False)
    assert not m.cdr_exact(m.TARGET_STATE) and m.decode(m.encode(target), m.TARGET_STATE).u_min != 0.1


def test_a_walk_is_the_piecewise_linear_path_smoothed_exactly_as_numpy_computes_it():
    """Walk.at in Python floats gives np.interp's and ndarray.mean's numbers to the bit (runs reproduce)."""
    import math

    from robot_side.sim.people import SMOOTH_S, Walk
    from robot_side.sim.scenario import load_scenario, scenario_names

    def numpy_at(w: Walk, t: float) -> tuple:
        tt = t + SMOOTH_S
        xs, ys = np.interp(tt, w.t, w.x), np.interp(tt, w.t, w.y)
        vx, vy = (xs[-1] - xs[0]) / (tt[-1] - tt[0]), (ys[-1] - ys[0]) / (tt[-1] - tt[0])
        speed = math.hypot(vx, vy)
        k = int(np.searchsorted(w.t, t, side="right")) - 1
        heading = math.atan2(vy, vx) if speed > 0.08 else float(w.heading_knots[max(0, min(k, len(w.t) - 1))])
        return float(xs.mean()), float(ys.mean()), heading, speed, float(np.interp(t, w.t, w.s))

    checked = 0
    for name in scenario_names():
        scenario = load_scenario(name)
        for person in scenario.people:
            w = Walk(person)
            knots = np.concatenate([w.t, w.t - 0.35, w.t + 0.175])  # window edges on knots: the exact cases
            for t in np.concatenate([np.arange(-0.5, scenario.spec.duration_s + 1.0, 0.37), knots]).tolist():
                assert w.at(t) == numpy_at(w, t), (name, person.name, t)
                checked += 1
    assert checked > 2000
