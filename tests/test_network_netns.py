"""Robot and workstation in separate network namespaces joined by a veth pair, made inside the test.

    [ns robot]  robot process ── veth ── [ns workstation]  heeler workstation + a driving stand-in
         └── veth ── [test's namespace]  the probe watching odom and status

Cutting the robot–workstation link (ip link set down) must stop the robot within 0.5 s;
restoring it brings the workstation back, and the robot follows again once resumed.
Needs root (CAP_NET_ADMIN) and iproute2; skipped otherwise.
"""

from __future__ import annotations

import os
import random
import shutil
import subprocess
import sys
import time

import pytest

from common import keys
from common import messages as m
from common.config import load_config
from tests.conftest import REPO, free_port, wait_until
from tests.network_util import Probe, start_commander, stop_all

# The robot listens on its namespace's veth (another "host"): plain TCP is refused there unless allowed.
# These tests are about link loss, not security (test_network_security.py is).
INSECURE = ["--set", "zenoh.allow_insecure=true"]
FOLLOW_WITHIN_FRAMES = 150  # perception frames (15 s at 10 fps) within which the robot follows (again)
PACE_LAG_S = 0.15  # the simulated world slows while perception's newest verdict is further behind (a frame + 50 ms)


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)


class Netns:
    """Two namespaces (robot, workstation), a veth between them and one from the robot's to ours."""

    def __init__(self) -> None:
        tag = f"{os.getpid() % 10000}{random.randint(0, 99):02d}"
        self.robot, self.ws = f"heeler-r{tag}", f"heeler-w{tag}"
        self.r_w, self.w_r, self.r_t, self.t_r = f"hr{tag}w", f"hw{tag}r", f"hr{tag}t", f"ht{tag}r"
        net = random.randint(10, 250)
        self.robot_ip, self.ws_ip = f"10.252.{net}.1", f"10.252.{net}.2"
        self.robot_test_ip, self.test_ip = f"10.253.{net}.1", f"10.253.{net}.2"
        self._made: list[str] = []

    def build(self) -> None:
        steps = [
            ("netns", "add", self.robot), ("netns", "add", self.ws),
            ("link", "add", self.r_w, "type", "veth", "peer", "name", self.w_r),
            ("link", "set", self.r_w, "netns", self.robot), ("link", "set", self.w_r, "netns", self.ws),
            ("link", "add", self.r_t, "type", "veth", "peer", "name", self.t_r),
            ("link", "set", self.r_t, "netns", self.robot),
            ("-n", self.robot, "addr", "add", f"{self.robot_ip}/24", "dev", self.r_w),
            ("-n", self.ws, "addr", "add", f"{self.ws_ip}/24", "dev", self.w_r),
            ("-n", self.robot, "addr", "add", f"{self.robot_test_ip}/24", "dev", self.r_t),
            ("addr", "add", f"{self.test_ip}/24", "dev", self.t_r),
        ] + [("-n", ns, "link", "set", dev, "up") for ns, dev in
             ((self.robot, "lo"), (self.ws, "lo"), (self.robot, self.r_w), (self.ws, self.w_r), (self.robot, self.r_t))
             ] + [("link", "set", self.t_r, "up")]
        for step in steps:
            out = _ip(*step)
            if out.returncode != 0:
                raise RuntimeError(f"ip {' '.join(step)}: {out.stderr.strip()}")
            if step[:2] == ("netns", "add"):
                self._made.append(step[2])

    def set_link(self, up: bool) -> None:
        out = _ip("-n", self.ws, "link", "set", self.w_r, "up" if up else "down")
        assert out.returncode == 0, out.stderr

    def run_in(self, ns: str) -> list[str]:
        return ["ip", "netns", "exec", ns]

    def destroy(self) -> None:
        _ip("link", "del", self.t_r)  # its peer goes with it
        for ns in self._made:
            _ip("netns", "del", ns)


@pytest.fixture()
def netns():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 (ip netns, veth)")
    nets = Netns()
    try:
        nets.build()
    except RuntimeError as exc:
        nets.destroy()
        pytest.skip(f"cannot make network namespaces here: {exc}")
    yield nets
    nets.destroy()


def _moving(probe: Probe) -> bool:
    return (probe.latest_odom() or (0, 0, 0))[2] >= 0.29


def _cut_and_see_it_stop(netns: Netns, probe: Probe, *, paced: bool = False) -> tuple[float, float]:
    """Link down; the base is at 0 within 0.5 s and the robot sees the link lost. Returns both delays.

    When it stopped is the robot's own odometry stamp (the same host's clock): the probe's copy may be late
    on a loaded machine, the robot's word for when its base reached 0 is not. ``paced``: a paced simulator's
    odometry carries the world's clock and its base brakes in world time, so what is timed is when its safety
    layer commanded 0 (the robot's status, stamped by its wall clock); the base at rest is the unpaced test's."""
    cut_wall = time.time()
    netns.set_link(False)
    cut = time.monotonic()
    first = probe.first_safety_stop if paced else probe.first_stop
    assert wait_until(lambda: first(cut_wall) is not None, 10), "the base never stopped"
    stopped = first(cut_wall) - cut_wall
    assert stopped < 0.5, stopped
    assert wait_until(lambda: probe.value("robot/link", "state") == "lost", 5)
    return stopped, time.monotonic() - cut


def test_cutting_the_link_stops_the_robot_within_half_a_second_and_restoring_it_lets_it_follow_again(netns) -> None:
    port = free_port()
    py = [sys.executable, "-m", "common.cli"]
    robot = subprocess.Popen([*netns.run_in(netns.robot), *py, "robot", "--set", "camera.fps=5",
                              "--set", f'zenoh.robot.listen=["tcp/0.0.0.0:{port}"]', *INSECURE], cwd=REPO,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    to_robot = f'zenoh.workstation.connect=["tcp/{netns.robot_ip}:{port}"]'
    ws = commander = probe = None
    try:
        probe = Probe(load_config(None, overrides=[f'zenoh.workstation.connect=["tcp/{netns.robot_test_ip}:{port}"]']))
        assert wait_until(lambda: probe.latest_odom() is not None, 60), "robot process did not come up"
        ws = subprocess.Popen([*netns.run_in(netns.ws), *py, "workstation", "--set", to_robot], cwd=REPO,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        commander = start_commander("--set", to_robot, prefix=netns.run_in(netns.ws))
        assert wait_until(lambda: _moving(probe), 60), "the workstation side never drove the robot"  # start-up
        # workstation + stand-in (the workstation process may still be starting on a loaded machine)
        assert wait_until(lambda: probe.value("robot/link", "workstations") == "2", 60)

        stopped, lost = _cut_and_see_it_stop(netns, probe)

        time.sleep(1.0)
        netns.set_link(True)
        restored = time.monotonic()
        assert wait_until(lambda: probe.value("robot/link", "state") == "returned" and
                          probe.value("robot/link", "workstations") == "2", 15), probe.status.get("robot1")
        back = time.monotonic() - restored
        received = int(probe.value("robot/wire", "cmd_vel_received"))
        assert wait_until(lambda: int(probe.value("robot/wire", "cmd_vel_received")) > received + 10, 5)
        assert not any(vx != 0.0 for _t, _x, vx in probe.odom_since(restored))  # commands flow, robot waits

        probe.wire.publish(keys.RESUME, m.resume(m.now_ns(), m.RESUME_RECONFIRMED, time.time_ns(), track_id=1))
        resumed = time.monotonic()
        assert wait_until(lambda: _moving(probe), 5), "no motion after the resume"
        print(f"link down → stopped {stopped:.3f} s, link loss seen {lost:.2f} s; link up → workstation back "
              f"{back:.2f} s; resume → moving {time.monotonic() - resumed:.2f} s")
    finally:
        if probe is not None:
            probe.close()
        stop_all(commander, ws, robot)


def test_a_robot_following_its_target_stops_when_the_link_is_cut_and_follows_again_by_itself(netns) -> None:
    """The real thing: `heeler sim` on the robot's side, perception and control on the workstation's.

    No stand-in resumes it: once the link is back, perception sees the target again after the gap in
    its frames and sends the re-confirmation the robot's link guard waits for."""
    port = free_port()
    py = [sys.executable, "-m", "common.cli"]
    # The simulated world's clock starts once the workstation is alive (sim.wait_for_workstation_s), and it runs
    # slower while the workstation's perception is behind (sim.pace_lag_s; at real time while the link is lost):
    # on a loaded machine a workstation still starting up, or judging frames late, would otherwise find the
    # target already gone (docs/sim.md, paced).
    ws = subprocess.Popen([*netns.run_in(netns.ws), *py, "workstation", "--set",
                           f'zenoh.workstation.connect=["tcp/{netns.robot_ip}:{port}"]', "--set",
                           'detector.kind="oracle"', "--set", 'perception.auto_select="nearest"'], cwd=REPO,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    robot = subprocess.Popen([*netns.run_in(netns.robot), *py, "sim", "--scenario", "corridor_blue", "--set",
                              "camera.fps=10", "--set", f'zenoh.robot.listen=["tcp/0.0.0.0:{port}"]', *INSECURE,
                              "--set", "sim.wait_for_workstation_s=120", "--set", f"sim.pace_lag_s={PACE_LAG_S}"],
                             cwd=REPO,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    probe = None
    try:
        probe = Probe(load_config(None, overrides=[f'zenoh.workstation.connect=["tcp/{netns.robot_test_ip}:{port}"]']))
        assert wait_until(lambda: probe.latest_odom() is not None, 150), "the simulator did not come up"
        following = lambda: (probe.latest_odom() or (0, 0, 0))[2] >= 0.2  # noqa: E731

        def judged() -> int:  # frames perception processed: progress, whatever the machine's load
            return int(probe.value("perception", "frames", "0") or 0)

        # selected and following within 15 s of frames once perception runs
        assert wait_until(lambda: following() or judged() >= FOLLOW_WITHIN_FRAMES, 120), "perception never ran"
        assert wait_until(following, 1.0), (f"the robot never followed ({judged()} frames judged)",
                                             {k: probe.message(k) for k in ("perception", "control", "robot/base")})

        stopped, _lost = _cut_and_see_it_stop(netns, probe, paced=True)
        resumes = int(probe.value("robot/link", "resumes"))
        time.sleep(1.0)
        netns.set_link(True)
        restored = time.monotonic()
        judged_before = judged()
        assert wait_until(lambda: following() or judged() - judged_before >= FOLLOW_WITHIN_FRAMES, 120)
        assert wait_until(following, 1.0), f"not following again: {probe.status.get('robot1')}"
        again = time.monotonic() - restored
        assert wait_until(lambda: int(probe.value("robot/link", "resumes")) > resumes, 3)
        assert probe.value("robot/link", "last_resume") == "target re-confirmed"
        print(f"following: link down → stopped {stopped:.3f} s; link up → following again {again:.2f} s")
    finally:
        if probe is not None:
            probe.close()
        stop_all(ws, robot)
