"""A paced simulator (``sim.pace_lag_s``) waits for the workstation: its world runs slower while the newest
frame judged lags, its clock stamps what it publishes, and with nobody judging it runs at real time."""

from __future__ import annotations

import threading
import time

from common import keys
from common import messages as m
from common.config import load_config
from common.transport import Wire
from robot_side.sim.devices import SimBase, SimCameraSource
from robot_side.sim.pacing import BEHIND_RATE, QUIET_S, ConsumerPace, WorldClock
from tests.conftest import endpoint_overrides, free_port, heeler, wait_until
from tests.test_control import target

NS = 1_000_000_000


class _Now:
    """A settable clock (seconds)."""

    def __init__(self) -> None:
        self.s = 0.0

    def __call__(self) -> float:
        return self.s


def test_the_world_clock_starts_at_the_wall_clock_and_then_moves_with_world_time_only() -> None:
    world_s, wall = _Now(), _Now()
    wall.s = 1000.0
    clock = WorldClock(world_s, wall_ns=lambda: round(wall.s * NS))
    assert clock() == 1000 * NS
    wall.s += 5.0              # the wall clock runs on; the world does not
    assert clock() == 1000 * NS
    world_s.s = 0.25
    assert clock() == 1000 * NS + NS // 4


def test_the_world_runs_slowed_only_while_the_newest_judged_frame_is_behind_by_more_than_the_lag() -> None:
    world_s, wall = _Now(), _Now()
    clock = WorldClock(world_s, wall_ns=lambda: 0)
    pace = ConsumerPace(0.15, clock, first_verdict_s=3.0, monotonic=wall)
    assert clock() == 0  # the world starts: its stamps are its seconds here
    assert pace.rate() == BEHIND_RATE              # waiting for the first verdict ...
    wall.s += 3.1
    world_s.s = 5.0
    assert pace.rate() == 1.0                      # ... not for ever: nobody judges, real time
    pace.on_judged(round(4.9 * NS))
    assert pace.rate() == 1.0                      # 0.1 s behind: keeping up
    world_s.s = 5.2
    assert pace.rate() == BEHIND_RATE              # 0.3 s behind: the world waits (slowly: never stops)
    pace.on_judged(round(4.0 * NS))                # an older verdict arriving late changes nothing
    assert pace.rate() == BEHIND_RATE
    pace.on_judged(round(5.1 * NS))
    assert pace.rate() == 1.0
    world_s.s = 6.0
    wall.s += QUIET_S + 0.1                        # no verdict for QUIET_S: nobody judges, real time
    assert pace.rate() == 1.0
    assert pace.behind_ticks == 3 and pace.ticks == 7
    wall.s += 1.0
    pace.on_judged(round(4.0 * NS))                # a workstation 2 s behind, heard just now ...
    assert pace.rate() == BEHIND_RATE
    pace.forget()                                  # ... and then its link is lost: an outage, real time
    assert pace.rate() == 1.0


def test_the_sim_base_moves_world_time_at_the_paces_rate() -> None:
    class World:
        time_s = 0.0

        def advance(self, dt: float) -> None:
            self.time_s += dt

        class robot:  # noqa: N801 - the attribute SimBase reads
            @staticmethod
            def odom():
                return None

    class Pace:
        def rate(self) -> float:
            return 0.25

    world = World()
    base = SimBase(world, time_scale=2.0, pace=Pace())  # type: ignore[arg-type]
    base.update(0.02)
    assert world.time_s == 0.02 * 2.0 * 0.25


def test_a_paced_camera_renders_one_frame_per_period_of_world_time() -> None:
    class World:
        """World time moves on 0.01 s each time it is read (a base loop running beside the camera)."""

        on_truth = None

        def __init__(self) -> None:
            self._t = 0.0

        @property
        def time_s(self) -> float:
            self._t += 0.01
            return self._t

        def render(self, stamp_ns: int):
            class F:
                color = depth_mm = None
                truth = None
            return F()

    world = World()
    clock = WorldClock(lambda: world._t, wall_ns=lambda: 0)
    frames = SimCameraSource(world, clock_ns=clock, period_s=0.1, tolerance_s=0.005).frames()  # type: ignore[arg-type]
    stamps = [next(frames)[2] for _ in range(5)]
    gaps = [(b - a) / NS for a, b in zip(stamps, stamps[1:])]
    assert all(abs(g - 0.1) < 0.011 for g in gaps), gaps


def test_a_paced_heeler_sim_slows_its_world_for_a_lagging_workstation_and_runs_at_real_time_without_one() -> None:
    """`heeler sim` with sim.pace_lag_s: a stand-in workstation says it judged frames 1 s behind the world's
    stamps, so the world creeps; its images and odometry carry the world's clock; once the stand-in goes quiet
    the world runs at real time again."""
    port = free_port()
    sets = endpoint_overrides(port)
    proc = heeler("sim", "--scenario", "corridor_blue", "--set", "sim.pace_lag_s=0.15", "--set", "camera.fps=5", *sets)
    wire = None
    try:
        cfg = load_config(None, overrides=[s for s in sets if s != "--set"])
        wire = Wire.open(cfg, "workstation")
        truths: list = []
        odom: list = []
        lock = threading.Lock()
        wire.subscribe(keys.SIM_TRUTH, lambda msg, info: (lock.acquire(), truths.append(msg), lock.release()))
        wire.subscribe(keys.ODOM, lambda msg, info: (lock.acquire(), odom.append(m.stamp_ns(msg.header.stamp)),
                                                    lock.release()))
        assert wait_until(lambda: len(truths) >= 2, 60), "no frames"
        pub = wire.publisher(keys.TARGET)

        def world_s() -> float:  # the world's clock, read from the newest odometry's stamp (20 Hz)
            with lock:
                return odom[-1] / NS

        def stand_in(seconds: float) -> tuple[float, float]:
            """Judge the frame 1 s behind the newest for ``seconds`` (wall); world and wall seconds passed."""
            w0, t0 = world_s(), time.monotonic()
            while time.monotonic() - t0 < seconds:
                with lock:
                    stamp = m.stamp_ns(truths[-1].header.stamp) - NS
                pub.publish(target(stamp_s=stamp / NS))
                time.sleep(0.05)
            return world_s() - w0, time.monotonic() - t0

        stand_in(1.0)  # until the robot gets its verdicts (a new publisher is matched after a moment)
        world, wall = stand_in(3.0)
        assert world / wall < 2 * BEHIND_RATE, (world, wall)
        with lock:
            stamp_s, sim_s = m.stamp_ns(truths[-1].header.stamp) / NS, truths[-1].sim_time_s
            first_stamp_s, first_sim_s = m.stamp_ns(truths[0].header.stamp) / NS, truths[0].sim_time_s
            newest_odom_s = odom[-1] / NS
        assert abs((stamp_s - first_stamp_s) - (sim_s - first_sim_s)) < 1e-3  # stamps are world time
        assert time.time() - newest_odom_s > 1.5  # odometry too: behind the wall clock by the time the world waited
        time.sleep(QUIET_S + 0.5)                 # the stand-in went quiet: nobody judges
        w0, t0 = world_s(), time.monotonic()
        time.sleep(2.0)
        assert (world_s() - w0) / (time.monotonic() - t0) > 0.6  # real time again (a loaded host ticks late)
    finally:
        if wire is not None:
            wire.close()
        proc.terminate()
        proc.communicate(timeout=10)
