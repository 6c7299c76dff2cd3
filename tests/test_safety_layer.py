"""The safety layer's decisions, on a hand-driven clock with LaserScans built like the driver builds them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common import messages as m
from common.config.robot import SafetySection
from robot_side.safety.layer import SafetyLayer
from robot_side.safety.zones import Pose2D, check_zones

CFG = SafetySection(watchdog_s=0.3, footprint_front_m=0.25, footprint_rear_m=0.25, footprint_width_m=0.5,
                    zone_margin_m=0.05, stop_zone_m=0.5, slow_zone_m=1.0, slow_speed=0.25, scan_timeout_s=0.5,
                    accel_linear=1.0, decel_linear=2.0, accel_angular=3.0)
BEAMS = 360


def scan_with(points: list[tuple[float, float]], *, mount: Pose2D = Pose2D()) -> object:
    """A full LaserScan (1° beams from -π) seeing only these points (x, y in the base frame), +inf elsewhere."""
    ranges = np.full(BEAMS, np.inf, dtype=np.float32)
    inc = 2 * math.pi / BEAMS
    for x, y in points:
        dx, dy = x - mount.x, y - mount.y
        beam = int(round((math.atan2(dy, dx) - mount.yaw + math.pi) / inc)) % BEAMS
        ranges[beam] = math.hypot(dx, dy)
    return m.laser_scan(0, "laser", angle_min=-math.pi, angle_increment=inc, ranges=ranges, range_min=0.15,
                        range_max=12.0)


def test_zones_ahead_and_behind_worked_out_by_hand():
    def zc(x, y, d):
        return check_zones(np.array([x]), np.array([y]), d, CFG)

    assert zc(0.25 + 0.4, 0.0, +1).in_stop  # 0.4 m beyond the front edge: stop zone (0.5 m)
    slow = zc(0.25 + 0.8, 0.1, +1)
    assert slow.in_slow and not slow.in_stop and slow.clearance_m == pytest.approx(0.8)
    assert not zc(0.25 + 0.4, 0.31, +1).in_slow  # beside the zone (half width 0.25 + 0.05)
    assert not zc(0.25 + 1.2, 0.0, +1).in_slow  # beyond the slow-down zone
    assert not zc(0.1, 0.0, +1).in_slow  # inside the footprint: the robot itself
    assert not zc(0.65, 0.0, -1).in_slow and zc(-0.65, 0.0, -1).in_stop  # reversing looks behind
    assert not zc(0.65, 0.0, 0).in_slow  # turning in place checks nothing


def test_acceleration_limits_shape_the_command():
    s = SafetyLayer(CFG)
    s.on_cmd_vel(1.0, 1.0, 0.0)
    s.decide(0.0)
    d = s.decide(0.1)  # 0.1 s at 1 m/s² and 3 rad/s²
    assert (d.vx, d.wz) == pytest.approx((0.1, 0.3))
    s.on_cmd_vel(1.0, 1.0, 0.15)
    assert s.decide(0.3).vx == pytest.approx(0.2)  # a late tick is counted as 0.1 s at most
    s.on_cmd_vel(0.0, 0.0, 0.35)
    assert s.decide(0.4).vx == pytest.approx(0.0)  # slowing down at 2 m/s² takes the 0.2 m/s off in 0.1 s
    assert s.decide(0.4).wz == pytest.approx(0.6 - 0.3)


def test_watchdog_stops_and_reports():
    s = SafetyLayer(CFG)
    assert s.decide(0.0).stop_reason == "watchdog: no cmd_vel yet"
    s.on_cmd_vel(0.2, 0.0, 1.0)
    assert not s.decide(1.1).stopped
    d = s.decide(1.4)
    assert d.stopped and d.stop_reason == "watchdog: no cmd_vel for 0.40 s (limit 0.30 s)"
    assert s.stops == 1 and s.counts["watchdog"] == 1
    assert s.status().message == d.stop_reason and s.status().level == 1


def test_obstacle_ahead_stops_forward_motion_but_not_turning_in_place():
    s = SafetyLayer(CFG, lidar_mount=Pose2D(0.1, 0.0, 0.0))
    changes = []
    s.on_change = changes.append
    assert s.decide(0.0).stop_reason == "lidar: no scan yet"
    s.on_scan(scan_with([(3.0, 0.0)], mount=Pose2D(0.1, 0.0, 0.0)), 0.0)
    s.on_cmd_vel(0.5, 0.4, 0.0)
    for t in np.arange(0.0, 0.6, 0.02):  # ramp up to 0.5 m/s
        s.on_scan(scan_with([(3.0, 0.0)], mount=Pose2D(0.1, 0.0, 0.0)), t)
        s.on_cmd_vel(0.5, 0.4, t)
        d = s.decide(t)
    assert d.vx == pytest.approx(0.5) and not d.limits
    s.on_scan(scan_with([(0.25 + 0.4, 0.05)], mount=Pose2D(0.1, 0.0, 0.0)), 0.6)
    d = s.decide(0.6)
    assert d.vx == 0.0 and d.wz == pytest.approx(0.4) and not d.stopped
    assert d.limits == ("lidar stop zone: obstacle 0.40 m ahead (turning in place allowed)",)
    assert changes[-1] is d and s.status().message == d.limits[0]
    s.on_cmd_vel(-0.2, 0.0, 0.62)
    assert s.decide(0.62).vx < 0  # backing away is allowed
    s.on_cmd_vel(0.5, 0.0, 0.64)
    for t in np.arange(0.64, 1.2, 0.02):
        s.on_scan(scan_with([(0.25 + 0.8, 0.0)], mount=Pose2D(0.1, 0.0, 0.0)), t)  # the obstacle backed off to 0.8 m
        s.on_cmd_vel(0.5, 0.0, t)
        d = s.decide(t)
    assert d.vx == pytest.approx(0.25) and d.limits[0].startswith("lidar slow zone: obstacle 0.80 m ahead")
    assert s.decide(1.8).stop_reason.startswith("lidar: no scan for 0.62 s")
    assert s.counts["lidar_stop"] == 1 and s.counts["lidar_slow"] == 1 and s.counts["lidar_blind"] == 2


def test_partial_scans_update_only_what_they_measured():
    s = SafetyLayer(CFG, lidar_mount=Pose2D())
    s.on_scan(scan_with([(0.6, 0.0)]), 0.0)
    arc = scan_with([(0.0, 2.0)])  # an arc on the left: NaN ahead means "not measured", not "clear"
    arc.ranges[:] = np.where(np.arange(BEAMS) > 250, arc.ranges, np.nan)
    s.on_scan(arc, 0.1)
    s.on_cmd_vel(0.3, 0.0, 0.1)
    s.decide(0.1)
    assert s.decide(0.2).limits[0].startswith("lidar stop zone")
    assert not [lim for lim in s.decide(0.7).limits if "stop" in lim]  # the return from t=0 is too old now


def test_estop_latches_until_released_and_then_needs_a_fresh_command():
    s = SafetyLayer(CFG)
    s.on_cmd_vel(0.3, 0.0, 0.0)
    assert not s.decide(0.0).stopped
    s.on_estop(True, 0.05, "topic")
    for t in (0.1, 0.2, 0.3):
        s.on_cmd_vel(0.3, 0.0, t)  # commands keep coming: still stopped
        assert s.decide(t).stop_reason.startswith("e-stop engaged by topic")
    s.on_estop(True, 0.35, "joystick")  # engaging again changes nothing
    assert s.estop.source == "topic" and s.estop.engagements == 1
    s.on_estop(False, 0.4, "topic")
    assert s.decide(0.4).stop_reason == "watchdog: no cmd_vel yet"  # the command before the release does not count
    s.on_cmd_vel(0.3, 0.0, 0.45)
    assert not s.decide(0.45).stopped
    assert s.counts["estop"] == 1


def test_configs_robot_toml_documents_both_devices_and_bad_zone_sizes_are_refused():
    from pathlib import Path

    from common.config import load_config
    from common.errors import ConfigError

    cfg = load_config(Path(__file__).resolve().parent.parent / "configs" / "robot.toml")
    assert (cfg.base.kind, cfg.lidar.kind) == ("roboclaw", "rplidar")
    assert 0x80 <= cfg.roboclaw.address <= 0x87 and cfg.roboclaw.serial_timeout_s > 0
    with pytest.raises(ConfigError, match="slow_zone_m"):
        load_config(None, overrides=["safety.stop_zone_m=0.8", "safety.slow_zone_m=0.5"])
    with pytest.raises(ConfigError, match="roboclaw.address"):
        load_config(None, overrides=["roboclaw.address=0x90"])
    with pytest.raises(ConfigError, match="lidar.kind"):
        load_config(None, overrides=['lidar.kind="hokuyo"'])


def test_rep_117_readings_never_clear_an_obstacle_the_sensor_cannot_see():
    """A return in the stop zone, then that beam reads NaN (not measured), -inf or below range_min (too close):
    no return, so the obstacle stays and forward motion stays stopped; +inf ("nothing within range") clears it.
    A remembered return closer than a later scan's range_min is not cleared by that scan's +inf."""
    s = SafetyLayer(CFG, lidar_mount=Pose2D())
    ahead = (0.25 + 0.4, 0.0)  # 0.4 m beyond the front edge: stop zone
    s.on_scan(scan_with([ahead]), 0.0)
    s.on_cmd_vel(0.3, 0.0, 0.0)
    s.decide(0.0)  # the ramp starts
    assert s.decide(0.05).limits[0].startswith("lidar stop zone")
    beam = int(np.argmin(np.abs(np.asarray(scan_with([ahead]).ranges) - 0.65)))
    for t, reading in ((0.1, np.nan), (0.2, -np.inf), (0.3, 0.05), (0.35, 0.0), (0.4, -0.0)):
        scan = scan_with([])
        scan.ranges[beam] = reading
        s.on_scan(scan, t)
        s.on_cmd_vel(0.3, 0.0, t)
        d = s.decide(t)
        assert d.vx == 0.0 and d.limits[0].startswith("lidar stop zone"), (reading, d)
    s.on_scan(scan_with([]), 0.45)  # +inf on that beam: nothing within range, it is gone
    s.on_cmd_vel(0.3, 0.0, 0.45)
    assert not s.decide(0.45).limits
    near = scan_with([ahead])
    near.range_min = 0.1
    s.on_scan(near, 0.5)
    far_sighted = scan_with([])
    far_sighted.range_min = 1.0  # this scan cannot see closer than 1 m: its +inf says nothing about 0.65 m
    s.on_scan(far_sighted, 0.55)
    s.on_cmd_vel(0.3, 0.0, 0.55)
    assert s.decide(0.55).limits[0].startswith("lidar stop zone")
