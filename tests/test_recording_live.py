"""Recorder, replayer and the lockstep protocol over real Zenoh on loopback, in one process."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from common import keys
from common import messages as m
from common.camera import Intrinsics, camera_info
from common.codecs import ImageCodec
from common.config import load_config
from common.errors import BagError, ConfigError
from common.frames import FRAME
from common.keys import Delivery, Topic
from common.recording.bag import Bag
from common.recording.recorder import Recorder
from common.recording.replayer import Replayer, ReplayOptions
from common.transport import TopicPublisher, Wire
from tests.conftest import free_port, wait_until
from tests.recording_util import write_bag
from workstation_side.process import WorkstationProcess

T0 = 1_700_000_000_000_000_000


def _config(port: int, *sets: str) -> Any:
    return load_config(None, overrides=[f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]',
                                        f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]', *sets])


@pytest.fixture
def port() -> int:
    return free_port()


@pytest.fixture
def robot(port: int):
    wire = Wire.open(_config(port), "robot")
    yield wire
    wire.close()


@pytest.fixture
def probe(port: int, robot: Wire):
    wire = Wire.open(_config(port), "probe")
    yield wire
    wire.close()


def _wait_subscribed(pub: TopicPublisher) -> None:
    assert wait_until(lambda: pub.has_subscribers, timeout_s=10.0), f"nobody subscribed to {pub.key}"


def test_recorder_keeps_bytes_receive_time_and_frame_attachments(tmp_path: Path, port: int, robot: Wire) -> None:
    static = m.tf_message([m.transform(T0, "robot1/base_link", "robot1/laser", (0.1, 0.0, 0.2), m.quaternion())])
    robot.publish(keys.TF_STATIC, static)  # published once, before the recorder: it must ask for it
    cfg = _config(port, 'recording.types=["custom/temp=std_msgs/msg/Float32"]', "recording.flush_interval_s=0.2")
    rec_wire = Wire.open(cfg, "recorder")
    recorder = Recorder(rec_wire, tmp_path / "run", cfg.recording).start()
    try:
        odom, color = robot.publisher(keys.ODOM), robot.publisher(keys.COLOR)
        mystery = TopicPublisher(robot.session, "robot1/mystery", Topic("mystery", m.BOOL, Delivery.STATE, ""))
        temp = TopicPublisher(robot.session, "robot1/custom/temp", Topic("custom/temp", "std_msgs/msg/Float32",
                                                                        Delivery.STATE, ""))
        elsewhere = TopicPublisher(robot.session, "robot2/odom", keys.ODOM)
        _wait_subscribed(odom)
        before = time.time_ns()
        sent: dict[str, list[bytes]] = {"/robot1/odom": [], keys.COLOR.ros_name("robot1"): []}
        for i in range(20):
            data = m.encode(m.odometry(T0 + i, "odom", "base", float(i), 0.0, 0.0, 0.0, 0.0))
            odom.put_bytes(data)
            sent["/robot1/odom"].append(data)
            image = m.encode(m.compressed_image(T0 + i, "cam", "jpeg", bytes([i]) * 50))
            color.put_bytes(image, frame=1000 + i)
            sent[keys.COLOR.ros_name("robot1")].append(image)
            mystery.publish(m.boolean(True))
            elsewhere.publish(m.odometry(T0, "odom", "base", 0, 0, 0, 0, 0))
            time.sleep(0.005)
        temp.publish(m.msg_class("std_msgs/msg/Float32")(data=21.5))
        assert wait_until(lambda: recorder.summary.messages >= 42, timeout_s=10.0), recorder.summary
        after = time.time_ns()
    finally:
        summary = recorder.stop()
        rec_wire.close()

    assert summary.skipped == {"robot1/mystery": 20}  # robot2/odom is outside the namespace: not even received
    got: dict[str, list] = {}
    for msg in Bag(tmp_path / "run").messages():
        got.setdefault(msg.topic, []).append(msg)
    assert [x.data for x in got["/robot1/odom"]] == sent["/robot1/odom"]
    colors = got[keys.COLOR.ros_name("robot1")]
    assert [x.data for x in colors] == sent[keys.COLOR.ros_name("robot1")]
    assert [x.frame for x in colors] == list(range(1000, 1020))
    assert all(before <= x.sent_ns <= x.log_ns <= after for x in colors)
    assert all(x.frame is None and before <= x.log_ns <= after for x in got["/robot1/odom"])
    assert [x.data for x in got["/robot1/tf_static"]] == [m.encode(static)]  # fetched: latched
    (temp_msg,) = got["/robot1/custom/temp"]
    assert temp_msg.type == "std_msgs/msg/Float32" and m.decode(temp_msg.data, temp_msg.type).data == 21.5


def test_overlapping_key_patterns_are_refused(tmp_path: Path, port: int, robot: Wire) -> None:
    cfg = _config(port)
    wire = Wire.open(cfg, "recorder")
    try:
        with pytest.raises(ConfigError, match="overlap"):
            Recorder(wire, tmp_path / "run", cfg.recording, patterns=["camera/**", "camera/color/**"])
    finally:
        wire.close()


def _timed_bag(path: Path) -> list[tuple]:
    """10 odom every 50 ms, a color frame (counter 7..11) after every second one, camera_info first."""
    rows: list[tuple] = [("/robot1/camera/color/camera_info", m.CAMERA_INFO, T0,
                          m.encode(camera_info(Intrinsics.from_config(load_config(None).camera), T0, "cam")), None, 0)]
    for i in range(10):
        t = T0 + 1_000_000 + i * 50_000_000
        rows.append(("/robot1/odom", m.ODOMETRY, t, m.encode(m.odometry(t, "odom", "base", i, 0, 0, 0, 0)), None, 0))
        if i % 2:
            rows.append((keys.COLOR.ros_name("robot1"), m.COMPRESSED_IMAGE, t + 1000,
                         m.encode(m.compressed_image(t, "cam", "jpeg", bytes([i]) * 10)), t - 5, 7 + i // 2))
    write_bag(path, rows)
    return rows


class _Collector:
    def __init__(self, wire: Wire, key_expr: str = "robot1/**") -> None:
        self.got: list[tuple[str, bytes, int | None]] = []
        self._lock = threading.Lock()
        wire.subscribe_raw(key_expr, self._on)

    def _on(self, payload: bytes, info: Any) -> None:
        with self._lock:
            self.got.append((info.key, payload, info.frame))


def _replay(robot: Wire, bag: Path, options: ReplayOptions, **cfg_sets: str):
    replayer = Replayer(robot, Bag(bag), load_config(None, overrides=list(cfg_sets.values())).recording, options)
    try:
        return replayer.run()
    finally:
        replayer.close()


def _per_key(pairs: list[tuple[str, bytes]]) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    for k, d in pairs:
        out.setdefault(k, []).append(d)
    return out


def test_timed_replay_sends_the_recorded_bytes_in_order_with_frames_and_never_early(
        tmp_path: Path, robot: Wire, probe: Wire) -> None:
    rows = _timed_bag(tmp_path / "run")
    collector = _Collector(probe)
    replayer = Replayer(robot, Bag(tmp_path / "run"), load_config(None).recording,
                        ReplayOptions(rate=2.0, wait_for="probe"))
    done: list = []
    worker = threading.Thread(target=lambda: done.append(replayer.run()))
    worker.start()
    try:
        # Before the replay starts (it waits for the probe), camera_info is answered as the robot does.
        fetched: list = []
        assert wait_until(lambda: fetched.append(probe.fetch(keys.CAMERA_INFO, timeout_s=1.0)) or fetched[-1],
                          timeout_s=10.0)
        assert m.encode(fetched[-1]) == rows[0][3]
        probe.announce("probe")
        worker.join(timeout=10.0)
    finally:
        replayer.close()
    assert wait_until(lambda: len(collector.got) == len(rows), timeout_s=5.0), len(collector.got)
    # Zenoh keeps the order per key (topics of different priorities may pass each other).
    assert _per_key([(k, d) for k, d, _f in collector.got]) == _per_key([(r[0][1:], r[3]) for r in rows])
    assert [f for k, _d, f in collector.got if k.endswith("compressed")] == [7, 8, 9, 10, 11]
    span_s = (rows[-1][2] - rows[0][2]) / 1e9
    assert done[0].wall_s >= span_s / 2.0 and done[0].recorded_s == pytest.approx(span_s)


def test_replay_selects_keys_and_a_time_range(tmp_path: Path, robot: Wire, probe: Wire) -> None:
    rows = _timed_bag(tmp_path / "run")
    collector = _Collector(probe)
    probe.announce("probe")
    # odom at 1, 51, ..., 451 ms after the first message: [0.1 s, 0.3 s] holds 101, 151, 201, 251 ms.
    summary = _replay(robot, tmp_path / "run", ReplayOptions(rate=10.0, keys=("**",), exclude=("camera/**",),
                                                             start_s=0.1, end_s=0.3, wait_for="probe"))
    expected = [r[3] for r in rows if r[0] == "/robot1/odom" and 100_000_000 <= r[2] - T0 <= 300_000_000]
    assert len(expected) == 4 and summary.messages == 4
    assert wait_until(lambda: len(collector.got) == 4, timeout_s=5.0)
    assert [d for _k, d, _f in collector.got] == expected


def _image_bag(path: Path, frames: int) -> list[int]:
    """Real JPEG/compressedDepth pairs (color first, as the robot sends them) with odom between; returns stamps."""
    codec = ImageCodec()
    rng = np.random.default_rng(3)
    rows, stamps = [], []
    for i in range(frames):
        t = T0 + i * 33_000_000
        color = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
        depth = rng.integers(500, 4000, (480, 640)).astype(np.uint16)
        rows.append(("/robot1/odom", m.ODOMETRY, t, m.encode(m.odometry(t, "odom", "base", i, 0, 0, 0, 0)), None, 0))
        rows.append((keys.COLOR.ros_name("robot1"), m.COMPRESSED_IMAGE, t + 10,
                     m.encode(codec.color_message(color, t, "cam")), t + 5, i + 1))
        rows.append((keys.DEPTH.ros_name("robot1"), m.COMPRESSED_IMAGE, t + 20,
                     m.encode(codec.depth_message(depth, t, "cam")), t + 6, i + 1))
        stamps.append(t)
    write_bag(path, rows)
    return stamps


class _SlowFrameStage:
    """Stage: takes 30 ms a frame and notes the stamps it finished (and the bus clock then)."""

    name = "slow"
    inputs = (FRAME,)
    outputs = ()

    def __init__(self) -> None:
        self.done: list[tuple[int, int]] = []

    def handle(self, topic: Any, frame: Any, now_ns: int) -> tuple:
        time.sleep(0.03)
        self.done.append((frame.stamp_ns, now_ns))
        return ()


def test_lockstep_feeds_every_frame_to_a_slow_consumer_and_acks_after_its_stages(
        tmp_path: Path, port: int, robot: Wire, probe: Wire) -> None:
    stamps = _image_bag(tmp_path / "run", 8)
    ws = WorkstationProcess(_config(port), lockstep=True)
    slow = ws.bus.add(_SlowFrameStage())
    acked_after_done: list[bool] = []

    def on_ack(msg: Any, info: Any) -> None:  # the slow stage must be done with a frame before its ack
        if msg.frame_id == keys.DEPTH.name:
            acked_after_done.append(m.stamp_ns(msg.stamp) in {s for s, _now in slow.done})

    probe.subscribe(keys.REPLAY_ACK, on_ack)
    ws.start()
    try:
        summary = _replay(robot, tmp_path / "run", ReplayOptions(lockstep=True), t="recording.lockstep_timeout_s=5")
    finally:
        ws.stop()
    assert (summary.frames, summary.ack_timeouts) == (8, 0)
    # The first color has no depth seen yet and goes alone (as live); every later one waits for its depth.
    assert [s for s, _now in slow.done] == stamps
    assert ws.pairer.paired == 7 and ws.counter.with_depth == 7
    # The bus clock is the recorded stamps, not the wall clock.
    assert [now for _s, now in slow.done] == stamps
    assert wait_until(lambda: len(acked_after_done) == 8, timeout_s=5.0) and all(acked_after_done)


def test_lockstep_without_camera_images_is_refused(tmp_path: Path, robot: Wire) -> None:
    _timed_bag(tmp_path / "run")
    with pytest.raises(BagError, match="paces by camera images"):
        Replayer(robot, Bag(tmp_path / "run"), load_config(None).recording, ReplayOptions(lockstep=True, keys=("odom",)))
