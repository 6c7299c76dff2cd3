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
