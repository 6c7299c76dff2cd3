"""An obstacle appearing 0.4 m ahead, seen by the simulated RPLIDAR through our driver, stops forward motion
within one scan period."""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from common.config.robot import LidarSection, SafetySection
from conftest import wait_until
from robot_side.drivers.rplidar.driver import RPLidarDriver
from robot_side.drivers.rplidar.simulated import FixedRoom, SimulatedRPLidar
from robot_side.safety.layer import SafetyLayer
from robot_side.safety.zones import Pose2D

SAFETY = SafetySection(footprint_front_m=0.25, footprint_width_m=0.5, zone_margin_m=0.05, stop_zone_m=0.5,
                       slow_zone_m=1.0, slow_speed=0.25, watchdog_s=0.5, scan_timeout_s=0.5)
SCAN_HZ = 5.0  # the A2's slowest head speed: the longest scan period


def test_an_obstacle_appearing_ahead_stops_forward_motion_within_one_scan_period():
    """The first arc that shows the obstacle stops forward motion, before the next revolution completes.

    Checked in the order of the data, not on the wall clock: the obstacle appears while the beam looks
    back, the decision is taken as each arc arrives (cmd_vel streaming forward), and the very arc in which
    the obstacle is first seen must be a stop — no revolution boundary passes between seeing it and
    stopping. (Counting revolutions from when the test armed it flaked on a loaded machine: the driver
    then reads from a pty buffer a revolution or two behind the device.) The wall-clock latency is
    printed; its worst case is measured by bench/serial.py.
    """
    empty = FixedRoom(width=6.0, length=8.0)
    # 0.4 m beyond the front edge (0.25 m), wider than the stop zone (half width 0.30 m)
    blocked = FixedRoom(width=6.0, length=8.0, boxes=((0.25 + 0.4, -0.4, 0.25 + 0.6, 0.4),))
    appear_at = [math.inf]

    def world(bearings: np.ndarray, t: float) -> np.ndarray:
        return (blocked if t >= appear_at[0] else empty)(bearings, t)

    safety = SafetyLayer(SAFETY, lidar_mount=Pose2D())
    revs: list = []
    armed = threading.Event()
    seen: dict = {}  # the first arc with a return of the obstacle inside the stop zone
    stop: dict = {}
    arcs = [0]

    def on_sector(scan) -> None:  # the base loop's view: feed the command, take the arc, decide
        now = time.monotonic()
        arcs[0] += 1
        safety.on_cmd_vel(0.5, 0.0, now)
        safety.on_scan(scan, now)
        d = safety.decide(now)
        r = np.asarray(scan.ranges, dtype=np.float64)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        with np.errstate(invalid="ignore"):
            x, y = r * np.cos(a) - SAFETY.footprint_front_m, r * np.sin(a)
            in_zone = np.isfinite(r) & (x > 0) & (x <= SAFETY.stop_zone_m) & \
                (np.abs(y) <= SAFETY.footprint_width_m / 2 + SAFETY.zone_margin_m)
        if armed.is_set() and not seen and bool(in_zone.any()):
            seen.update(arc=arcs[0], revolutions=len(revs))
        if armed.is_set() and not stop and d.vx == 0.0:
            stop.update(arc=arcs[0], revolutions=len(revs), at=now, decision=d)

    with SimulatedRPLidar(world, scan_hz=SCAN_HZ) as dev:
        cfg = LidarSection(kind="rplidar", port=dev.path, beams=400, sector_deg=5.0, read_timeout_s=0.01)
        driver = RPLidarDriver(cfg)
        driver.on_sector(on_sector)
        driver.on_revolution(revs.append)
        driver.start(lambda scan: None)
        try:
            assert wait_until(lambda: len(revs) >= 2 and safety.last_decision.vx == 0.5, 5.0)  # up to speed
            armed.set()
            appear_at[0] = dev.sample_time(len(revs) + 1, dev.samples_per_revolution // 2)  # while the beam looks back
            assert wait_until(lambda: bool(stop), 10.0), "forward motion never stopped"
        finally:
            driver.stop()
    d = stop["decision"]
    assert d.limits and d.limits[0].startswith("lidar stop zone: obstacle 0.40 m ahead")
    assert seen and stop["arc"] == seen["arc"], (seen, stop)  # stopped by the arc that first showed it
    assert stop["revolutions"] == seen["revolutions"]
    print(f"stopped {1000 * (stop['at'] - appear_at[0]):.0f} ms after the obstacle appeared "
          f"(scan period {1000 / SCAN_HZ:.0f} ms), on the arc that first showed it")


def test_robot_process_publishes_scans_and_holds_the_base_before_an_obstacle():
    from common import keys
    from common import messages as m
    from common.config import load_config
    from common.transport import Wire
    from conftest import endpoint_overrides, free_port
    from robot_side.process import RobotProcess

    room = FixedRoom(width=6.0, length=8.0, boxes=((0.25 + 0.4, -0.4, 0.25 + 0.6, 0.4),))
    with SimulatedRPLidar(room) as dev:
        port = free_port()
        over = [o for o in endpoint_overrides(port) if o != "--set"] + [
            "camera_source.max_frames=1", 'lidar.kind="rplidar"', f'lidar.port="{dev.path}"', "lidar.beams=200"]
        cfg = load_config(None, overrides=over)
        robot = RobotProcess(cfg).start()
        ws = Wire.open(cfg, "workstation")
        scans = []
        ws.subscribe(keys.SCAN, lambda msg, info: scans.append(msg))
        try:
            assert wait_until(lambda: len(scans) >= 2, 5.0)
            assert len(scans[-1].ranges) == 200
            sending = threading.Event()

            def drive() -> None:
                while not sending.is_set():
                    ws.publish(keys.CMD_VEL, m.twist(0.5, 0.3))
                    time.sleep(0.05)

            driver = threading.Thread(target=drive, daemon=True)
            driver.start()
            try:
                assert wait_until(lambda: robot.base_loop.decision.wz > 0.2, 5.0)  # commands arrive, turning
                d = robot.base_loop.decision
            finally:
                sending.set()
                driver.join(timeout=2.0)
            assert not d.stopped and d.vx == 0.0 and d.wz > 0.0  # forward blocked, turning allowed
            assert d.limits[0].startswith("lidar stop zone: obstacle 0.40 m ahead")
            assert robot.base_loop.state.vx == 0.0
            names = {st.name: st for st in robot.status.snapshot().status}
            assert names["robot/lidar"].level == 0 and names["robot/safety"].message == d.limits[0]
        finally:
            ws.close()
            robot.stop()
        assert wait_until(lambda: dev.motor_pwm == 0 and not dev.scanning, 2.0)  # the head stops with the process
