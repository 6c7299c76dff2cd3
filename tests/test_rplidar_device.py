"""Our RPLIDAR driver and a third-party client against the simulated RPLIDAR on a real pty at 115200 baud."""

from __future__ import annotations

import math

import numpy as np
import pytest
import serial

from common.config.robot import LidarSection
from conftest import wait_until
from robot_side.drivers.rplidar import protocol as p
from robot_side.drivers.rplidar.driver import RPLidarDriver
from robot_side.drivers.rplidar.simulated import FixedRoom, LidarFaults, SimulatedRPLidar

ROOM = FixedRoom(width=6.0, length=8.0, boxes=((1.0, -0.5, 1.5, 0.5),))


def varying(bearings: np.ndarray, t: float) -> np.ndarray:
    """A world that changes with time, so every revolution the device sends is different."""
    return 1.5 + 0.5 * np.cos(bearings) + 0.25 * np.sin(7.0 * t)


def lidar_cfg(port: str, **kw) -> LidarSection:
    base = dict(kind="rplidar", port=port, beams=200, read_timeout_s=0.01, stall_timeout_s=0.3,
                reconnect_period_s=0.1)
    base.update(kw)
    return LidarSection(**base)


class Running:
    """The driver on a port, collecting revolutions and LaserScans."""

    def __init__(self, cfg: LidarSection) -> None:
        self.driver = RPLidarDriver(cfg)
        self.revs, self.scans, self.skipped = [], [], []
        self.driver.on_revolution(self._revolution)
        self.driver.start(self.scans.append)

    def _revolution(self, rev) -> None:
        self.revs.append(rev)
        self.skipped.append(self.driver.decoder.skipped_bytes)  # bad bytes skipped by the end of this revolution

    def wait_revs(self, n: int, timeout_s: float = 6.0) -> None:
        assert wait_until(lambda: len(self.revs) >= n, timeout_s), f"{len(self.revs)} of {n} revolutions"

    def __enter__(self) -> "Running":
        return self

    def __exit__(self, *exc) -> None:
        self.driver.stop()


def measured(nodes: p.Nodes) -> list[tuple[int, float, float]]:
    """(quality, angle, distance) of the nodes with a return, as rplidar-roboticia yields them."""
    keep = nodes.distance_mm > 0
    return list(zip(nodes.quality[keep].tolist(), nodes.angle_deg[keep].tolist(), nodes.distance_mm[keep].tolist()))


def test_third_party_client_and_our_driver_read_the_same_scans(monkeypatch):
    # rplidar-roboticia toggles DTR (the A1's motor line); a pty has no modem lines (ENOTTY), so only that ioctl goes
    monkeypatch.setattr(serial.Serial, "_update_dtr_state", lambda self: None)
    import rplidar

    with SimulatedRPLidar(ROOM) as dev:
        client = rplidar.RPLidar(dev.path, timeout=1)
        assert client.get_health() == ("Good", 0)
        theirs = []
        for scan in client.iter_scans(max_buf_meas=False):
            theirs.append(scan)
            if len(theirs) == 3:
                break
        client.stop()
        client.stop_motor()
        client.disconnect()
        # its stop_motor reached the device as SET_MOTOR_PWM 0 (once the device's thread has read it)
        assert wait_until(lambda: dev.motor_pwm == 0, 5.0), dev.motor_pwm
    with SimulatedRPLidar(ROOM) as dev, Running(lidar_cfg(dev.path)) as run:
        run.wait_revs(3)
        truth = measured(dev.sent[0].nodes)
    ours = [measured(r.nodes) for r in run.revs[:3]]
    assert len(truth) == 200
    assert theirs == ours == [truth] * 3


def test_one_percent_garbage_loses_no_revolution_and_no_node():
    with SimulatedRPLidar(varying, faults=LidarFaults(garbage_rate=0.01, seed=7)) as dev:
        with Running(lidar_cfg(dev.path)) as run:
            run.wait_revs(10)
            assert run.driver.state == "scanning" and run.driver._thread.is_alive()
        sent = list(dev.sent)  # the driver has stopped reading: what it saw is final
    index = {s.nodes.distance_mm.tobytes(): i for i, s in enumerate(sent)}
    got = [index.get(r.nodes.distance_mm.tobytes()) for r in run.revs]
    assert None not in got, "a revolution came out different from what the device sent"
    assert got == list(range(got[0], got[0] + len(got))), "a revolution between the first and the last was lost"
    corrupted = [sent[i] for i in got if sent[i].corrupted]
    assert len(corrupted) >= 5  # at 1 % of 200 nodes most revolutions carry garbage
    for i, r in zip(got, run.revs):
        np.testing.assert_array_equal(r.nodes.angle_deg, sent[i].nodes.angle_deg)
        np.testing.assert_array_equal(r.nodes.quality, sent[i].nodes.quality)
    # every byte skipped between the first and the last revolution was garbage (a burst right before a
    # revolution's first node is skipped while the revolution before it is still being closed: 8 bytes at most)
    garbage = sum(sent[i].garbage_bytes for i in got[1:])
    assert abs((run.skipped[len(got) - 1] - run.skipped[0]) - garbage) <= 16


def test_truncated_and_corrupt_nodes_cost_only_themselves():
    faults = LidarFaults(truncate_rate=0.005, bad_check_rate=0.005, seed=11)
    with SimulatedRPLidar(varying, faults=faults) as dev, Running(lidar_cfg(dev.path)) as run:
        run.wait_revs(6)
        sent = list(dev.sent)
    spoiled, after = 0, -1
    for r in run.revs:
        # Each revolution received is a revolution sent, in order, less exactly its spoiled nodes. (Found by
        # whole content: the slowly varying scene repeats single distances from one revolution to the next.)
        match = next((i for i, s in enumerate(sent) if i > after
                      and np.array_equal(r.nodes.distance_mm, s.nodes.distance_mm[s.faulted == 0])
                      and np.array_equal(r.nodes.angle_deg, s.nodes.angle_deg[s.faulted == 0])), None)
        assert match is not None, f"revolution of {len(r.nodes.distance_mm)} nodes is no sent one less its faults"
        after = match
        spoiled += int((sent[match].faulted != 0).sum())
    assert spoiled >= 3


def test_health_error_is_reset_at_start_and_a_persistent_one_blocks_scanning():
    with SimulatedRPLidar(ROOM, health=p.Health(2, 0x8001), health_after_reset=p.Health(0, 0)) as dev, \
            Running(lidar_cfg(dev.path)) as run:
        run.wait_revs(1)
        cmds = [r.cmd for r in dev.requests]
        assert cmds.index(p.Command.RESET) < cmds.index(p.Command.SCAN)
        assert run.driver.health == p.Health(0, 0)
    with SimulatedRPLidar(ROOM, health=p.Health(2, 0x8001)) as dev, Running(lidar_cfg(dev.path)) as run:
        assert wait_until(lambda: run.driver.state == "unhealthy", 3.0)
        status = run.driver.status()
        assert status.level == 2 and m_values(status)["health_code"] == str(0x8001)
        assert p.Command.SCAN not in [r.cmd for r in dev.requests]


def m_values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_a_stalled_stream_is_restarted_and_a_lost_port_reconnected(tmp_path):
    link = tmp_path / "ttyRPLIDAR"
    with SimulatedRPLidar(ROOM, link=link) as dev, Running(lidar_cfg(str(link))) as run:
        run.wait_revs(2)
        dev.stall(0.8)
        assert wait_until(lambda: run.driver.stalls == 1, 3.0)
        n = len(run.revs)
        run.wait_revs(n + 2)
        assert [r.cmd for r in dev.requests].count(p.Command.SCAN) == 2
        dev.unplug()
        assert wait_until(lambda: run.driver.state == "disconnected", 3.0)
        dev.replug()
        n = len(run.revs)
        run.wait_revs(n + 2)
        assert run.driver.reconnects == 1
        assert measured(run.revs[-1].nodes) == measured(dev.sent[-2].nodes)


def test_express_scan_delivers_twice_the_samples_at_the_right_angles():
    with SimulatedRPLidar(ROOM) as dev, Running(lidar_cfg(dev.path, scan_mode="express", beams=400)) as run:
        run.wait_revs(3)
        truth = dev.sent[1].nodes
    rev = run.revs[1]
    assert len(rev.nodes) == 400
    # the SDK's rule starts an express revolution one sample before 360°; compare as sets of (angle, distance)
    got = sorted(zip(np.round(rev.nodes.angle_deg % 360.0, 1), rev.nodes.distance_mm))
    want = sorted(zip(np.round(truth.angle_deg, 1), truth.distance_mm))
    assert len(set(got) & set(want)) >= 398


def test_laser_scans_show_the_room_counter_clockwise():
    with SimulatedRPLidar(ROOM) as dev, Running(lidar_cfg(dev.path, beams=200)) as run:
        run.wait_revs(2)
        scan = run.scans[-1]
    assert scan.header.frame_id == "laser" and len(scan.ranges) == 200
    assert scan.angle_min == pytest.approx(-math.pi) and scan.angle_increment == pytest.approx(2 * math.pi / 200)
    beam = lambda deg: int(round((math.radians(deg) - scan.angle_min) / scan.angle_increment)) % 200  # noqa: E731
    assert scan.ranges[beam(0)] == pytest.approx(1.0, abs=1e-3)  # the box's near face at x = 1.0
    assert scan.ranges[beam(90)] == pytest.approx(3.0, abs=1e-3)  # left wall at y = +3
    assert scan.ranges[beam(-90)] == pytest.approx(3.0, abs=1e-3)  # right wall
    assert scan.ranges[beam(180)] == pytest.approx(4.0, abs=1e-3)  # back wall at x = -4
    assert scan.intensities[beam(0)] == 47
    assert scan.scan_time == pytest.approx(200 * 500e-6)  # 200 samples at the 500 µs GET_SAMPLERATE reports
