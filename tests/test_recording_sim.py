"""A recorded `heeler sim` run: third-party decoding, bytes as published, lockstep replays into the workstation.

One module fixture records a few seconds of the simulated robot with a live workstation
running, as separate processes over Zenoh on loopback; the tests replay it with
`heeler replay --lockstep` into `heeler workstation --lockstep`.
"""

from __future__ import annotations

import math

import hashlib
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from common import keys
from common import messages as m
from common.config import load_config
from common.recording.bag import Bag, header_stamp_ns
from common.transport import Wire
from tests.conftest import REPO, endpoint_overrides, free_port, heeler, wait_until
from tests.recording_util import to_plain

ROBOT_KEYS = ("camera/**", "scan", "odom", "sim/truth")  # what the robot publishes; the rest is the workstation's
# The live run lasts until its workstation has judged LIVE_FRAMES frames (about 4 s at 5 fps on an idle
# machine; a loaded machine must not make the live workstation skip a frame) and tracked its target on
# TRACKED_FRAMES of them: progress by work done. The world's clock starts once the workstation is alive and
# the world runs slower while it judges late (sim.wait_for_workstation_s, sim.pace_lag_s: docs/sim.md, paced),
# so a loaded machine sees the same scene as an idle one, not a target that walked off while it warmed up.
LIVE_FRAMES = 20
TRACKED_FRAMES = 8
LIVE_TIMEOUT_S = 120.0  # wall seconds for those frames: only a broken pipeline takes this long
PACE_LAG_S = 0.25  # a frame (at 5 fps) and 50 ms
MIN_COMPARED_ROWS = 8  # the live TargetStates a replay is compared with, at least (else the test skips)
# The workstation follows (the simulator's truth as detector, auto-selection), so the TargetStates it
# publishes live and in lockstep replay carry real decisions: selection, tracks, boxes, distances.
# The paper mode: its decisions hold to the bit between the live run and a replay. The identity mode (the default)
# weighs where people stand in the odometry frame, from the pose at each frame's stamp; live, that pose is the last
# odometry received when the frame is handled, and whether the odometry of the frame's own stamp came before it
# is the network's order, which the recorder (another subscriber) does not share. Replayed, one confidence in the
# sequence differed (0.528 against 0.605 at its 8th TargetState; every state, track and box equal). Perception
# waiting for the odometry that covers a frame's stamp would make it exact; not done yet (docs/recording.md).
FOLLOW = ("--set", "detector.kind=oracle", "--set", "perception.auto_select=nearest",
          "--set", "perception.auto_select_frames=5", "--set", 'identifier.mode="paper"')


def _stop(proc: subprocess.Popen, *, timeout_s: float = 15.0) -> tuple[int, str, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


class _Probe:
    """A test-side client: raw samples, liveliness, acks and TargetStates."""

    def __init__(self, cfg: Any) -> None:
        self.wire = Wire.open(cfg, "probe")
        self.raw: dict[str, list[bytes]] = {}
        self.acks: list[tuple[str, int]] = []
        self.targets: list[Any] = []
        self.alive: set[str] = set()
        self._lock = threading.Lock()

    def record_raw(self) -> None:
        def on(payload: bytes, info: Any) -> None:
            with self._lock:
                self.raw.setdefault(info.key, []).append(payload)
        self.wire.subscribe_raw("robot1/**", on)

    def received(self, key: str) -> list[bytes]:
        """The payloads received on ``key`` so far (a copy)."""
        with self._lock:
            return list(self.raw.get(key, ()))

    def watch(self, *roles: str) -> None:
        for role in roles:
            self.wire.watch_alive(role, lambda _k, up, role=role: self.alive.add(role) if up else None)

    def lockstep_outputs(self) -> None:
        self.wire.subscribe(keys.REPLAY_ACK, lambda msg, _i: self.acks.append((msg.frame_id, m.stamp_ns(msg.stamp))))
        self.wire.subscribe(keys.TARGET, lambda msg, _i: self.targets.append(msg))

    def close(self) -> None:
        self.wire.close()


class _LiveVerdicts:
    """The live workstation's progress: the TargetStates (one per judged frame) the probe received."""

    def __init__(self, probe: _Probe, namespace: str) -> None:
        self._probe = probe
        self._key = namespace + "/" + keys.TARGET.name
        self.frames = self.tracked = 0

    def enough(self) -> bool:
        states = [m.decode(p, m.TARGET_STATE) for p in self._probe.received(self._key)]
        self.frames = len(states)
        self.tracked = sum(s.state == s.TRACKING for s in states)
        return self.frames >= LIVE_FRAMES and self.tracked >= TRACKED_FRAMES


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("recording_sim")
    port = free_port()
    ep = endpoint_overrides(port)
    cfg = load_config(None, overrides=[s for s in ep if s != "--set"])
    bag = tmp / "run"
    sim = heeler("sim", "--scenario", "corridor_blue", "--seed", "3", "--set", "camera.fps=5",
                 "--set", f"sim.wait_for_workstation_s={LIVE_TIMEOUT_S:g}", "--set", f"sim.pace_lag_s={PACE_LAG_S}", *ep)
    procs = [sim]
    probe = None
    try:
        probe = _Probe(cfg)
        probe.record_raw()
        probe.watch("robot", "recorder", "workstation")
        assert wait_until(lambda: "robot" in probe.alive, timeout_s=60.0), "the simulator did not come up"
        recorder = heeler("record", "-o", str(bag), *ep)
        procs.append(recorder)
        assert wait_until(lambda: "recorder" in probe.alive, timeout_s=60.0), "the recorder did not come up"
        live = heeler("workstation", *FOLLOW, *ep)  # after the recorder: the bag holds every frame the live run saw
        procs.append(live)
        assert wait_until(lambda: "workstation" in probe.alive, timeout_s=60.0), "the workstation did not come up"
        judged = _LiveVerdicts(probe, cfg.robot.namespace)
        assert wait_until(judged.enough, timeout_s=LIVE_TIMEOUT_S, interval_s=0.1), \
            f"the live workstation judged {judged.frames} frames, tracked on {judged.tracked}"
        _stop(live)
        time.sleep(0.3)  # the recorder takes the live run's last outputs
        rec_rc, rec_out, rec_err = _stop(recorder)
        _stop(sim)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        if probe is not None:
            probe.close()
    assert rec_rc == 0, rec_err
    yield dict(tmp=tmp, ep=ep, cfg=cfg, bag=bag, published=probe.raw, record_out=rec_out)


def _lockstep_replay(run: dict, name: str, *extra: str) -> dict:
    """Replay the recording in lockstep into a `heeler workstation --lockstep`; what it acked and published."""
    frames = run["tmp"] / name
    replay = heeler("replay", str(run["bag"]), "--lockstep", "--keys", *ROBOT_KEYS, "--wait-for", "probe",
                    "--set", "recording.lockstep_timeout_s=20", *extra, *run["ep"])
    ws = probe = None
    try:
        probe = _Probe(run["cfg"])  # waits for the replayer, which stands in for the robot
        probe.lockstep_outputs()
        probe.wire.announce("probe")
        ws = heeler("workstation", "--lockstep", "--save-frames", str(frames), *FOLLOW, *run["ep"])
        out, err = replay.communicate(timeout=120)
        assert replay.returncode == 0, err
        time.sleep(0.3)  # the last TargetState
    finally:
        for p in (replay, ws):
            if p is not None and p.poll() is None:
                _stop(p)
        if probe is not None:
            probe.close()
    hashes = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(frames.glob("*.png"))}
    return dict(acks=probe.acks, targets=probe.targets, frames=hashes, out=out)


def test_a_recorded_sim_run_holds_the_published_bytes_and_every_message_decodes_with_mcap(sim_run) -> None:
    bag = sim_run["bag"]
    assert "messages" in sim_run["record_out"]
    with Reader(bag) as reader:  # SIGINT closed it: metadata.yaml and summaries are there
        recorded = {c.topic: c.msgcount for c in reader.connections}
    for topic in (keys.COLOR, keys.DEPTH, keys.CAMERA_INFO, keys.DEPTH_CAMERA_INFO, keys.SCAN, keys.ODOM, keys.TF,
                  keys.TF_STATIC, keys.SIM_TRUTH, keys.STATUS):
        assert recorded.get(topic.ros_name("robot1"), 0) > 0, topic.name
    ours = list(Bag(bag).messages())
    published = {k: set(v) for k, v in sim_run["published"].items()}
    # Every message is byte for byte one that was published on its key, but images the probe did not get
    # (best effort: each subscriber may lose its own), which the probe then has no other bytes for, and
    # tf_static if the probe missed its one publication (the recorder asked for it: latched).
    image_stamps = {k: {header_stamp_ns(d) for d in v} for k, v in sim_run["published"].items()
                    if k.endswith(("compressed", "compressedDepth"))}
    unpublished = [msg for msg in ours if msg.data not in published.get(msg.key, ())]
    for msg in unpublished:
        if msg.key in image_stamps:
            assert header_stamp_ns(msg.data) not in image_stamps[msg.key], f"{msg.topic}: other bytes than sent"
    assert [x.topic for x in unpublished if x.key not in image_stamps] in ([], [keys.TF_STATIC.ros_name("robot1")])
    images = sum(1 for msg in ours if msg.key in image_stamps)
    assert len(unpublished) <= max(3, images // 10)  # the probe's own losses, at most a tenth on a loaded machine
    n = 0
    for path in sorted(bag.glob("*.mcap")):
        with path.open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for (schema, channel, message, decoded), mine in zip(reader.iter_decoded_messages(log_time_order=False),
                                                                 ours[n:]):
                assert (channel.topic, message.data) == (mine.topic, mine.data)
                if schema.name == m.COMPRESSED_IMAGE:  # the pixels as bytes, not a list of 300k ints
                    ref = m.decode(mine.data, schema.name)
                    assert (decoded.format, bytes(decoded.data)) == (ref.format, ref.data.tobytes())
                    assert m.stamp_ns(ref.header.stamp) == header_stamp_ns(mine.data)
                else:
                    assert to_plain(decoded, schema.name) == to_plain(m.decode(mine.data, schema.name), schema.name)
                n += 1
    assert n == len(ours) == sum(recorded.values())


def _read_with_rosbags(bag: Path) -> dict[str, list[Any]]:
    """Every message of the bag, deserialised by rosbags' AnyReader, per topic in bag order."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list[Any]] = {}
    with AnyReader([bag], default_typestore=m.typestore()) as reader:
        for conn, _t, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def test_the_recorded_sim_run_has_the_tf_tree_and_a_camera_info_with_every_image(sim_run) -> None:
    """Issue 19: tf (odom → base_link) with every odometry message, tf_static with every sensor frame,
    a camera_info with each colour and each depth image at its stamp, all read back through rosbags."""
    got = _read_with_rosbags(sim_run["bag"])
    ns = "robot1"
    odoms, tfs = got[f"/{ns}/odom"], got[f"/{ns}/tf"]
    odom_at = {m.stamp_ns(o.header.stamp): o for o in odoms}
    # One tf per odometry message; both are reliable but dropped under congestion (a loaded machine loses a few).
    assert len(odoms) >= 10 and abs(len(tfs) - len(odoms)) <= max(1, len(odoms) // 10)
    for msg in tfs:
        (t,) = msg.transforms
        assert (t.header.frame_id, t.child_frame_id) == (f"{ns}/odom", f"{ns}/base_link")
        o = odom_at.get(m.stamp_ns(t.header.stamp))
        if o is None:  # the odometry of the recorder's very first or last instant
            continue
        p = o.pose.pose
        assert (t.transform.translation.x, t.transform.translation.y) == (p.position.x, p.position.y)
        assert (t.transform.rotation.z, t.transform.rotation.w) == (p.orientation.z, p.orientation.w)
    assert sum(m.stamp_ns(t.transforms[0].header.stamp) in odom_at for t in tfs) >= 0.9 * min(len(tfs), len(odoms))

    (static,) = {tuple((t.header.frame_id, t.child_frame_id) for t in x.transforms) for x in got[f"/{ns}/tf_static"]}
    parents = dict((child, parent) for parent, child in static)
    sensor_frames = {f"{ns}/laser", f"{ns}/camera_link", f"{ns}/camera_color_optical_frame",
                     f"{ns}/camera_depth_optical_frame"}
    assert set(parents) == sensor_frames

    def root(frame: str) -> str:
        while frame in parents:
            frame = parents[frame]
        return frame

    color, depth = got[keys.COLOR.ros_name(ns)], got[keys.DEPTH.ros_name(ns)]
    scan_frames = {x.header.frame_id for x in got[keys.SCAN.ros_name(ns)]}
    truth_frames = {x.header.frame_id for x in got[keys.SIM_TRUTH.ros_name(ns)]}
    for frame in {x.header.frame_id for x in color + depth} | scan_frames | truth_frames:
        assert root(frame) == f"{ns}/base_link", f"{frame} is not in the robot's tree"
    camera_link = next(x for x in got[f"/{ns}/tf_static"][0].transforms if x.child_frame_id == f"{ns}/camera_link")
    assert camera_link.transform.translation.z == pytest.approx(sim_run["cfg"].camera.mount_height_m)

    # The simulator stamps each frame's truth (reliable) with the frame's stamp: the frames the robot sent.
    frames_sent = sorted(m.stamp_ns(x.header.stamp) for x in got[keys.SIM_TRUTH.ros_name(ns)])
    for images, info_topic in ((color, keys.CAMERA_INFO), (depth, keys.DEPTH_CAMERA_INFO)):
        infos = got[info_topic.ros_name(ns)]
        info_stamps = [m.stamp_ns(i.header.stamp) for i in infos]
        assert len(set(info_stamps)) == len(info_stamps), f"{info_topic.name}: one per image, not more"
        frame_of = {m.stamp_ns(i.header.stamp): i.header.frame_id for i in infos}
        # Every recorded image has its camera_info, at its stamp, in its frame (the info goes first: an image
        # of the recorder's first instant may have come without it).
        for image in images:
            if m.stamp_ns(image.header.stamp) >= min(info_stamps):
                assert frame_of.get(m.stamp_ns(image.header.stamp)) == image.header.frame_id
        assert sum(m.stamp_ns(x.header.stamp) < min(info_stamps) for x in images) <= 1
        # camera_info is reliable (images are best effort and may be lost on the way): one for every frame sent,
        # but at the recorder's first and last instants (it may start or stop between a frame's truth and info)
        lo, hi = max(min(info_stamps), frames_sent[0]), min(max(info_stamps), frames_sent[-1])
        assert sorted(t for t in info_stamps if lo <= t <= hi) == [t for t in frames_sent if lo <= t <= hi]
        assert len([t for t in frames_sent if lo <= t <= hi]) >= len(frames_sent) - 2
    assert {x.header.frame_id for x in depth} == {f"{ns}/camera_depth_optical_frame"}

    first, last = (np.array(o.pose.covariance).reshape(6, 6) for o in (odoms[0], odoms[-1]))
    assert np.allclose(last, last.T) and np.all(np.linalg.eigvalsh(last) > 0)
    moved = math.hypot(odoms[-1].pose.pose.position.x - odoms[0].pose.pose.position.x,
                       odoms[-1].pose.pose.position.y - odoms[0].pose.pose.position.y)
    if moved > 0.1:  # the robot drove: dead reckoning has grown less certain
        assert last[0, 0] + last[1, 1] > first[0, 0] + first[1, 1]


def test_bag_info_shows_every_topic_with_its_count(sim_run) -> None:
    out = subprocess.run([sys.executable, "-m", "common.cli", "bag", "info", str(sim_run["bag"])], cwd=REPO,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    counts = {}
    for msg in Bag(sim_run["bag"]).messages():
        counts[msg.topic] = counts.get(msg.topic, 0) + 1
    lines = {line.split()[0]: line.split() for line in out.stdout.splitlines() if line.startswith("/robot1/")}
    assert {name: int(cols[2]) for name, cols in lines.items()} == counts
    assert "DAMAGED" not in out.stdout


def test_lockstep_replays_of_a_sim_run_are_identical_and_take_every_image(sim_run) -> None:
    first, second = _lockstep_replay(sim_run, "frames1"), _lockstep_replay(sim_run, "frames2")
    images = {keys.COLOR.ros_name("robot1"): keys.COLOR.name, keys.DEPTH.ros_name("robot1"): keys.DEPTH.name}
    expected = [(images[x.topic], header_stamp_ns(x.data)) for x in Bag(sim_run["bag"]).messages()
                if x.topic in images]
    assert first["acks"] == second["acks"] == expected  # every image, in recorded order, none skipped
    assert "0 ack timeout(s)" in first["out"] and "0 ack timeout(s)" in second["out"]
    # Every colour image that has its depth in the bag makes a frame (depth the recorder lost, best effort, does not).
    stamps = {name: {s for n, s in expected if n == name} for name in (keys.COLOR.name, keys.DEPTH.name)}
    paired = len(stamps[keys.COLOR.name] & stamps[keys.DEPTH.name])
    assert len([f for f in first["frames"] if f.endswith("_color.png")]) >= paired - 1
    assert first["frames"] == second["frames"]  # the decoded frames, bit for bit


def _target_row(msg: Any) -> tuple:
    """What a TargetState decided; NaN (no distance, no angle) as None, so equal rows compare equal."""
    row = (m.stamp_ns(msg.header.stamp), msg.frame, msg.state, msg.track_id, msg.u_min, msg.v_min, msg.u_max,
           msg.v_max, msg.distance_m, msg.angle_rad, msg.confidence, msg.predicted)
    return tuple(None if isinstance(x, float) and math.isnan(x) else x for x in row)


def _counted_from_first(rows: list[tuple]) -> list[tuple]:
    """Rows with the frame counter counted from the first row's: it counts the frames a process has paired
    since it started, and a replay started at a frame's first message may pair one late image of the frame
    before (the frames themselves are named by their stamps, which must agree)."""
    return [(r[0], r[1] - rows[0][1], *r[2:]) for r in rows] if rows else rows


def test_lockstep_replay_gives_the_live_target_state_sequence_every_time(sim_run) -> None:
    bag = Bag(sim_run["bag"])
    live = [m.decode(x.data, m.TARGET_STATE) for x in bag.messages() if x.topic == keys.TARGET.ros_name("robot1")]
    if not live:
        pytest.skip("the live workstation published no TargetState: workstation_side has no perception stage yet")
    live_rows = [_target_row(t) for t in live]
    first_stamp, last_stamp = live_rows[0][0], live_rows[-1][0]
    colors = [header_stamp_ns(x.data) for x in bag.messages() if x.topic == keys.COLOR.ros_name("robot1")]
    in_range = [s for s in colors if first_stamp <= s <= last_stamp]
    # The recorder is a best-effort subscriber like the workstation: an image it lost (or one lost on the way
    # to both) is a frame the replay cannot pair, after which the replay's tracker has seen other frames.
    # Compare up to the first such frame.
    depths = {header_stamp_ns(x.data) for x in bag.messages() if x.topic == keys.DEPTH.ros_name("robot1")}
    truths = {header_stamp_ns(x.data) for x in bag.messages() if x.topic == keys.SIM_TRUTH.ros_name("robot1")}
    unpaired = [s for s in in_range if s not in depths or s not in truths]
    if unpaired:
        in_range = [s for s in in_range if s < unpaired[0]]
        live_rows = [r for r in live_rows if r[0] < unpaired[0]]
        last_stamp = live_rows[-1][0] if live_rows else last_stamp
    missed = sorted(set(in_range) - {r[0] for r in live_rows})
    if missed:  # the comparison needs a live run that decided on every frame (seen on CI once in a while)
        pytest.skip(f"the live workstation decided on no TargetState for {len(missed)} of {len(in_range)} frames "
                    "(latest-only images on a busy host): nothing to compare the replay with")
    assert [r[0] for r in live_rows] == in_range
    if unpaired and (len(live_rows) < MIN_COMPARED_ROWS or not any(r[2] == live[0].TRACKING for r in live_rows)):
        pytest.skip(f"the recording lost the depth image or the truth of frame {len(live_rows) + 1} of the live "
                    "run: too few frames before it to compare the replay with")
    # Start the replay where the live workstation started: its first frame's messages (truth first).
    start = min(x.log_ns for x in bag.messages() if x.topic.startswith("/robot1/") and x.type != m.DIAGNOSTIC_ARRAY
                and x.type != m.TARGET_STATE and _stamp_or_none(x) == first_stamp)
    start_s = f"{(start - bag.start_ns()) / 1e9 - 1e-6:.9f}"
    runs = [_lockstep_replay(sim_run, f"targets{i}", "--start", start_s) for i in (1, 2)]
    for run in runs:
        rows = [_target_row(t) for t in run["targets"] if first_stamp <= m.stamp_ns(t.header.stamp) <= last_stamp]
        assert _counted_from_first(rows) == _counted_from_first(live_rows)
    assert any(r[2] == live[0].TRACKING for r in live_rows)  # it selected and tracked someone
    assert len(live_rows) >= MIN_COMPARED_ROWS


def _stamp_or_none(msg: Any) -> int | None:
    from common.recording.bag import is_stamped

    return header_stamp_ns(msg.data) if is_stamped(msg.type) else None
