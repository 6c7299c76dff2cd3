"""tf of several robots in one bag, and the odometry covariance of the base model."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from common import keys
from common import messages as m
from common.config import load_config
from common.config.robot import BaseSection, RoboClawSection
from common.ros.frames import RobotFrames
from common.recording.recorder import Recorder
from common.transport import Wire
from robot_side.base import OdomState
from robot_side.base.covariance import OdometryCovariance
from robot_side.base.kinematic import integrate_pose
from robot_side.process import RobotProcess
from tests.conftest import free_port, wait_until


def _drive(cov: OdometryCovariance, vx: float, wz: float, seconds: float, dt: float = 0.02) -> OdomState:
    s = OdomState()
    for _ in range(int(round(seconds / dt))):
        x, y, yaw = integrate_pose(s.x, s.y, s.yaw, vx, wz, dt)
        nxt = OdomState(x, y, yaw, vx, wz)
        cov.step(s, nxt)
        s = nxt
    return s


def test_the_pose_covariance_grows_with_the_distance_driven_and_heading_error_turns_sideways() -> None:
    base, wheels = BaseSection(odom_wheel_sigma_m=0.02), RoboClawSection(wheel_base_m=0.4)
    standing = OdometryCovariance(base, wheels)
    _drive(standing, 0.0, 0.0, 5.0)
    assert np.all(standing.pose == 0.0)  # no motion, no new uncertainty

    short, long = OdometryCovariance(base, wheels), OdometryCovariance(base, wheels)
    _drive(short, 0.5, 0.0, 4.0)  # 2 m ahead
    _drive(long, 0.5, 0.0, 8.0)  # 4 m ahead
    # Along the path: each wheel's variance k·d, Δs = mean of the two: k·d/2 (quantisation is negligible).
    assert short.pose[0, 0] == pytest.approx(0.02 ** 2 * 2.0 / 2, rel=0.02)
    assert long.pose[0, 0] == pytest.approx(2 * short.pose[0, 0], rel=0.02)
    # Sideways: the heading's random walk integrates into y, growing with the cube of the distance.
    assert long.pose[1, 1] > 6 * short.pose[1, 1] > 0
    assert long.pose[2, 2] == pytest.approx(2 * short.pose[2, 2], rel=0.02)

    turning = OdometryCovariance(base, wheels)
    _drive(turning, 0.0, 1.0, 2.0)  # on the spot: the heading grows uncertain, the position a little (slip)
    assert turning.pose[2, 2] > 10 * (turning.pose[0, 0] + turning.pose[1, 1]) > 0
    full = turning.pose_covariance()
    assert full.shape == (6, 6) and np.allclose(full, full.T) and np.all(np.linalg.eigvalsh(full) > 0)
    twist = turning.twist_covariance(0.0, 1.0)
    assert twist[5, 5] > 0 and np.allclose(twist, twist.T)


def _robot_config(namespace: str, overrides: list[str]) -> Any:
    return load_config(None, overrides=[f'robot.namespace="{namespace}"', "camera.fps=5", 'lidar.kind="none"',
                                        *overrides])


def test_a_bag_of_two_robots_holds_two_separate_tf_trees(tmp_path: Path) -> None:
    port = free_port()
    here = f'["tcp/127.0.0.1:{port}"]'
    robot1 = RobotProcess(_robot_config("robot1", [f"zenoh.robot.listen={here}"])).start()
    robot2 = RobotProcess(_robot_config("robot2", ['zenoh.robot.mode="peer"', "zenoh.robot.listen=[]",
                                                   f"zenoh.robot.connect={here}"])).start()
    cfg = load_config(None, overrides=[f"zenoh.workstation.connect={here}", 'robot.namespaces=["robot1","robot2"]'])
    wire = Wire.open(cfg, "recorder")
    recorder = Recorder(wire, tmp_path / "both", cfg.recording, namespaces=cfg.robot.served).start()
    try:
        assert wait_until(lambda: all(f"/{ns}/tf_static" in recorder.summary.per_topic
                                      and recorder.summary.per_topic.get(f"/{ns}/tf", 0) >= 5
                                      for ns in ("robot1", "robot2")), timeout_s=60.0), recorder.summary
        time.sleep(0.5)
    finally:
        recorder.stop()
        wire.close()
        robot2.stop()
        robot1.stop()

    from rosbags.highlevel import AnyReader

    parent: dict[str, str] = {}
    framed: dict[str, set[str]] = {"robot1": set(), "robot2": set()}
    with AnyReader([tmp_path / "both"], default_typestore=m.typestore()) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            ns = conn.topic.split("/")[1]
            if conn.msgtype == m.TF_MESSAGE:
                for t in msg.transforms:
                    assert parent.setdefault(t.child_frame_id, t.header.frame_id) == t.header.frame_id
            elif hasattr(msg, "header") and msg.header.frame_id:
                framed[ns].add(msg.header.frame_id)

    def root(frame: str) -> str:
        while frame in parent:
            frame = parent[frame]
        return frame

    roots = {root(f) for f in parent}
    assert roots == {"robot1/odom", "robot2/odom"}  # two trees, nothing shared
    for ns in ("robot1", "robot2"):
        frames = RobotFrames.from_config(_robot_config(ns, []))
        assert {f for f in parent if root(f) == f"{ns}/odom"} == {frames.base, frames.camera_link,
                                                                  frames.color_optical, frames.depth_optical}
        assert framed[ns] >= {frames.color_optical, frames.depth_optical, frames.odom}
        assert all(root(f) == f"{ns}/odom" for f in framed[ns]), framed[ns]
