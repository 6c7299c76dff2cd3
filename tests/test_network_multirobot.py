"""Two simulated robots and one workstation process, all clients of one `heeler router`, on loopback.

Uses the shipped configs/two-robots-*.toml (only the port is changed). Checks that each
robot's streams reach that robot's pipeline and no other, that cmd_vel published by a
pipeline moves its robot and no other, and that each robot follows its own target with the
perception and control stages of its own pipeline.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from common import keys
from common import messages as m
from common.codecs import ImageCodec
from common.config import load_config
from tests.conftest import REPO, free_port, heeler, wait_until
from tests.network_util import Probe, stop_all
from workstation_side.process import WorkstationProcess

ROBOTS = ("robot1", "robot2")
FOLLOW_AGAIN_FRAMES = 50  # after reaching the corridor, a robot must be following its own target within the
#                          next this many frames its pipeline processed (5 s at the 10 fps the sims stream)
REACH_GAP_M = 8.0  # how far behind its target a robot may come out of the lab door (docs/follow.md, two robots)
SELECT_FRAMES = 60  # auto-select (5 steady frames) must have picked the target once a pipeline processed this many
PACE_LAG_S = 0.15  # each world slows while its pipeline's newest verdict is further behind (10 fps: a frame
#                    and 50 ms), so a loaded machine sees the world as an idle one would (docs/sim.md, paced)
WITHIN_S = 45.0 + 5.0  # world seconds after the selection by which both robots must be following in the corridor


class ColorArchive:
    """The last color payloads each robot published, by stamp (what a pipeline must have got)."""

    def __init__(self, probe: Probe) -> None:
        self.by_ns: dict[str, dict[int, bytes]] = {ns: {} for ns in probe.wires}
        self._lock = threading.Lock()
        for ns, wire in probe.wires.items():
            wire.subscribe(keys.COLOR, lambda msg, info, ns=ns: self._keep(ns, msg), latest_only=False)

    def _keep(self, ns: str, msg) -> None:
        with self._lock:
            store = self.by_ns[ns]
            store[m.stamp_ns(msg.header.stamp)] = bytes(msg.data)
            while len(store) > 200:
                store.pop(next(iter(store)))

    def image(self, ns: str, stamp: int) -> np.ndarray | None:
        with self._lock:
            data = self.by_ns[ns].get(stamp)
        return None if data is None else ImageCodec.decode_color(data)


def _fleet(*, fps: int, workstation_sets: tuple[str, ...] = (), sim_sets: tuple[str, ...] = ()):
    """heeler router, one workstation process, then two heeler sim (the shipped configs, the port changed).

    The workstation is up before the simulated worlds start: a sim's scenario runs from its start, and on a
    loaded machine a workstation started after the robots would find the targets already walking away."""
    port = free_port()
    ep = f'["tcp/127.0.0.1:{port}"]'
    router = heeler("router", "--config", "configs/two-robots-router.toml", "--set", f"zenoh.router.listen={ep}")
    ws_cfg = load_config(REPO / "configs" / "two-robots-workstation.toml",
                         overrides=[f"zenoh.workstation.connect={ep}", *workstation_sets])
    robots: list = []
    probe = ws = None
    try:
        probe = Probe(ws_cfg, ROBOTS)  # waits for the router
        archive = ColorArchive(probe)
        ws = WorkstationProcess(ws_cfg).start()
        robots = [heeler("sim", "--config", f"configs/two-robots-{ns}.toml", "--set", f"zenoh.robot.connect={ep}",
                         "--set", f"camera.fps={fps}", *(a for kv in sim_sets for a in ("--set", kv))) for ns in ROBOTS]
        assert wait_until(lambda: all(probe.latest_odom(ns) for ns in ROBOTS), 60), "the robots did not come up"
        yield dict(ws=ws, probe=probe, archive=archive, router=router, robots=robots)
    finally:
        if ws is not None:
            ws.stop()
        if probe is not None:
            probe.close()
        stop_all(*robots, router)


@pytest.fixture(scope="class")
def fleet():
    yield from _fleet(fps=5)


@pytest.fixture(scope="module")
def following_fleet():
    """The same, each pipeline selecting its robot's target by itself (the nearest person in front)."""
    yield from _fleet(fps=10, workstation_sets=('perception.auto_select="nearest"', "perception.auto_select_frames=5"),
                      sim_sets=(f"sim.pace_lag_s={PACE_LAG_S}",))


class TestRouting:
    """Streams and commands of two robots through one router (the class ends the idle fleet before the
    follow test starts its own: two fleets at once would be twice the load on a 2-core machine)."""

    def test_each_robots_streams_reach_its_own_pipeline_only(self, fleet) -> None:
        ws, archive = fleet["ws"], fleet["archive"]
        assert [p.namespace for p in ws.pipelines] == list(ROBOTS)
        assert wait_until(lambda: all(p.counter.frames >= 3 and p.robot_alive for p in ws.pipelines), 30)
        for p in ws.pipelines:
            other = next(ns for ns in ROBOTS if ns != p.namespace)
            assert {r.key.split("/")[0] for r in p.stats.reports()} == {p.namespace}
            frame = p.counter.latest
            assert wait_until(lambda: archive.image(p.namespace, frame.stamp_ns) is not None, 5)
            assert np.array_equal(archive.image(p.namespace, frame.stamp_ns), frame.color)
            theirs = archive.image(other, frame.stamp_ns)  # both sims start their clocks alike: same stamps happen
            assert theirs is None or not np.array_equal(theirs, frame.color)
        # Each pipeline reports on its own robot's status key.
        probe = fleet["probe"]
        assert wait_until(lambda: all(probe.value("workstation/streams", "frames", ns=ns) for ns in ROBOTS), 5)

    @pytest.mark.parametrize("driven", ROBOTS)
    def test_cmd_vel_of_a_pipeline_moves_its_robot_only(self, fleet, driven: str) -> None:
        ws, probe = fleet["ws"], fleet["probe"]
        other = next(ns for ns in ROBOTS if ns != driven)
        pipeline = ws.pipeline(driven)
        pub = pipeline.wire.publisher(keys.CMD_VEL)
        assert wait_until(lambda: pub.has_subscribers, 10)
        other_x = probe.latest_odom(other)[1]
        start = time.monotonic()
        for _ in range(20):
            pipeline.bus.publish(keys.CMD_VEL, m.twist(0.3, 0.0))  # the way the control stage will publish
            time.sleep(0.05)
        assert max(vx for _t, _x, vx in probe.odom_since(start, driven)) >= 0.29
        assert all(vx == 0.0 for _t, _x, vx in probe.odom_since(start, other))
        assert probe.latest_odom(other)[1] == other_x
        assert wait_until(lambda: probe.latest_odom(driven)[2] == 0.0, 3)  # the watchdog stops it after


def test_each_robot_follows_its_own_target(following_fleet) -> None:
    ws, probe = following_fleet["ws"], following_fleet["probe"]
    truths: dict[str, list] = {ns: [] for ns in ROBOTS}
    for ns in ROBOTS:
        probe.wires[ns].subscribe(keys.SIM_TRUTH, lambda msg, info, ns=ns: truths[ns].append(msg))
    perceptions = [p.stages["perception"] for p in ws.pipelines]
    assert wait_until(lambda: all(st.selection.selections == 1 or st.timing.frames >= SELECT_FRAMES for st in perceptions), 120)
    assert [st.selection.selections for st in perceptions] == [1, 1], [st.timing.frames for st in perceptions]
    assert wait_until(lambda: all(truths[ns] for ns in ROBOTS), 30)
    selected_at = {ns: truths[ns][-1].sim_time_s for ns in ROBOTS}  # world time (the sims' own clocks)

    def gap_m(ns: str) -> float:
        last = truths[ns][-1]
        target = last.people[last.target_id]
        return math.hypot(last.robot_x - target.x, last.robot_y - target.y)

    def naming_its_own_target(p) -> bool:
        result = p.stages["perception"].last
        followed = [t for t in result.tracks if t.track_id == result.verdict.target_track_id]
        return not followed or followed[0].truth_id == truths[p.namespace][-1].target_id

    # Each robot, in the same run, follows its own target out of the lab and through the door (x = 6.6 m)
    # into the corridor: past x = 9 m, still close behind it (the door costs a few metres, caught up along
    # the corridor), and then — at once or within a few seconds' frames, the target often re-enters the view
    # just there — its pipeline naming its own target and its controller following. (Later, at the crossing
    # near x = 14 m, one of the two robots on this 2-core machine sometimes loses its target:
    # docs/follow.md, "Two robots, one workstation, live".) "A few seconds" is counted in the frames the
    # pipeline processed, so a loaded machine gives it as many looks as an idle one.
    reached_at: dict[str, int] = {}  # the pipeline's processed-frame count when its robot reached the corridor
    following: dict[str, bool] = {}

    def frames(p) -> int:
        return p.stages["perception"].timing.frames

    def both_following() -> bool:
        for p in ws.pipelines:
            ns = p.namespace
            if ns not in reached_at and truths[ns] and truths[ns][-1].robot_x > 9.0 and gap_m(ns) < REACH_GAP_M:
                reached_at[ns] = frames(p)
            if ns in reached_at and ns not in following and frames(p) - reached_at[ns] <= FOLLOW_AGAIN_FRAMES:
                result = p.stages["perception"].last
                if result.verdict.target_track_id is not None and naming_its_own_target(p) \
                        and p.stages["control"].state.name == "following":
                    following[ns] = True
        return len(following) == len(ROBOTS) or (len(reached_at) == len(ROBOTS) and all(
            frames(p) - reached_at[p.namespace] > FOLLOW_AGAIN_FRAMES for p in ws.pipelines
            if p.namespace not in following))

    def where() -> dict[str, str]:
        out = {}
        for p in ws.pipelines:
            last, c = truths[p.namespace][-1], p.stages["control"]
            out[p.namespace] = (f"robot at ({last.robot_x:.2f}, {last.robot_y:.2f}) m, {gap_m(p.namespace):.1f} m "
                                f"from its target, control {c.state.name} {c.status().message}, "
                                f"perception {p.stages['perception'].last.verdict.state}, "
                                f"{p.stages['perception'].timing.frames} frames judged")
        return out

    def world_time_up() -> bool:  # the 45 s of world time after the selection the robots have to get there
        return all(truths[ns][-1].sim_time_s - selected_at[ns] > WITHIN_S for ns in ROBOTS)

    assert wait_until(lambda: both_following() or world_time_up(), 900), where()
    assert set(reached_at) == set(ROBOTS), where()
    assert following == {ns: True for ns in ROBOTS}, where()
    for p in ws.pipelines:
        last = truths[p.namespace][-1]
        assert last.scenario == {"robot1": "corridor_blue", "robot2": "corridor_white"}[p.namespace]
        assert last.collisions == 0
