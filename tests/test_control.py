"""The follow controller: distance keeping, turning, limits and ramps, losing the target and searching,
the distance without depth, the trail round a corner, and when it speaks at all."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common import keys
from common import messages as m
from common.camera import CameraModel
from common.config import load_config
from common.finite import scan_problem
from workstation_side.control import FollowController
from workstation_side.control.free_space import ScanPoints
from workstation_side.control.geometry import distance_from_box
from workstation_side.control.trail import Pose, Trail
from workstation_side.perception.messages import STATES

CFG = load_config(None)
C = CFG.control
CAM = CameraModel.from_config(CFG.camera)


def target(distance: float = 3.0, angle_deg: float = 0.0, *, state: str = "tracking", track: int = 1,
           box=(280.0, 190.0, 360.0, 480.0), height_m: float = 1.75, epoch: int = 7, stamp_s: float = 0.0):
    return m.msg_class(m.TARGET_STATE)(
        header=m.header(int(stamp_s * 1e9)), frame=1, state=STATES[state], track_id=track if state in ("training", "tracking") else -1,
        u_min=box[0], v_min=box[1], u_max=box[2], v_max=box[3], distance_m=distance,
        angle_rad=math.radians(angle_deg), confidence=0.9, people=[], target_height_m=height_m, frames_lost=0,
        selection_epoch=epoch, predicted=False)


def odom(x: float = 0.0, y: float = 0.0, yaw: float = 0.0, stamp_s: float = 0.0):
    return m.odometry(int(stamp_s * 1e9), "odom", "base_link", x, y, yaw, 0.0, 0.0)


class Clock:
    """Feeds a controller messages on a simulated clock; keeps its commands."""

    def __init__(self, ctl: FollowController | None = None) -> None:
        self.ctl = ctl or FollowController(CFG)
        self.t = 0.0
        self.sent: list[tuple[float, float, float]] = []

    def feed(self, msg, topic=keys.TARGET, dt: float = 1 / 30):
        self.t += dt
        msg.header.stamp = m.stamp(int(self.t * 1e9))  # the controller's clock is the stamps
        for _topic, tw in self.ctl.handle(topic, msg, int(self.t * 1e9)):
            self.sent.append((self.t, tw.linear.x, tw.angular.z))
        return self.sent[-1] if self.sent else None

    def hold(self, msg, seconds: float, topic=keys.TARGET, dt: float = 1 / 30):
        for _ in range(round(seconds / dt)):
            last = self.feed(msg, topic, dt)
        return last


def test_it_keeps_the_following_distance() -> None:
    c = Clock()
    _, v, w = c.hold(target(3.0), 3.0)
    assert v == pytest.approx(C.max_linear) and w == 0.0  # 1.7 m too far → gain 1/s asks 1.7 m/s, capped
    _, v, _ = c.hold(target(C.follow_distance_m + 0.4), 2.0)
    assert v == pytest.approx(C.distance_gain * 0.4)
    _, v, _ = c.hold(target(C.follow_distance_m), 2.0)
    assert v == pytest.approx(0.0)
    _, v, _ = c.hold(target(0.8), 1.0)
    assert v == 0.0  # nearer than the distance: stands (max_reverse = 0), never backs into anyone


def test_it_turns_toward_the_target_and_slows_down_while_it_is_to_the_side() -> None:
    c = Clock()
    near = C.follow_distance_m + 1.0
    _, v, w = c.hold(target(near, +10.0), 2.0)
    assert w == pytest.approx(C.angle_gain * math.radians(10.0 - C.angle_deadband_deg))  # left is positive
    assert v == pytest.approx(C.distance_gain * 1.0 * (1 - 10.0 / C.slow_turn_deg))
    _, v, w = c.hold(target(near, -10.0), 2.0)
    assert w == pytest.approx(-C.angle_gain * math.radians(10.0 - C.angle_deadband_deg))
    _, v, w = c.hold(target(near, -0.5), 2.0)
    assert w == 0.0 and v == pytest.approx(1.0 - 0.5 / C.slow_turn_deg)  # dead band: box jitter does not steer
    _, v, w = c.hold(target(near, 50.0), 2.0)
    assert w == pytest.approx(C.max_angular) and v == 0.0  # turn in place first when it is far to the side


def test_commands_rise_at_the_configured_acceleration() -> None:
    c = Clock()
    c.feed(target(5.0, 40.0))  # first command: from rest, nothing to ramp over yet
    for _ in range(10):
        c.feed(target(5.0, 0.0), dt=0.05)
    speeds = np.array([v for _t, v, _w in c.sent])
    turns = np.array([w for _t, _v, w in c.sent])
    assert np.allclose(np.diff(speeds[1:]), C.accel_linear * 0.05)
    assert abs(turns[1]) <= C.accel_angular * 0.05 + 1e-9


def test_a_lost_target_stops_the_robot_then_it_turns_toward_where_it_was_last_seen() -> None:
    c = Clock()
    c.hold(target(3.0, -15.0), 3.0)
    lost = target(math.nan, state="lost")
    seen = c.t
    c.hold(lost, C.lost_coast_s - 0.05)
    assert c.ctl.state.name == "following"  # a few frames' miss: still steering
    c.hold(lost, 1.5)
    after = [(t - seen, v, w) for t, v, w in c.sent if t > seen + C.lost_coast_s + 0.01]
    speeds = [v for _dt, v, _w in after]
    assert speeds == sorted(speeds, reverse=True) and speeds[-1] == 0.0  # down at the deceleration limit
    assert all(v == 0.0 for dt, v, _w in after if dt > C.lost_coast_s + 1.0 / C.decel_linear + 0.05)
    turns = [abs(w) for dt, _v, w in after if dt < C.search_delay_s - 0.04]
    assert turns == sorted(turns, reverse=True)  # it stops turning too, a moment, before the search turn
    _, v, w = c.sent[-1]
    assert v == 0.0 and w == pytest.approx(-C.search_rate)  # last seen 15° right: turns right
    c.hold(lost, C.search_max_s)
    assert c.ctl.state.name == "idle" and c.sent[-1][1:] == (0.0, 0.0)
    _, v, w = c.hold(target(3.0, 0.0), 1.0)
    assert c.ctl.state.name == "following" and v > 0.5  # found again: follows again


def test_without_depth_it_drives_on_the_distance_from_the_box_and_the_learnt_height() -> None:
    k = CAM.intrinsics
    top = k.cy - k.fy * (1.75 - 1.47) / 3.0      # head top of a 1.75 m person 3 m ahead; feet below the image
    assert distance_from_box(CAM, (280, top, 360, 480), 1.75) == pytest.approx(3.0, abs=1e-6)
    top5, bottom5 = k.cy - k.fy * 0.28 / 5.0, k.cy + k.fy * 1.47 / 5.0   # 5 m away: feet in view
    assert distance_from_box(CAM, (300, top5, 330, bottom5), 1.75) == pytest.approx(5.0, abs=1e-6)
    assert math.isnan(distance_from_box(CAM, (280, top, 360, 480), math.nan))   # height not learnt yet
    assert math.isnan(distance_from_box(CAM, (280, 0.0, 360, 480), 1.75))       # head cut off
    c = Clock()
    _, v, _ = c.hold(target(math.nan, box=(280.0, top, 360.0, 480.0)), 3.0)
    assert v == pytest.approx(1.0) and c.ctl.estimated > 0  # 3.0 m estimated: full speed, as with depth


def test_it_speaks_only_while_following_and_keeps_the_watchdog_fed_on_odometry() -> None:
    c = Clock()
    c.hold(target(3.0, state="waiting"), 1.0)
    c.hold(odom(), 1.0, topic=keys.ODOM, dt=0.05)
    assert c.sent == []  # nothing selected: not in command (someone may be driving by hand)
    c.hold(target(3.0), 0.5)
    n = len(c.sent)
    c.t += 0.01
    c.ctl.handle(keys.TARGET, target(3.0, stamp_s=c.t), int(c.t * 1e9))  # perception keeps going ...
    c.hold(odom(), 0.2, topic=keys.ODOM, dt=0.05)  # ... and odometry alone also gets a command out
    assert len(c.sent) - n >= 4
    c.hold(odom(), 1.0, topic=keys.ODOM, dt=0.05)  # perception went silent: idle after target_timeout_s
    assert c.ctl.state.name == "idle" and c.sent[-1][1:] == (0.0, 0.0)
    before = len(c.sent)
    c.hold(odom(), 1.0, topic=keys.ODOM, dt=0.05)
    assert len(c.sent) == before  # one zero, then silence


def test_the_trail_leads_round_the_corner_not_through_the_wall() -> None:
    trail = Trail(spacing_m=0.25)
    for x in np.arange(0.5, 2.01, 0.05):       # the target walked east to (2, 0) ...
        trail.add(float(x), 0.0)
    for y in np.arange(0.05, 2.01, 0.05):      # ... then turned north to (2, 2)
        trail.add(2.0, float(y))
    robot = Pose(0.0, 0.0, 0.0)
    assert robot.bearing(*trail.last) == pytest.approx(math.pi / 4)  # the target itself: 45° left
    aim = trail.aim(robot, 0.8)
    assert aim[1] == 0.0 and 0.8 <= aim[0] < 1.1                     # the trail: straight on to the corner
    assert 3.8 < trail.length_from(robot) <= 4.0  # along the trail (the corner cut by < spacing), not 2.83 m
    trail.prune(Pose(1.6, 0.0, 0.0))
    assert trail.points[0][0] >= 1.6 - 1e-9                           # what the robot passed is forgotten
    trail.prune(Pose(2.0, 0.6, math.pi / 2))
    assert trail.points[0] == pytest.approx((2.0, 0.6), abs=0.26) and trail.points[0][0] == 2.0


def test_a_sighting_that_would_make_the_target_jump_is_not_used() -> None:
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    c.hold(target(2.0), 0.5)  # a standing target (no odometry after the first: the robot's pose stays)
    n = len(c.ctl.trail.points)
    c.feed(target(4.0))  # 2 m further in 1/30 s: a wall behind a half-hidden person
    assert c.ctl.outliers == 1 and len(c.ctl.trail.points) == n and c.ctl.sight(c.t).distance_m == pytest.approx(2.0)


def test_a_perception_stall_mid_search_resumes_the_search_not_idle() -> None:
    c = Clock()
    c.hold(target(3.0, -15.0), 1.0)
    lost = target(math.nan, state="lost")
    c.hold(lost, 1.0)
    assert c.ctl.state.name == "searching"
    c.hold(odom(), C.target_timeout_s + 0.3, topic=keys.ODOM, dt=0.05)  # perception stalls (a loaded host)
    assert c.ctl.state.name == "idle"
    _, v, w = c.hold(lost, 0.5)  # it speaks again, the target still lost: search on, do not stand idle
    assert c.ctl.state.name == "searching" and w == pytest.approx(-C.search_rate)


def test_at_the_last_sighting_it_goes_on_where_the_target_walked_then_turns_the_way_it_left_the_view() -> None:
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    for k in range(19):  # the target walks right across the robot's front, 2 m ahead, at 1 m/s
        y = -k / 30.0
        c.feed(target(2.0, math.degrees(math.atan2(y, 2.0))))
    c.hold(target(math.nan, state="lost"), C.coast_walking_s + C.search_delay_s + 0.1)  # past following its walk
    assert c.ctl.state.name == "searching"
    # The robot has reached where the target was last seen, facing the way it walked; nobody there: on the way
    # it was walking (out of a door, round a corner, the wall hides it), 2 m on, at the pace it walked (1 m/s).
    c.feed(odom(2.0, -0.5, -math.pi / 2), topic=keys.ODOM, dt=0.1)
    _, v, w = c.hold(target(math.nan, state="lost"), 0.5)
    assert v == pytest.approx(1.0, rel=0.05) and abs(w) < 0.05
    c.feed(odom(2.0, -2.6, -math.pi / 2), topic=keys.ODOM, dt=0.1)  # there, and nobody either
    _, v, w = c.hold(target(math.nan, state="lost"), 0.5)
    assert v == 0.0 and w == pytest.approx(-C.search_rate)  # it left the view on the right: turn right
    _, v, w = c.hold(target(math.nan, state="lost"), 3.0)
    assert w == pytest.approx(-C.search_rate)  # and on, until found or the search times out


def test_where_the_target_walked_is_given_up_when_the_robot_cannot_get_there() -> None:
    """A wall or the safety layer may keep the robot from the point the target walked toward: it goes on for
    as long as that takes at the search speed (and a second), then turns."""
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    for k in range(19):
        c.feed(target(2.0, math.degrees(math.atan2(-k / 30.0, 2.0))))
    c.hold(target(math.nan, state="lost"), C.coast_walking_s + C.search_delay_s + 0.1)
    c.feed(odom(2.0, -0.5, -math.pi / 2), topic=keys.ODOM, dt=0.1)
    _, v, _w = c.hold(target(math.nan, state="lost"), 1.0)
    assert v > 0.0  # on its way, but it never gets there (odometry says it stands)
    _, v, w = c.hold(target(math.nan, state="lost"), 2.1 / C.search_speed + 1.0)
    assert v == 0.0 and w == pytest.approx(-C.search_rate)


def test_lost_mid_image_it_turns_toward_where_the_target_was_walking_not_the_side_it_was_seen_on() -> None:
    # Through a door and round into a corridor: the target, a little left of the image centre, walks off to
    # the right and is hidden by the wall mid-image, never reaching the side of the view.
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    for k in range(19):  # 2 m ahead, from 0.8 m left of centre toward the right at 1 m/s
        left = 0.8 - k / 30.0
        c.feed(target(2.0, math.degrees(math.atan2(left, 2.0))))
    assert math.degrees(c.ctl.sight(c.t).left_view_rad) > 5.0  # last seen left of centre
    c.hold(target(math.nan, state="lost"), C.coast_walking_s + C.search_delay_s + 0.1)
    c.feed(odom(2.0, 0.2, 0.0), topic=keys.ODOM, dt=0.1)  # where it was last seen, facing as before
    _, v, w = c.hold(target(math.nan, state="lost"), 0.5)
    assert v == 0.0 and w == pytest.approx(-C.search_rate)  # it was walking to the right: turn right toward it
    c.feed(odom(2.0, -1.8, -math.radians(120.0)), topic=keys.ODOM, dt=0.1)  # where it walked to, turned past
    _, v, w = c.hold(target(math.nan, state="lost"), 1.0)
    assert w == pytest.approx(-C.search_rate)  # the turn chosen once: on the same way, not back and forth


def test_a_target_hidden_while_walking_is_followed_on_where_its_walk_leads_for_a_while() -> None:
    """Someone passing in front hides the walking target: the robot keeps its distance on the target's walk (it
    would stop and fall behind, and a crosser planned round a robot at its distance walks into it), then, after
    coast_walking_s, searches."""

    def walk(c: Clock, hidden_s: float) -> list[tuple[str, float, float]]:
        out, x = [], 0.0
        for k in range(int((2.0 + hidden_s) * 30)):  # the robot at the target's pace 1 m/s, the target 2.5 m ahead
            x += 1.0 / 30
            c.feed(odom(x, 0.0, 0.0, stamp_s=c.t), topic=keys.ODOM, dt=0.0)
            msg = target(2.5, 0.0, stamp_s=c.t) if k < 60 else target(math.nan, state="lost", stamp_s=c.t)
            _, v, w = c.feed(msg, dt=1 / 30)
            out.append((c.ctl.state.name, v, w))
        return out[60:]

    hidden = walk(Clock(), C.coast_walking_s + 1.0)
    coasting = hidden[:int(C.coast_walking_s * 30) - 3]
    assert all(state == "following" and v > 0.8 and abs(w) < 0.05 for state, v, w in coasting)
    assert hidden[-1][0] == "searching"
    # Without it the robot searches at once: along the trail to the last sighting (at the target's pace), there to
    # stop and look, not keeping its distance on the walk.
    stops = walk(Clock(FollowController(load_config(None, overrides=["control.coast_walking_s=0"]))), 1.0)
    assert stops[-1][0] == "searching"


def test_blocked_on_its_way_to_the_last_sighting_it_turns_to_look_instead() -> None:
    """Someone standing where the target was last seen (or a wall): the safety layer holds the robot, which comes
    no nearer; after a while it turns to look instead of pushing on until the search times out."""
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    c.hold(target(3.0, 20.0), 1.0)  # standing 3 m ahead, to the left
    c.hold(target(math.nan, state="lost"), C.search_delay_s + 0.2)
    _, v, _w = c.hold(target(math.nan, state="lost"), 0.5)
    assert v > 0.0  # on its way along the trail; odometry says it does not move
    _, v, w = c.hold(target(math.nan, state="lost"), 2.5)
    assert v == 0.0 and w == pytest.approx(C.search_rate)  # turns (toward the side it was seen on)


def test_a_target_that_stood_still_when_lost_gives_no_walking_direction() -> None:
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    c.hold(target(2.0, 12.0), 1.0)
    assert math.isnan(c.ctl.sight(c.t).walking_to_rad)


@pytest.mark.parametrize("walking", [1.0, 0.0])
def test_the_trail_is_searched_at_the_pace_the_target_walked_it(walking: float) -> None:
    """A target that walked on out of sight (through a door, round the corner) walks on: the robot goes along its
    trail at the target's pace (here 1 m/s, twice the search speed), not creeping, or it reaches the corner
    with the target far down the corridor; one that stood when it was lost, at the search speed."""
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    for k in range(30):  # 4 m ahead, walking away at ``walking`` m/s
        c.feed(target(4.0 + walking * k / 30.0, 0.0))
    while c.ctl.state.name != "searching":  # lost (the walker followed on its walk for a while first)
        c.feed(target(math.nan, state="lost"))
    _, v, _w = c.hold(target(math.nan, state="lost"), 0.5)  # the last sighting is ahead, along the trail
    assert v == pytest.approx(max(C.search_speed, walking), rel=0.05)


def scan_of(walls: list[tuple[tuple[float, float], tuple[float, float]]], pose: Pose, beams: int = 360):
    """The LaserScan a LiDAR at the base origin sees of wall segments ((x0, y0), (x1, y1)), odometry frame."""
    a = pose.yaw - math.pi + 2 * math.pi * np.arange(beams) / beams
    d = np.column_stack((np.cos(a), np.sin(a)))
    ranges = np.full(beams, np.inf)
    for (x0, y0), (x1, y1) in walls:
        e = np.array([x1 - x0, y1 - y0])
        w = np.array([x0 - pose.x, y0 - pose.y])
        den = d[:, 0] * -e[1] + d[:, 1] * e[0]  # solve pose + r d = wall start + s e
        with np.errstate(divide="ignore", invalid="ignore"):
            r = (w[0] * -e[1] + w[1] * e[0]) / den
            s = (d[:, 0] * w[1] - d[:, 1] * w[0]) / den
        hit = (np.abs(den) > 1e-12) & (r > 0) & (s >= 0) & (s <= 1)
        ranges[hit] = np.minimum(ranges[hit], r[hit])
    return m.laser_scan(0, "laser", angle_min=-math.pi, angle_increment=2 * math.pi / beams, ranges=ranges,
                        range_min=0.15, range_max=12.0)


def lose_walker() -> Clock:
    """A target walking across the robot's front, 2 m ahead, at 1 m/s (south and a little west), lost; searching."""
    c = Clock()
    c.feed(odom(), topic=keys.ODOM)
    heading = math.radians(-100.0)
    for k in range(19):
        x, y = 2.0 + math.cos(heading) * k / 30.0, math.sin(heading) * k / 30.0
        c.feed(target(math.hypot(x, y), math.degrees(math.atan2(y, x))))
    c.hold(target(math.nan, state="lost"), C.coast_walking_s + C.search_delay_s + 0.1)
    assert c.ctl.state.name == "searching"
    return c


@pytest.mark.parametrize("wall_ahead_m", [0.7, 3.0])
def test_a_walk_on_into_a_wall_stops_asking_to_drive_there_and_turns_to_where_the_target_can_be(
        wall_ahead_m: float) -> None:
    """Out of a door the target's walk leads into the corridor's far wall: it turned along it. Where the scan shows
    the way closed inside the stop zone (the safety layer holds the robot there for as long as the walk-on lasts)
    the walk-on stops asking to drive, and then the robot turns toward where the target can be by now: along the
    wall the way that is open (here left: a wall closes the right), not the side its walk pointed to."""
    c = lose_walker()
    robot = Pose(2.0, -0.5, -math.pi / 2)  # where it was last seen, facing the way it walked
    south = -0.5 - wall_ahead_m
    walls = [((-3.0, south), (8.0, south)), ((1.2, south), (1.2, 1.0))]  # ahead, and closing the right
    lost = target(math.nan, state="lost")
    for _ in range(round(1.0 / 0.05)):  # odometry and scans at 20 Hz, the robot held where it is
        c.feed(odom(robot.x, robot.y, robot.yaw), topic=keys.ODOM, dt=0.0)
        c.feed(scan_of(walls, robot), topic=keys.SCAN, dt=0.0)
        c.feed(lost, dt=0.05)
    _, v, w = c.sent[-1]
    if wall_ahead_m > 1.0:  # the way on is open: on toward where it was walking, at its pace
        assert v == pytest.approx(1.0, rel=0.05) and not c.ctl.sight(c.t).way_on_closed
        return
    assert c.ctl.sight(c.t).way_on_closed
    assert v == 0.0 and c.ctl.state.name == "searching"  # it stopped asking to drive into the wall within a second
    for _ in range(round(2.5 / 0.05)):  # the walk-on's time runs out: it turns toward where the target can be
        c.feed(odom(robot.x, robot.y, robot.yaw), topic=keys.ODOM, dt=0.0)
        c.feed(scan_of(walls, robot), topic=keys.SCAN, dt=0.0)
        c.feed(lost, dt=0.05)
    _, v, w = c.sent[-1]
    assert v == 0.0 and w == pytest.approx(C.search_rate)  # left, along the wall, where the way is open
    without = lose_walker()  # the same without a scan: on into the wall (odometry says it stands), then right
    without.feed(odom(robot.x, robot.y, robot.yaw), topic=keys.ODOM, dt=0.0)
    _, v, _w = without.hold(lost, 1.0)
    assert v > 0.5
    _, v, w = without.hold(lost, C.search_blocked_s + 0.5)
    assert v == 0.0 and w == pytest.approx(-C.search_rate)


def test_the_scan_is_placed_in_the_odometry_frame_and_only_returns_block_the_way() -> None:
    """REP 117: ±inf and NaN are no return (they promise nothing, and block nothing); a return is placed from the
    robot's pose when it was measured and the LiDAR's mount; a scan whose geometry is not finite is refused."""
    points = ScanPoints(Pose(0.1, 0.0, 0.0))  # mounted 0.1 m ahead of the base origin
    ranges = np.array([np.nan, 1.0, np.inf, -np.inf])  # behind, right, ahead, left of the LiDAR
    scan = m.laser_scan(0, "laser", angle_min=-math.pi, angle_increment=math.pi / 2, ranges=ranges,
                        range_min=0.15, range_max=12.0)
    assert points.update(scan, Pose(2.0, 1.0, math.pi / 2), 5.0)  # the robot at (2, 1) facing +y
    assert points.xy == pytest.approx(np.array([[3.0, 1.1]]))  # the one return: 1 m to the robot's right (+x)
    assert points.free_m(2.0, 1.1, 0.0, 0.3) == pytest.approx(1.0) and points.free_m(2.0, 1.1, math.pi, 0.3) == math.inf
    assert points.fresh(5.4, 0.5) and not points.fresh(5.6, 0.5)
    scan.angle_increment = math.nan
    assert not points.update(scan, Pose(0.0, 0.0, 0.0), 6.0) and points.stamp_s == 5.0


ANY_FLOAT = st.one_of(st.sampled_from([math.nan, -math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, 3.4e38, -3.4e38]),
                      st.floats(allow_nan=True, allow_infinity=True, width=32), st.floats(-20.0, 20.0, width=32))
SCAN = st.tuples(st.lists(ANY_FLOAT, min_size=0, max_size=64),  # ranges
                 st.one_of(st.just((-math.pi, 2 * math.pi / 64, 0.15, 12.0)),
                           st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT, ANY_FLOAT)))  # angle_min, increment, range limits
SEARCHING = lose_walker()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scans=st.lists(SCAN, min_size=1, max_size=12), poses=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5),
                                                                                 st.floats(-4, 4)), min_size=1))
def test_whatever_the_scan_holds_the_search_commands_stay_finite_and_within_limits(scans, poses) -> None:
    """The scan is a new input to control: ranges are any float32 REP 117 may or may not allow (NaN, ±inf, below
    range_min, huge), the geometry any float (a scan whose geometry is not finite is refused and counted). Whatever
    arrives, every command is finite and within the controller's limits."""
    c = copy.deepcopy(SEARCHING)
    sent, refused = len(c.sent), c.ctl.free.bad_scans
    lost = target(math.nan, state="lost")
    bad = 0
    for k, (ranges, (a0, inc, rmin, rmax)) in enumerate(scans):
        x, y, yaw = poses[k % len(poses)]
        c.feed(odom(x, y, yaw), topic=keys.ODOM, dt=0.0)
        with np.errstate(over="ignore"):  # a value beyond float32 is +-inf on the wire, as it is here
            scan = m.laser_scan(0, "laser", angle_min=a0, angle_increment=inc, ranges=np.array(ranges, dtype=np.float64),
                                range_min=rmin, range_max=rmax)
        bad += scan_problem(scan) is not None
        c.feed(scan, topic=keys.SCAN, dt=0.0)
        c.feed(lost, dt=0.05)
    assert c.ctl.free.bad_scans - refused == bad
    assert len(c.sent) > sent
    for _t, v, w in c.sent[sent:]:
        assert math.isfinite(v) and math.isfinite(w)
        assert -C.max_reverse - 1e-9 <= v <= C.max_linear + 1e-9 and abs(w) <= C.max_angular + 1e-9
