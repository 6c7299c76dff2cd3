"""LiDAR ranges against walls and legs; base kinematics, odometry and collisions, through lockstep."""

from __future__ import annotations

import math

import numpy as np
from sim_util import scenario_dict, standing, world_of

from bench.lockstep import LockstepRunner
from common import keys
from common import messages as m
from common.frames import FRAME
from robot_side.sim.people import leg_circles


def _beam(scan, angle_deg: float) -> float:
    i = int(round((math.radians(angle_deg) - scan.angle_min) / scan.angle_increment)) % len(scan.ranges)
    return float(scan.ranges[i])


def test_lidar_ranges_to_the_corridor_walls_and_nothing_beyond_range():
    world = world_of(scenario_dict([standing("A", 25.0, 7.3)]), "sim.noise=false")  # robot at (10, 7.3) facing +x
    scan = world.scan(5)
    assert scan.range_min == 0.15 and scan.range_max == 12.0 and len(scan.ranges) == 720
    assert abs(_beam(scan, 90.0) - 1.1) < 5e-4  # north wall y = 8.4
    assert abs(_beam(scan, -90.0) - 1.1) < 5e-4  # south wall y = 6.2
    assert abs(_beam(scan, 45.0) - 1.1 * math.sqrt(2)) < 5e-4
    assert math.isinf(_beam(scan, 0.0))  # the person is 15 m away, the glass 21.5 m: beyond 12 m
    assert math.isinf(_beam(scan, 180.0))  # the west glass is 13 m away


def test_lidar_sees_the_two_legs_of_a_person_and_the_gap_between_them():
    world = world_of(scenario_dict([standing("A", 12.0, 7.3, yaw_deg=180.0)]), "sim.noise=false")
    scan = world.scan(5)
    ang = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
    near = np.abs(np.degrees(ang)) < 6.0
    r = np.asarray(scan.ranges)[near]
    hit = np.isfinite(r)
    assert hit.sum() >= 2 and not hit.all()  # two legs, a gap between them (and around them)
    _, radii = leg_circles(world.looks, world.states(), world.cfg.sim.lidar_height_m)  # the shins at that height
    assert abs(r[hit].min() - (2.0 - radii.max())) < 0.01  # the front of a lower leg, 2 m ahead
    assert 0.04 < radii.min() and radii.max() < 0.07
    # Noise on: the same seed gives the same scans; ranges scatter by about a percent.
    a = world_of(scenario_dict([standing("A", 25.0, 7.3)]), seed=4).scan(9)
    b = world_of(scenario_dict([standing("A", 25.0, 7.3)]), seed=4).scan(9)
    assert np.array_equal(a.ranges, b.ranges) and abs(_beam(a, 90.0) - 1.1) < 0.05


class _Twist:
    """Scripted stage: a constant cmd_vel on every frame."""

    name = "twist"
    inputs = (FRAME,)
    outputs = (keys.CMD_VEL,)

    def __init__(self, vx: float, wz: float, until_s: float = 1e9) -> None:
        self.vx, self.wz, self.until_ns = vx, wz, None
        self.until_s = until_s
        self.start_ns = None

    def handle(self, topic, msg, now_ns):
        self.start_ns = self.start_ns or now_ns
        if (now_ns - self.start_ns) / 1e9 > self.until_s:
            return ()
        return [(keys.CMD_VEL, m.twist(self.vx, self.wz))]


def test_a_constant_twist_traces_the_expected_arc_and_odometry_follows():
    data = scenario_dict([standing("A", 25.0, 7.3)], robot=(3.5, 3.0, 0.0))  # open floor of the lab
    world = world_of(data, "sim.noise=false", "base.accel_linear=20", "base.accel_angular=50",
                     "safety.accel_linear=20", "safety.accel_angular=50")
    runner = LockstepRunner(world.cfg, [_Twist(0.25, 0.25)], world=world)
    runner.run(seconds=4.0)
    r = world.robot
    # Radius vx/wz = 1 m about (3.5, 4.0); the heading grows at 0.25 rad/s after the first frame's command.
    assert abs(math.hypot(r.x - 3.5, r.y - 4.0) - 1.0) < 0.01
    driven_s = 4.0 - 1.0 / world.cfg.camera.fps
    assert abs(r.yaw - 0.25 * driven_s) < 0.03
    assert abs(r.travelled_m - 0.25 * driven_s) < 0.02
    odom = r.odom()
    assert abs(odom.x - (r.x - 3.5)) < 1e-9 and abs(odom.y - (r.y - 3.0)) < 1e-9 and r.collisions == []


def test_driving_into_a_wall_is_a_reported_collision_and_the_robot_stops_at_it():
    data = scenario_dict([standing("A", 25.0, 7.3)], robot=(3.5, 3.0, 0.0))
    world = world_of(data, "sim.noise=false")
    LockstepRunner(world.cfg, [_Twist(0.8, 0.0)], world=world).run(seconds=6.0)
    r = world.robot
    assert [c.what for c in r.collisions] == ["wall"]
    assert 7.0 - r.radius_m - 0.05 < r.x < 7.0 - r.radius_m + 1e-9  # at the lab's east wall x = 7, not through it
    assert r.vx == 0.0


def test_the_watchdog_stops_the_sim_base_when_commands_stop():
    data = scenario_dict([standing("A", 25.0, 7.3)], robot=(1.0, 3.0, 0.0))
    world = world_of(data, "sim.noise=false")
    runner = LockstepRunner(world.cfg, [_Twist(0.5, 0.0, until_s=1.0)], world=world)
    runner.run(seconds=1.5)
    x_after = world.robot.x
    runner.run(seconds=2.0)
    assert world.robot.vx == 0.0 and abs(world.robot.x - x_after) < 0.05  # stopped within the 0.3 s watchdog
    assert runner.safety.stops >= 1


def _ray_segments_numpy(origin, dirs, segs, usable=None):
    """The (rays × segments) numpy formulas the compiled ray cast does per ray: the reference."""
    p, e = segs[:, :2], segs[:, 2:] - segs[:, :2]
    dx, dy = dirs[:, 0:1], dirs[:, 1:2]
    denom = dx * e[None, :, 1] - dy * e[None, :, 0]
    w = p - origin
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / denom
        s = (w[None, :, 0] * dy - w[None, :, 1] * dx) / denom
    ok = (np.abs(denom) > 1e-12) & (t > 1e-9) & (s >= 0.0) & (s <= 1.0)
    if usable is not None:
        ok &= usable
    t = np.where(ok, t, np.inf)
    idx = np.argmin(t, axis=1)
    rows = np.arange(len(dirs))
    best = t[rows, idx]
    hit = np.isfinite(best)
    return best, np.where(hit, idx, -1), np.where(hit, s[rows, idx] * np.hypot(e[idx, 0], e[idx, 1]), 0.0)


def test_the_compiled_ray_cast_gives_the_numpy_formulas_hits_to_the_bit():
    from robot_side.sim.floorplan import floor_plan, ray_segments

    segs = floor_plan("paper_fig9").segments
    rng = np.random.default_rng(7)
    for trial in range(40):
        origin = rng.uniform([-2.0, 0.0], [30.0, 8.0])
        dirs = rng.normal(size=(int(rng.integers(1, 400)), 2)) * rng.uniform(0.1, 3.0)
        if trial % 4 == 0:
            dirs[:, 1] = 0.0  # rays along the corridor: parallel to its walls
        usable = rng.random((len(dirs), len(segs))) < 0.7 if trial % 2 else None
        got, want = ray_segments(origin, dirs, segs, usable), _ray_segments_numpy(origin, dirs, segs, usable)
        for g, w in zip(got, want):
            assert np.array_equal(g, w)
    # And it does hit: a ray north from the corridor meets its north wall 1.1 m away, 2 m along some segment.
    t, seg, along = ray_segments(np.array([10.0, 7.3]), np.array([[0.0, 1.0]]), segs)
    assert abs(t[0] - 1.1) < 1e-9 and seg[0] >= 0 and along[0] > 0
