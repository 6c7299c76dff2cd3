"""The follow controller's clock is the robot's stamps, not when messages arrive (common/clock.py).

A loaded workstation gets frames late and unevenly, and a slowed-down simulator runs its
world slower than the wall clock: neither may change what the controller makes of the target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common import keys
from common import messages as m
from common.clock import StampTime
from common.config import load_config
from tests.test_control import target
from workstation_side.control import FollowController

CFG = load_config(None)
C = CFG.control
NS = 1_000_000_000


def _odom(stamp_s: float, x: float = 0.0):
    return m.odometry(int(stamp_s * NS), "odom", "base_link", x, 0.0, 0.0, 0.0, 0.0)


def _walking_target_speed(arrival_jitter_s: float, seed: int) -> float:
    """A target walking away at 1.2 m/s seen at 10 fps (stamps exact), each verdict arriving 0.05 s plus up to
    ``arrival_jitter_s`` late, odometry at 20 Hz; the controller's estimate of its speed after 3 s."""
    rng = np.random.default_rng(seed)
    ctl = FollowController(CFG)
    events = [(t + 0.01, keys.ODOM, _odom(t)) for t in np.arange(0.0, 3.0, 0.05)]
    for k in range(30):
        stamp = k * 0.1
        events.append((stamp + 0.05 + rng.uniform(0.0, arrival_jitter_s), keys.TARGET,
                       target(2.0 + 1.2 * stamp, stamp_s=stamp)))
    for arrived, topic, msg in sorted(events, key=lambda e: e[0]):
        ctl.handle(topic, msg, int(arrived * NS))
    return ctl.sight(ctl.clock.now_ns / NS).target_speed


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_target_walks_as_fast_whatever_the_delivery_took(seed: int) -> None:
    on_time = _walking_target_speed(0.0, seed)
    late = _walking_target_speed(0.25, seed)  # a loaded host: up to 0.3 s late, out of step with the frames
    assert on_time == pytest.approx(1.2, rel=0.02)
    assert late == pytest.approx(1.2, rel=0.02), late  # timed by arrival: 1.02, 1.37, 1.03 m/s on these seeds


def test_a_search_runs_on_the_stamps_of_a_world_slowed_to_a_quarter() -> None:
    """The world (frames and odometry) moves at a quarter of the wall clock: the search ends after search_max_s
    of world time, not of waiting."""
    ctl = FollowController(CFG)
    rate = 0.25  # world seconds per wall second
    wall = 0.0

    def feed(topic, msg) -> None:
        ctl.handle(topic, msg, int(wall * NS))

    world = 0.0
    for _ in range(20):  # following, then the target is gone from view (tracked, not seen: lost)
        feed(keys.TARGET, target(3.0, stamp_s=world))
        world += 0.1
        wall += 0.1 / rate
    lost_at = world
    while world - lost_at < C.search_max_s - 0.5:
        feed(keys.TARGET, target(state="lost", stamp_s=world))
        feed(keys.ODOM, _odom(world + 0.05))
        world += 0.1
        wall += 0.1 / rate
    assert wall - 0.0 > 2 * C.search_max_s  # long past search_max_s by the wall clock ...
    assert ctl.state.name == "searching"     # ... still searching: the world has not had its time
    while world - lost_at < C.search_max_s + 0.5:
        feed(keys.TARGET, target(state="lost", stamp_s=world))
        world += 0.1
        wall += 0.1 / rate
    assert ctl.state.name == "idle"


def test_perception_silent_for_target_timeout_s_of_the_robots_stamps_stops_it() -> None:
    """Odometry goes on (stamped), verdicts stop: idle, and a zero command, after target_timeout_s of stamps —
    however fast or slowly those stamps arrive."""
    ctl = FollowController(CFG)
    for k in range(20):
        ctl.handle(keys.TARGET, target(3.0, stamp_s=k * 0.1), int(k * 0.1 * NS))
    last_verdict = 1.9
    sent = []
    t = last_verdict
    while t < last_verdict + C.target_timeout_s - 0.05:  # arrivals 10x slower than the stamps
        t += 0.05
        sent += ctl.handle(keys.ODOM, _odom(t), int(t * 10 * NS))
    assert ctl.state.name == "following" and sent[-1][1].linear.x > 0
    t += 0.1
    sent += ctl.handle(keys.ODOM, _odom(t), int(t * 10 * NS))
    assert ctl.state.name == "idle"
    assert (sent[-1][1].linear.x, sent[-1][1].angular.z) == (0.0, 0.0)


def test_a_late_verdict_is_judged_as_old_as_its_frame() -> None:
    """A verdict arriving 0.6 s after its frame, while odometry says the robot's time moved on: perception is
    behind by more than target_timeout_s, so the controller does not drive on it."""
    ctl = FollowController(CFG)
    for k in range(10):
        ctl.handle(keys.ODOM, _odom(k * 0.05), 0)
    out = ctl.handle(keys.TARGET, target(3.0, stamp_s=0.45 - C.target_timeout_s - 0.1), 0)
    assert ctl.state.name == "idle" and list(out) == []


def test_a_clock_that_starts_over_forgets_the_old_runs_times() -> None:
    ctl = FollowController(CFG)
    for k in range(10):
        ctl.handle(keys.TARGET, target(3.0, stamp_s=1000.0 + k * 0.1), 0)
    assert ctl.state.name == "following"
    ctl.handle(keys.ODOM, _odom(1.0), 0)  # a new run: its stamps start 1000 s earlier
    assert ctl.state.name == "idle" and math.isinf(ctl.sight(1.0).since_seen_s)


def test_stamp_time_keeps_the_newest_stamp_and_starts_over_only_far_back() -> None:
    clock = StampTime(restart_s=10.0)
    assert not clock.advance(5 * NS) and clock.now_ns == 5 * NS
    assert not clock.advance(3 * NS) and clock.now_ns == 5 * NS   # late: the clock stays
    assert not clock.advance(6 * NS) and clock.now_ns == 6 * NS
    assert clock.advance(0) is False                              # 6 s back: still only late
    assert clock.advance(-5 * NS) and clock.now_ns == -5 * NS     # 11 s back: started over
