"""Fuzz every subscribed key of a live robot and workstation, and check they shrug it off.

    python bench/fuzz.py [--per-key 10000] [--seed 15]

Starts ``heeler robot`` (generated camera, kinematic base) and ``heeler workstation`` (perception and
control) on a loopback port, finds the keys they subscribe to, and sends each ``--per-key`` payloads of
five kinds, a fifth each:

* ``random``     — random bytes of random length;
* ``truncated``  — a valid message of the key's type cut short;
* ``header``     — the CDR encapsulation header followed by random bytes (reaches the deserialiser);
* ``extreme``    — a valid message with aligned words overwritten by NaN, ±inf, ±max, subnormals,
  0xFFFFFFFF and 0x7FFFFFFF (extreme values and, where a word was a length, huge lengths);
* ``huge``       — a valid message whose first string or sequence length claims ~4 GB, or (one in
  ten) a valid message made big by a 256 kB frame id.

After the cmd_vel payloads it drives flat out (the largest finite Twist, 20 Hz for 2 s): the base's
odometry must reach its speed limits and never pass them.

Every payload is also decoded here with the processes' own decoder (``decode_checked``), which says
how many each process must count as bad input. Prints per key: sent, expected bad, counted bad; the
processes' RSS at start, before and after the measured round — by default after a first, warm-up round
of as many payloads (``--warmup``): the first storm raises one-time high-water marks (allocator arenas,
Zenoh's buffers; on the robot ~+13 % during 5,000 e-stop toggles that each publish status at once) that
a second round of the same does not (0 %), so a leak shows as growth in the second; the base's peak
speeds against its limits; and exits 1 if a process
died, stopped publishing status, logged a traceback, let the base exceed its limits, grew its RSS by
10 % or more, or counted fewer bad payloads than it was sent.
"""

from __future__ import annotations

import argparse
import logging
import math
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from common import keys  # noqa: E402
from common import messages as m  # noqa: E402
from common.camera import Intrinsics, camera_info  # noqa: E402
from common.codecs import ImageCodec  # noqa: E402
from common.config import HeelerConfig, load_config  # noqa: E402
from common.errors import WireError  # noqa: E402
from common.keys import Delivery, Topic  # noqa: E402
from common.transport import BadInput, Wire, decode_checked, qos_of  # noqa: E402

KINDS = ("random", "truncated", "header", "extreme", "huge")
CDR_LE_HEADER = b"\x00\x01\x00\x00"
_EXTREME_64 = [struct.pack("<d", v) for v in (math.nan, -math.nan, math.inf, -math.inf, 1.7976931348623157e308,
                                             -1.7976931348623157e308, 5e-324, -0.0)] + [b"\xff" * 8]
_EXTREME_32 = [b"\xff\xff\xff\xff", b"\xff\xff\xff\x7f", b"\x00\x00\x00\x80", b"\x00\x00\xc0\x7f", b"\x00\x00\x80\x7f"]
HUGE_LENGTH = struct.pack("<I", 0xFFFFFFF0)


def templates(cfg: HeelerConfig) -> dict[str, Any]:
    """A valid message of every type on the wire (by type name), as a process would publish it."""
    t, h = m.msg_class, m.header(m.now_ns(), "camera")
    rng = np.random.default_rng(0)
    codec = ImageCodec.from_config(cfg.codecs)
    w, hgt = cfg.camera.width, cfg.camera.height
    color = np.ascontiguousarray(np.broadcast_to(rng.integers(0, 255, (hgt // 8, w // 8, 3), dtype=np.uint8)
                                                 .repeat(8, 0).repeat(8, 1), (hgt, w, 3)))
    person = t("heeler_msgs/msg/PersonFeatures")(
        track_id=1, u_min=100.0, v_min=50.0, u_max=200.0, v_max=400.0, distance_m=2.0, height_m=1.7, angle_h_deg=3.0,
        color=0.5, height=0.9, location=0.8, iou=0.7, score=0.6, is_target=True)
    sim_person = t("heeler_msgs/msg/SimPerson")(
        id=0, u_min=100.0, v_min=50.0, u_max=200.0, v_max=400.0, visibility=1.0, height_m=1.7, distance_m=2.0, x=1.0,
        y=0.0, yaw=0.0, top_m=1.7, full_u_min=100.0, full_v_min=50.0, full_u_max=200.0, full_v_max=400.0,
        in_image=1.0, speed_mps=1.0, walked_m=0.0, role="target", name="A")
    det = t("vision_msgs/msg/Detection2D")(
        header=h, results=[t("vision_msgs/msg/ObjectHypothesisWithPose")(
            hypothesis=t("vision_msgs/msg/ObjectHypothesis")(class_id="person", score=0.9),
            pose=t("geometry_msgs/msg/PoseWithCovariance")(
                pose=m.odometry(0, "", "", 0, 0, 0, 0, 0).pose.pose, covariance=np.zeros(36)))],
        bbox=t("vision_msgs/msg/BoundingBox2D")(
            center=t("vision_msgs/msg/Pose2D")(position=t("vision_msgs/msg/Point2D")(x=150.0, y=200.0), theta=0.0),
            size_x=100.0, size_y=350.0), id="1")
    return {
        m.TWIST: m.twist(0.2, 0.1),
        m.BOOL: m.boolean(False),
        m.RESUME: m.resume(m.now_ns(), m.RESUME_MANUAL, 1, 1),
        m.ODOMETRY: m.odometry(m.now_ns(), "odom", "base_link", 1.0, 0.5, 0.3, 0.2, 0.1),
        m.TARGET_STATE: t(m.TARGET_STATE)(
            header=h, frame=1, state=2, track_id=1, u_min=100.0, v_min=50.0, u_max=200.0, v_max=400.0, distance_m=2.0,
            angle_rad=0.05, confidence=0.9, people=[person, person], target_height_m=1.7, frames_lost=0,
            selection_epoch=1, predicted=False),
        m.SELECT_TARGET: t(m.SELECT_TARGET)(header=h, mode=0, u=w // 2, v=hgt // 2, track_id=1),
        m.COMPRESSED_IMAGE + "#color": codec.color_message(color, m.now_ns(), "camera"),
        m.COMPRESSED_IMAGE + "#depth": codec.depth_message(np.full((hgt, w), 2000, np.uint16), m.now_ns(), "camera"),
        m.CAMERA_INFO: camera_info(Intrinsics.from_config(cfg.camera), m.now_ns(), "camera"),
        m.LASER_SCAN: m.laser_scan(m.now_ns(), "laser", angle_min=-math.pi, angle_increment=math.pi / 180,
                                   ranges=np.linspace(0.2, 5.0, 360), range_min=0.15, range_max=12.0),
        m.DETECTION2D_ARRAY: t(m.DETECTION2D_ARRAY)(header=h, detections=[det]),
        m.DIAGNOSTIC_ARRAY: m.diagnostic_array(m.now_ns(), [m.diagnostic_status("x", 0, "ok", {"a": 1})]),
        m.SIM_TRUTH: t(m.SIM_TRUTH)(
            header=h, frame=1, target_id=0, robot_x=0.0, robot_y=0.0, robot_yaw=0.0, people=[sim_person],
            sim_time_s=1.0, scenario="s", seed=1, goal_x_min=0.0, goal_y_min=0.0, goal_x_max=1.0, goal_y_max=1.0,
            target_path_m=1.0, target_walked_m=0.0, robot_travelled_m=0.0, collisions=0, last_collision=""),
        m.HEADER: h,
    }


def template_of(topic: Topic, table: dict[str, Any]) -> Any:
    if topic.type == m.COMPRESSED_IMAGE:
        return table[m.COMPRESSED_IMAGE + ("#depth" if topic is keys.DEPTH else "#color")]
    return table[topic.type]


def _overwrite(data: bytearray, rng: np.random.Generator, words: int) -> None:
    """Overwrite ``words`` random aligned 4- or 8-byte words after the encapsulation header with extremes."""
    body = len(data) - 4
    for _ in range(words):
        if body >= 8 and rng.random() < 0.5:
            at = 4 + 8 * int(rng.integers(0, body // 8))
            data[at:at + 8] = _EXTREME_64[int(rng.integers(0, len(_EXTREME_64)))]
        elif body >= 4:
            at = 4 + 4 * int(rng.integers(0, body // 4))
            data[at:at + 4] = _EXTREME_32[int(rng.integers(0, len(_EXTREME_32)))]


def _huge(msg: Any, valid: bytes, rng: np.random.Generator) -> bytes:
    """A length word claiming ~4 GB (the first string/sequence: header.frame_id at byte 12 when there is a
    header), or one message in ten made big (a 256 kB frame id) but valid."""
    if hasattr(msg, "header") and rng.random() < 0.1:
        big = m.msg_class(m.HEADER)(stamp=msg.header.stamp, frame_id="f" * 262_144)
        return m.encode(type(msg)(**{**{f: getattr(msg, f) for f in msg.__dataclass_fields__ if f != "__msgtype__"},
                                     "header": big}))
    data = bytearray(valid)
    at = 12 if hasattr(msg, "header") else 4 * int(rng.integers(1, max(2, len(data) // 4)))
    data[at:at + 4] = HUGE_LENGTH
    return bytes(data)


def payloads(msg: Any, n: int, rng: np.random.Generator) -> list[tuple[str, bytes]]:
    """``n`` fuzz payloads for the type of ``msg`` (kinds in turn)."""
    valid = m.encode(msg)
    out: list[tuple[str, bytes]] = []
    for i in range(n):
        kind = KINDS[i % len(KINDS)]
        if kind == "random":
            p = rng.bytes(int(rng.integers(0, 2 * len(valid) + 8)))
        elif kind == "truncated":
            p = valid[: int(rng.integers(0, len(valid)))]
        elif kind == "header":
            p = CDR_LE_HEADER + rng.bytes(int(rng.integers(0, 2 * len(valid))))
        elif kind == "extreme":
            data = bytearray(valid)
            _overwrite(data, rng, int(rng.integers(1, 4)))
            p = bytes(data)
        else:
            p = _huge(msg, valid, rng)
        out.append((kind, p))
    return out


def is_bad(payload: bytes, typename: str) -> bool:
    """Whether the processes' decoder refuses ``payload`` (what they must count)."""
    try:
        decode_checked(payload, typename)
    except WireError:
        return True
    return False


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Watch:
    """A test-side client: status of every process, and odometry (peak speeds, non-finite values)."""

    def __init__(self, cfg: HeelerConfig) -> None:
        self.wire = Wire.open(cfg, "watch")
        self.wire.bad_input = BadInput(logger=logging.getLogger("fuzz.watch"))  # it sees the fuzz too; quietly
        self._lock = threading.Lock()
        self.status: dict[str, dict[str, str]] = {}
        self.status_at: dict[str, float] = {}
        self.peak = (0.0, 0.0)
        self.odom_bad = 0
        self.odom_count = 0
        self.odom_open = True  # False once odom itself is fuzzed
        self.wire.subscribe(keys.STATUS, self._on_status)
        self.wire.subscribe(keys.ODOM, self._on_odom)

    def _on_status(self, msg: Any, info: Any) -> None:
        now = time.monotonic()
        with self._lock:
            for st in msg.status:
                self.status[st.name] = m.status_values(st)
                self.status_at[st.name] = now

    def _on_odom(self, msg: Any, info: Any) -> None:
        vx, wz = float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z)
        with self._lock:
            if not self.odom_open:
                return
            self.odom_count += 1
            if not (math.isfinite(vx) and math.isfinite(wz)):
                self.odom_bad += 1
                return
            self.peak = (max(self.peak[0], abs(vx)), max(self.peak[1], abs(wz)))

    def value(self, name: str, key: str, default: str = "0") -> str:
        with self._lock:
            return self.status.get(name, {}).get(key, default)

    def fresh(self, name: str, within_s: float) -> bool:
        with self._lock:
            return time.monotonic() - self.status_at.get(name, -math.inf) <= within_s

    def close(self) -> None:
        self.wire.close()


@dataclass
class KeyResult:
    topic: Topic
    process: str  # the status that counts its bad input
    decoders: int = 1  # subscriptions of that process that decode the key (each counts a bad payload)
    sent: dict[str, int] = field(default_factory=dict)
    bad: dict[str, int] = field(default_factory=dict)
    counted: int = 0
    rss_after_kb: dict[str, int] = field(default_factory=dict)  # of each process once this key was done

    @property
    def refused(self) -> int:
        """Payloads the decoder refuses."""
        return sum(self.bad.values())

    @property
    def expected(self) -> int:
        """Bad inputs the process must count."""
        return self.decoders * self.refused


@dataclass
class FuzzResult:
    keys: list[KeyResult]
    rss_start_kb: dict[str, int]  # once both were up
    rss_before_kb: dict[str, int]  # after the warm-up round (= start without one)
    rss_after_kb: dict[str, int]
    peak: tuple[float, float]
    limits: tuple[float, float]
    odom_bad: int
    alive: dict[str, bool]
    status_fresh: dict[str, bool]
    tracebacks: dict[str, list[str]]
    seconds: float

    def problems(self, *, rss: bool = True) -> list[str]:
        """What went wrong; ``rss=False`` leaves out memory growth (a short run is all warm-up)."""
        out = [f"{name} died" for name, up in self.alive.items() if not up]
        out += [f"{name} stopped publishing status" for name, ok in self.status_fresh.items() if not ok]
        out += [f"{name} logged {len(tb)} traceback(s), first: {tb[0]}" for name, tb in self.tracebacks.items() if tb]
        if self.odom_bad or self.peak[0] > self.limits[0] + 1e-6 or self.peak[1] > self.limits[1] + 1e-6:
            out.append(f"base exceeded its limits: peak {self.peak}, limits {self.limits}, non-finite odom {self.odom_bad}")
        elif self.peak[0] < 0.95 * self.limits[0] or self.peak[1] < 0.95 * self.limits[1]:
            out.append(f"the base never reached its limits driving flat out (peak {self.peak}): the check saw nothing")
        for name, before in self.rss_before_kb.items() if rss else ():
            if self.rss_after_kb[name] >= 1.10 * before:
                out.append(f"{name} RSS grew {before} → {self.rss_after_kb[name]} kB")
        for k in self.keys:
            if k.counted < k.expected:
                out.append(f"{k.topic.name}: {k.counted} bad input(s) counted, {k.expected} sent")
            for kind in ("random", "truncated"):
                if k.bad.get(kind, 0) != k.sent.get(kind, 0):
                    out.append(f"{k.topic.name}: {k.sent[kind] - k.bad[kind]} {kind} payload(s) decoded as valid")
        return out

    def report(self) -> str:
        lines = [f"{'key':<40}{'process':<22}" + "".join(f"{k:>10}" for k in KINDS) + f"{'bad':>8}{'counted':>9}"]
        for k in self.keys:
            lines.append(f"{k.topic.name:<40}{k.process:<22}"
                         + "".join(f"{k.bad.get(kind, 0):>5}/{k.sent.get(kind, 0):<4}" for kind in KINDS)
                         + f"{k.refused:>8}{k.counted:>9}" + (f" (decoded {k.decoders}x)" if k.decoders > 1 else ""))
        lines.append("(per kind: refused by the decoder / sent; counted: bad inputs the process counted)")
        for name, before in self.rss_before_kb.items():
            after = self.rss_after_kb[name]
            lines.append(f"RSS {name}: {self.rss_start_kb[name] / 1024:.1f} MB at start, {before / 1024:.1f} MB "
                         f"before, {after / 1024:.1f} MB after ({100.0 * (after - before) / before:+.1f} %; "
                         f"{100.0 * (after - self.rss_start_kb[name]) / self.rss_start_kb[name]:+.1f} % since start)")
        lines.append(f"base peak |vx| {self.peak[0]:.3f} m/s (limit {self.limits[0]}), |wz| {self.peak[1]:.3f} rad/s "
                     f"(limit {self.limits[1]}), non-finite odometry {self.odom_bad}")
        lines.append(f"processes alive: {self.alive}; status still published: {self.status_fresh}; "
                     f"tracebacks: { {n: len(t) for n, t in self.tracebacks.items()} }; {self.seconds:.1f} s")
        return "\n".join(lines)


# Who subscribes to what in the fuzzed set-up, and which status counts its bad input. The workstation
# runs perception and control (color, depth, select, odom, scan) and serves the browser page (--ui: target,
# detections, scan, odom, status), so odometry and the scan are decoded — and their bad payloads counted —
# twice there.
DECODED_TWICE = (keys.ODOM, keys.SCAN)
SUBSCRIBERS: dict[str, tuple[Topic, ...]] = {
    "robot/wire": (keys.CMD_VEL, keys.ESTOP, keys.RESUME),
    "workstation/streams": (keys.COLOR, keys.DEPTH, keys.SELECT, keys.TARGET, keys.DETECTIONS, keys.SCAN, keys.STATUS,
                            keys.ODOM),  # last: from then on the base's odometry cannot be told from the fuzz
}


def _start(args: Sequence[str], log: Path) -> subprocess.Popen:
    with log.open("w") as fh:
        return subprocess.Popen([sys.executable, "-m", "common.cli", *args], cwd=REPO, stdout=fh, stderr=subprocess.STDOUT)


def _wait(predicate: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def _tracebacks(log: Path) -> list[str]:
    lines = log.read_text(errors="replace").splitlines()
    return [lines[i + 1] if i + 1 < len(lines) else ln for i, ln in enumerate(lines)
            if "Traceback" in ln or "handler of" in ln or "status provider failed" in ln]


def _subscribed(session: Any, topics: Sequence[Topic], namespace: str) -> list[Topic]:
    """The topics some process subscribes to (a publisher of this client matches a subscriber)."""
    pubs = {t: session.declare_publisher(t.key(namespace)) for t in topics}
    _wait(lambda: all(p.matching_status.matching for p in pubs.values()), 10.0)
    found = [t for t, p in pubs.items() if p.matching_status.matching]
    for p in pubs.values():
        p.undeclare()
    return found


def _drive_flat_out(wire: Wire, pub: Any, *, seconds: float) -> None:
    """The largest finite command at 20 Hz, then a stop: the base must reach its limits and not pass them.

    The e-stop is released first (an earlier round's fuzzed ``estop`` may have left it engaged)."""
    wire.publish(keys.ESTOP, m.boolean(False))
    wire.publish(keys.RESUME, m.resume(m.now_ns(), m.RESUME_MANUAL, time.time_ns()))
    flat_out, stop = m.encode(m.twist(1.7976931348623157e308, -1.7976931348623157e308)), m.encode(m.twist(0.0, 0.0))
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pub.put(flat_out)
        time.sleep(0.05)
    for _ in range(3):
        pub.put(stop)


def _fuzz_round(watch: Watch, procs: dict[str, subprocess.Popen], namespace: str, per_key: int,
                rng: np.random.Generator, table: dict[str, Any], *, topics: Sequence[Topic] | None = None,
                flat_out: bool = True, progress: Callable[[str], None] = lambda s: None) -> list[KeyResult]:
    """Send ``per_key`` payloads on each subscribed key (``topics``: only these); per key, wait until the
    process has counted what its decoder must refuse (progress, not a fixed time) and sample the RSS."""
    results: list[KeyResult] = []
    for status_name, subscribed in SUBSCRIBERS.items():
        for topic in subscribed:
            if topics is not None and topic not in topics:
                continue
            res = KeyResult(topic, status_name, decoders=2 if topic in DECODED_TWICE else 1)
            results.append(res)
            key = topic.key(namespace)
            before = int(watch.value(status_name, f"bad:{key}"))
            if topic is keys.ODOM:
                time.sleep(0.5)  # the base's last odometry before the fuzz arrives first
                watch.odom_open = False
            # reliable and blocking, so every payload arrives (the count is checked exactly)
            pub = watch.wire.session.declare_publisher(key, **{**qos_of(Delivery.CONTROL), "express": False})
            for kind, payload in payloads(template_of(topic, table), per_key, rng):
                res.sent[kind] = res.sent.get(kind, 0) + 1
                res.bad[kind] = res.bad.get(kind, 0) + is_bad(payload, topic.type)
                pub.put(payload)
            if topic is keys.CMD_VEL and flat_out:
                _drive_flat_out(watch.wire, pub, seconds=2.0)
            pub.undeclare()
            _wait(lambda: int(watch.value(status_name, f"bad:{key}")) - before >= res.expected, 60.0)
            res.counted = int(watch.value(status_name, f"bad:{key}")) - before
            res.rss_after_kb = {name: rss_kb(p.pid) if p.poll() is None else 0 for name, p in procs.items()}
            progress(f"{topic.name}: sent {per_key}, RSS {res.rss_after_kb} kB")
    return results


def run(per_key: int, *, seed: int = 15, warmup: int = 0, settle_s: float = 3.0, log_dir: Path | None = None,
        progress: Callable[[str], None] = lambda s: None) -> FuzzResult:
    """Fuzz a fresh robot + workstation with ``per_key`` payloads per subscribed key.

    ``warmup``: first send this many per key (but odometry) and take the "before" RSS after that, so the
    growth measured is the fuzz's, not the processes' start-up (allocator arenas, first large messages)."""
    t0 = time.monotonic()
    port = _free_port()
    ep = [f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]', f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]']
    sets = [*ep, "camera.fps=5", "status.bad_input_log_period_s=5"]
    cfg = load_config(None, overrides=sets)
    tmp = Path(log_dir or tempfile.mkdtemp(prefix="heeler-fuzz-"))
    procs = {"robot": _start(["robot", *sum((["--set", s] for s in sets), [])], tmp / "robot.log")}
    watch = Watch(cfg)
    try:
        if not _wait(lambda: watch.fresh("robot/wire", 2.0), 60.0):
            raise SystemExit(f"the robot did not come up: {(tmp / 'robot.log').read_text()[-2000:]}")
        procs["workstation"] = _start(["workstation", "--ui", f"127.0.0.1:{_free_port()}",
                                       *sum((["--set", s] for s in sets), [])], tmp / "workstation.log")
        if not _wait(lambda: watch.fresh("workstation/streams", 2.0) and
                     int(watch.value("workstation/streams", "frames")) >= 3, 90.0):
            raise SystemExit(f"the workstation did not come up: {(tmp / 'workstation.log').read_text()[-2000:]}")
        wanted = [t for topics in SUBSCRIBERS.values() for t in topics]
        found = _subscribed(watch.wire.session, wanted, cfg.robot.namespace)
        missing = [t.name for t in wanted if t not in found]
        if missing:
            raise SystemExit(f"nobody subscribes to {missing}: the set-up is not what this bench fuzzes")
        table = templates(cfg)
        rss_start = {name: rss_kb(p.pid) for name, p in procs.items()}
        if warmup:
            _fuzz_round(watch, procs, cfg.robot.namespace, warmup, np.random.default_rng(seed + 1), table,
                        topics=[t for t in wanted if t is not keys.ODOM], flat_out=False)
        rss_before = {name: rss_kb(p.pid) for name, p in procs.items()}
        results = _fuzz_round(watch, procs, cfg.robot.namespace, per_key, np.random.default_rng(seed), table,
                              progress=progress)
        time.sleep(settle_s)  # both must still be publishing status after the storm
        fresh = {name: watch.fresh(name, 2.5 * cfg.status.period_s) for name in SUBSCRIBERS}
        rss_after = {name: rss_kb(p.pid) if p.poll() is None else 0 for name, p in procs.items()}
        alive = {name: p.poll() is None for name, p in procs.items()}
        return FuzzResult(results, rss_start, rss_before, rss_after, watch.peak,
                          (cfg.base.max_linear, cfg.base.max_angular), watch.odom_bad, alive, fresh, {},
                          time.monotonic() - t0)
    finally:
        watch.close()
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(2)
        for name, p in procs.items():
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()


logging.getLogger("fuzz.watch").setLevel(logging.ERROR)


def run_checked(per_key: int, **kwargs: Any) -> FuzzResult:
    """:func:`run`, with the processes' logs scanned for tracebacks once they have exited."""
    log_dir = Path(tempfile.mkdtemp(prefix="heeler-fuzz-"))
    result = run(per_key, log_dir=log_dir, **kwargs)
    result.tracebacks = {name: _tracebacks(log_dir / f"{name}.log") for name in ("robot", "workstation")}
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-key", type=int, default=10_000, help="payloads per subscribed key (default 10000)")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--warmup", type=int, default=None,
                    help="payloads per key sent first, in a round of their own; RSS 'before' is taken after it "
                         "(default: as many as --per-key, so the growth shown is a second round's; 0: none)")
    args = ap.parse_args()
    warmup = args.per_key if args.warmup is None else args.warmup
    result = run_checked(args.per_key, seed=args.seed, warmup=warmup, progress=lambda s: print(s, flush=True))
    print(result.report())
    problems = result.problems()
    for p in problems:
        print("PROBLEM:", p)
    print("crashes: 0" if all(result.alive.values()) and not any(result.tracebacks.values()) else "crashes: yes")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
