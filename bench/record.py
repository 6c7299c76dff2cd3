"""Recorder benchmark: how much faster than the robot streams can `heeler record` write?

    python bench/record.py [--seconds 8] [--frames 20]

The robot's stream rate is measured, not assumed: simulator frames (corridor_blue) are
encoded as the robot encodes them (JPEG color, compressedDepth PNG), with LiDAR scans,
odometry, sim/truth and status at their configured rates. That message mix then goes

1. straight into the BagWriter (the disk path alone, in this process), and
2. through the real recorder: `heeler record` in its own process, fed over Zenoh on
   loopback by this process publishing the mix as fast as it can (reliable, blocking):
   its receive rate (first to last receive time) and its writer thread's rate (bytes over
   the time the thread spent writing and flushing, from the recorder's summary).

Throughput (MB/s, messages/s) of each, side by side with the robot's rate, as headroom
ratios (>1: the recorder keeps up with that much to spare).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from common import keys  # noqa: E402
from common import messages as m  # noqa: E402
from common.codecs import ImageCodec  # noqa: E402
from common.config import load_config  # noqa: E402
from common.keys import Topic  # noqa: E402
from common.recording.bag import Bag  # noqa: E402
from common.recording.bagwriter import BagWriter  # noqa: E402
from common.recording.topics import lockstep_topic, offered_qos  # noqa: E402
from common.transport import TopicPublisher, Wire  # noqa: E402


_T0 = 1_700_000_000_000_000_000


@dataclass(frozen=True)
class Stream:
    topic: Topic
    rate_hz: float
    payloads: list[bytes]

    @property
    def mean_bytes(self) -> float:
        return sum(map(len, self.payloads)) / len(self.payloads)


def robot_streams(frames: int) -> list[Stream]:
    """The simulated robot's streams: real encoded payloads, configured rates."""
    from robot_side.sim.world import SimWorld

    cfg = load_config(None, overrides=['sim.scenario="corridor_blue"'])
    world = SimWorld.from_config(cfg)
    codec = ImageCodec.from_config(cfg.codecs)
    from common.camera import Intrinsics, camera_info
    from common.ros.frames import RobotFrames, odom_transform
    from robot_side.base.covariance import OdometryCovariance

    frames_of = RobotFrames.from_config(cfg)
    intrinsics = Intrinsics.from_config(cfg.camera)
    cov = OdometryCovariance(cfg.base, cfg.roboclaw)
    color, depth, truth, scans, odom, tf, infos = [], [], [], [], [], [], []
    for i in range(frames):
        world.advance(1.0 / cfg.camera.fps)
        stamp = 1_000_000_000_000 + i * 33_333_333
        f = world.render(stamp)
        color.append(m.encode(codec.color_message(f.color, stamp, cfg.camera.frame_id)))
        depth.append(m.encode(codec.depth_message(f.depth_mm, stamp, cfg.camera.frame_id)))
        truth.append(m.encode(f.truth))
        scans.append(m.encode(world.scan(stamp)))
        odom.append(m.encode(m.odometry(stamp, frames_of.odom, frames_of.base, i * 0.01, 0.0, 0.0, 0.3, 0.0,
                                        pose_covariance=cov.pose_covariance(),
                                        twist_covariance=cov.twist_covariance(0.3, 0.0))))
        tf.append(m.encode(m.tf_message([odom_transform(frames_of, stamp, i * 0.01, 0.0, 0.0)])))
        infos.append(m.encode(camera_info(intrinsics, stamp, frames_of.color_optical)))
    status = [m.encode(m.diagnostic_array(1, [m.diagnostic_status("robot/base", 0, "ok", {"a": 1, "b": 2.5})]))]
    fps = cfg.camera.fps
    return [Stream(keys.COLOR, fps, color), Stream(keys.DEPTH, fps, depth), Stream(keys.SIM_TRUTH, fps, truth),
            Stream(keys.SCAN, cfg.sim.lidar_rate_hz, scans), Stream(keys.ODOM, cfg.base.odom_rate_hz, odom),
            Stream(keys.TF, cfg.base.odom_rate_hz, tf), Stream(keys.CAMERA_INFO, fps, infos),
            Stream(keys.DEPTH_CAMERA_INFO, fps, infos), Stream(keys.STATUS, 1.0, status)]


def schedule(streams: list[Stream], seconds: float) -> list[tuple[int, Stream, bytes]]:
    """The messages of ``seconds`` of streaming, in time order: (time ns, stream, payload)."""
    out = []
    for s in streams:
        for k in range(int(seconds * s.rate_hz)):
            out.append((_T0 + int(k * 1e9 / s.rate_hz), s, s.payloads[k % len(s.payloads)]))
    out.sort(key=lambda x: x[0])
    return out


def disk_path(messages: list[tuple[int, Stream, bytes]], folder: Path) -> tuple[float, int, int]:
    """Seconds, bytes, messages for the BagWriter alone (flushed every 1 s of recorded time, as recording)."""
    writer = BagWriter(folder / "bag")
    writer.open()
    conns = {s.topic.name: writer.add_topic(s.topic.ros_name("robot1"), s.topic.type, qos=[offered_qos(s.topic)])
             for s in {id(s): s for _t, s, _d in messages}.values()}
    t0 = time.perf_counter()
    next_flush = _T0 + 1_000_000_000
    for t, s, data in messages:
        writer.write_message(conns[s.topic.name], t, data, publish_ns=t - 1, sequence=1)
        if t >= next_flush:
            writer.flush()
            next_flush += 1_000_000_000
    writer.close()
    return time.perf_counter() - t0, sum(len(d) for _t, _s, d in messages), len(messages)


def through_recorder(messages: list[tuple[int, Stream, bytes]], folder: Path) -> tuple[float, float, int, int, str]:
    """Seconds from first to last receive, seconds the writer was busy, bytes and messages `heeler record` kept."""
    port = _free_port()
    sets = [f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]', f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]']
    robot = Wire.open(load_config(None, overrides=sets), "robot")
    up = threading.Event()
    robot.watch_alive("recorder", lambda _k, alive: up.set() if alive else None)
    bag = folder / "recorded"
    proc = subprocess.Popen([sys.executable, "-m", "common.cli", "-q", "record", "-o", str(bag),
                             *sum((["--set", s] for s in sets), [])], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        if not up.wait(60):
            raise SystemExit("the recorder did not come up")
        pubs = {}
        for _t, s, _d in messages:
            if s.topic.name not in pubs:
                pubs[s.topic.name] = TopicPublisher(robot.session, robot.key(s.topic), lockstep_topic(s.topic))
        while not all(p.has_subscribers for p in pubs.values()):
            time.sleep(0.02)
        for i, (_t, s, data) in enumerate(messages):
            pubs[s.topic.name].put_bytes(data, frame=i)
        time.sleep(1.5)  # the recorder drains its queue
        proc.send_signal(signal.SIGINT)
        out, _err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        robot.close()
    first = last = None
    size = count = 0
    for msg in Bag(bag).messages():
        if msg.frame is None:
            continue  # the recorder's own status
        first = msg.log_ns if first is None else first
        last = msg.log_ns
        size += len(msg.data)
        count += 1
    busy = re.search(r"writer busy ([0-9.]+) s", out)
    return ((last or 0) - (first or 0)) / 1e9, float(busy.group(1)) if busy else float("nan"), size, count, out.strip()


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="seconds of robot streams to push through")
    parser.add_argument("--frames", type=int, default=20, help="distinct simulator frames to encode")
    args = parser.parse_args()

    streams = robot_streams(args.frames)
    robot_bps = sum(s.rate_hz * s.mean_bytes for s in streams)
    robot_mps = sum(s.rate_hz for s in streams)
    print("robot streams (corridor_blue, encoded as the robot does):")
    for s in streams:
        print(f"  {s.topic.name:<40} {s.rate_hz:6.1f} Hz  {s.mean_bytes / 1e3:8.1f} kB  "
              f"{s.rate_hz * s.mean_bytes / 1e6:6.2f} MB/s")
    print(f"  {'total':<40} {robot_mps:6.1f} msg/s {'':>9}  {robot_bps / 1e6:6.2f} MB/s")

    messages = schedule(streams, args.seconds)
    folder = Path(tempfile.mkdtemp(prefix="heeler-bench-record-"))
    try:
        results = [("BagWriter alone (disk path)", *disk_path(messages, folder))]
        small = [x for x in messages if x[1].topic is keys.ODOM] * 50  # per-message cost: odometry only
        small = [(_T0 + i * 1_000_000, s, d) for i, (_t, s, d) in enumerate(small)]
        results.append(("BagWriter alone, odometry only", *disk_path(small, folder / "small")))
        span, busy, size, count, line = through_recorder(messages, folder)
        results.append(("heeler record, receiving (Zenoh loopback)", span, size, count))
        results.append(("heeler record, its writer thread", busy, size, count))
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"\n{args.seconds:.0f} s of streams = {len(messages)} messages, "
          f"{sum(len(d) for _t, _s, d in messages) / 1e6:.1f} MB; recorder said: {line}")
    print(f"{'':<40} {'MB/s':>8} {'msg/s':>9} {'headroom MB':>12} {'headroom msg':>13}")
    for name, secs, size, count in results:
        bps, mps = size / secs, count / secs
        mb_ratio = f"{bps / robot_bps:11.1f}x" if "only" not in name else f"{'-':>12}"  # another mix: msg/s only
        print(f"{name:<40} {bps / 1e6:8.1f} {mps:9.0f} {mb_ratio} {mps / robot_mps:12.1f}x")
    print(f"end to end: {count} of {len(messages)} messages recorded ({len(messages) - count} lost); receiving is "
          "bounded by this process's publishing, the writer thread by the disk path")
    os._exit(0)  # zenoh's threads can keep a finished interpreter waiting


if __name__ == "__main__":
    main()
