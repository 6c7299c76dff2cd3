"""The robot and workstation processes over real Zenoh on loopback, as separate processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from common import keys
from common import messages as m
from common.codecs import ImageCodec
from common.config import load_config
from tests.conftest import DATA, REPO, endpoint_overrides, free_port, heeler, wait_until
from tests.network_util import Probe, stop_all

N_FRAMES = 12


def _make_frames(folder: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """Color frames (the real street sequence when present) and unique depth PNGs per frame."""
    (folder / "color").mkdir()
    (folder / "depth").mkdir()
    tud = DATA / "tud_stadtmitte" / "frames"
    rng = np.random.default_rng(7)
    frames = []
    for i in range(N_FRAMES):
        if tud.is_dir():
            color = cv2.imread(str(tud / f"{i + 1:06d}.jpg"))
        else:
            color = cv2.GaussianBlur(rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), (9, 9), 0)
        depth = (rng.integers(500, 8000, (480, 640))).astype(np.uint16)
        depth[0, :16] = i  # makes every depth frame unique
        cv2.imwrite(str(folder / "color" / f"{i:04d}.png"), color)
        cv2.imwrite(str(folder / "depth" / f"{i:04d}.png"), depth)
        frames.append((color, depth))
    return frames


def _probe(port: int) -> Probe:
    """A test-side client of the robot on loopback ``port`` (odometry, with the robot's own stamps, and status)."""
    return Probe(load_config(None, overrides=[f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]']))


# Wall seconds for a process to start (import, open its session, report): only a broken start takes this long.
# Another test file's processes share the cores (the suite runs in a worker per core: docs/tests.md).
START_S = 120.0


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("procs")
    frames = _make_frames(tmp)
    port = free_port()
    ep = endpoint_overrides(port)
    robot = heeler("robot", *ep, "--set", 'camera_source.kind="folder"',
                   "--set", f'camera_source.color="{tmp / "color"}"', "--set", f'camera_source.depth="{tmp / "depth"}"',
                   "--set", "camera.fps=15", "--set", "status.bad_input_log_period_s=30")
    procs = [robot]
    probe = _probe(port)
    try:
        assert wait_until(lambda: probe.latest_odom() is not None or robot.poll() is not None, START_S), \
            "robot process did not come up"
        assert robot.poll() is None, robot.communicate()[1][-3000:]
        ws = heeler("workstation", *ep, "--save-frames", str(tmp / "saved"), "--set", "status.bad_input_log_period_s=30")
        procs.insert(0, ws)
        # Up once it reports its streams: the tests' own waits then time the pipeline, not a loaded machine's start-up.
        assert wait_until(lambda: probe.value("workstation/streams", "frames") is not None or ws.poll() is not None,
                          START_S), "the workstation did not come up"
        assert ws.poll() is None, ws.communicate()[1][-3000:]
        yield dict(tmp=tmp, frames=frames, port=port, ep=ep, robot=robot, ws=ws, probe=probe)
    finally:
        probe.close()
        stop_all(*procs)


def test_workstation_decodes_depth_bit_exact_and_color_within_jpeg_tolerance(system) -> None:
    saved = system["tmp"] / "saved"
    assert wait_until(lambda: len(list(saved.glob("*_depth.png"))) >= 6, 30), "no frames reached the workstation"
    frames = system["frames"]
    checked = 0
    for depth_file in sorted(saved.glob("*_depth.png"))[:6]:
        depth = cv2.imread(str(depth_file), cv2.IMREAD_UNCHANGED)
        matches = [i for i, (_c, d) in enumerate(frames) if np.array_equal(d, depth)]
        assert len(matches) == 1, "a received depth frame differs from every sent one"
        color = cv2.imread(str(depth_file).replace("_depth", "_color"))
        assert cv2.PSNR(frames[matches[0]][0], color) > 30.0  # JPEG quality 80
        checked += 1
    assert checked == 6


def test_drive_moves_odometry_by_about_its_distance(system) -> None:
    probe = system["probe"]
    start = probe.latest_odom()[1]
    proc = heeler("drive", "0.3", "0", "--for", "1", *system["ep"])
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert wait_until(lambda: probe.latest_odom()[2] == 0.0, 5)
    moved = probe.latest_odom()[1] - start
    assert 0.22 < moved < 0.38, moved


def test_killing_the_command_source_stops_the_base_within_half_a_second(system) -> None:
    probe = system["probe"]
    driver = heeler("drive", "0.3", "0", "--for", "60", *system["ep"])
    assert wait_until(lambda: probe.latest_odom()[2] >= 0.29, 15), "the base never reached speed"
    killed = time.time()  # the robot's odometry stamps are this host's wall clock
    probe_clock_at_kill = time.monotonic()
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait(timeout=5)
    assert wait_until(lambda: probe.first_stop(killed) is not None, 3), "the base never stopped"
    # When the robot says its base was at 0 (its own stamp), not when this busy process heard of it: on a loaded
    # machine the news comes late (docs/network.md, Tests).
    stopped = probe.first_stop(killed) - killed
    heard = next(t for t, _x, vx in probe.odom_since(0.0) if t > probe_clock_at_kill and vx == 0.0) - probe_clock_at_kill
    print(f"kill → base at 0: {stopped:.3f} s by the robot's stamp, heard here after {heard:.3f} s")
    assert stopped < 0.5, stopped
    assert "watchdog" in (probe.value("robot/base", "stop_reason") or "") or \
        wait_until(lambda: "watchdog" in (probe.value("robot/base", "stop_reason") or ""), 3)


def test_garbage_on_every_subscribed_key_is_counted_and_the_processes_keep_working(system) -> None:
    probe = system["probe"]
    ns = "robot1"
    codec = ImageCodec()
    color, depth = system["frames"][0]
    jpeg = codec.encode_color(color)
    truncated_jpeg = m.encode(m.compressed_image(1, "cam", "jpeg", jpeg[: len(jpeg) // 3]))
    bad_header = m.encode(m.compressed_image(1, "cam", "16UC1; compressedDepth png",
                                             b"\x07\x00\x00\x00" + codec.encode_depth(depth)[4:]))
    rng = np.random.default_rng(3)
    garbage = {
        keys.CMD_VEL: [rng.bytes(40), b"", rng.bytes(3)],
        keys.COLOR: [rng.bytes(500), truncated_jpeg],
        keys.DEPTH: [rng.bytes(500), bad_header],
    }
    frames_before = int(probe.value("workstation/streams", "frames", "0") or 0) if wait_until(
        lambda: probe.value("workstation/streams", "frames") is not None, 10) else 0
    for topic, payloads in garbage.items():
        pub = probe.wire.session.declare_publisher(f"{ns}/{topic.name}")
        for _ in range(5):
            for p in payloads:
                pub.put(p)
                time.sleep(0.01)
        pub.undeclare()

    def counted(name: str, topic) -> int:
        return int(probe.value(name, f"bad:{ns}/{topic.name}", "0") or 0)

    assert wait_until(lambda: counted("robot/wire", keys.CMD_VEL) >= 15, 10)
    assert wait_until(lambda: counted("workstation/streams", keys.COLOR) >= 1, 10)
    assert wait_until(lambda: counted("workstation/streams", keys.DEPTH) >= 1, 10)
    # Both processes keep running and keep handling good input.
    assert system["robot"].poll() is None and system["ws"].poll() is None
    assert wait_until(lambda: int(probe.value("workstation/streams", "frames", "0")) > frames_before + 5, 10)
    proc = heeler("drive", "0.2", "0", "--for", "0.5", *system["ep"])
    proc.communicate(timeout=30)
    assert any(vx > 0.1 for _t, _x, vx in probe.odom_since(time.monotonic() - 5.0))


# -- clients never hang silently (no robot running) ----------------------------------------------------------

def _no_robot() -> list[str]:
    """--set arguments pointing the clients at a loopback port where nothing listens."""
    return ["--set", f'zenoh.workstation.connect=["tcp/127.0.0.1:{free_port()}"]']


def _heeler_with_sigint_ignored(*args: str) -> subprocess.Popen:
    """``heeler ARGS`` started as a script's background job is (``cmd &`` without job control): with SIGINT
    ignored, which the exec keeps (and a test run started that way passes on to every process it starts)."""
    shim = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            "os.execv(sys.executable, [sys.executable, '-m', 'common.cli', *sys.argv[1:]])")
    return subprocess.Popen([sys.executable, "-c", shim, *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_drive_with_no_robot_says_it_is_waiting_every_5_s_and_stops_on_ctrl_c() -> None:
    """Even started with SIGINT ignored (common.cli.take_ctrl_c): Python would then never raise
    KeyboardInterrupt, and the wait for the robot, before any handler of the command's own, would ignore it."""
    from tests.network_util import OutputDrain

    proc = _heeler_with_sigint_ignored("drive", "0.1", "0", "--for", "1", *_no_robot())
    out = OutputDrain(proc)
    try:
        assert wait_until(lambda: out.matching("connecting to the robot at tcp/127.0.0.1:", "(Ctrl-C stops)"), 30), \
            out.lines
        # the process's own clock, so a loaded machine cannot make this flaky
        assert wait_until(lambda: out.matching("still waiting for the robot at tcp/127.0.0.1:", "(5 s)"), 30), out.lines
        assert wait_until(lambda: out.matching("still waiting for the robot at", "(10 s)"), 30), out.lines
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        proc.wait(timeout=10)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert took < 1.0, f"exited {took:.2f} s after SIGINT"
    assert not out.matching("Traceback")
    print(f"drive exited {took * 1000:.0f} ms after SIGINT")


def _replay_bag(tmp: Path) -> Path:
    from tests.recording_util import write_bag

    bag = tmp / "bag"
    write_bag(bag, [("/robot1/cmd_vel", m.TWIST, 1_000_000_000, m.encode(m.twist(0.0, 0.0)), None, 1)])
    return bag


@pytest.mark.parametrize("command", ["drive", "workstation", "record", "ui", "replay"])
def test_every_connecting_command_gives_up_after_connect_timeout_with_exit_3_and_one_line(command, tmp_path) -> None:
    args = {"drive": ["drive", "0.1", "0"], "workstation": ["workstation"], "ui": ["ui", "--listen", "127.0.0.1:0"],
            "record": ["record", "-o", str(tmp_path / "rec")],
            "replay": ["replay", str(_replay_bag(tmp_path)) if command == "replay" else "", "--as-client"]}[command]
    proc = heeler(*args, "--connect-timeout", "1", *_no_robot())
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 3, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"heeler {command}: error: the robot at tcp/127.0.0.1:") and \
        last.endswith("did not answer within --connect-timeout 1 s"), err
    assert "Traceback" not in err


@pytest.mark.parametrize("command", ["workstation", "record", "ui"])
def test_duration_is_honoured_while_waiting_for_the_robot(command, tmp_path) -> None:
    args = {"workstation": ["workstation"], "ui": ["ui", "--listen", "127.0.0.1:0"],
            "record": ["record", "-o", str(tmp_path / "rec")]}[command]
    proc = heeler(*args, "--duration", "2", *_no_robot())
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 3, err
    assert "did not answer within --duration" in err.strip().splitlines()[-1], err


def test_a_zenoh_error_is_one_line_without_the_librarys_source_paths() -> None:
    import socket

    with socket.socket() as busy:  # the port the robot is told to listen on is taken
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = heeler("robot", "--set", f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]')
        _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("heeler robot: error: cannot open the Zenoh session for robot") and "in use" in last, err
    assert ".rs:" not in err and "/.cargo/" not in err and "Traceback" not in err, err


# -- folder and video sources: the camera is the files' size, a video plays at its own rate ------------------

def _video(path: Path, size: tuple[int, int], fps: float, frames: int = 24) -> Path:
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    rng = np.random.default_rng(1)
    for _ in range(frames):
        out.write(cv2.GaussianBlur(rng.integers(0, 255, (size[1], size[0], 3), dtype=np.uint8), (9, 9), 0))
    out.release()
    return path


def _folder(path: Path, size: tuple[int, int], depth_size: tuple[int, int] | None = None) -> Path:
    (path / "color").mkdir(parents=True)
    cv2.imwrite(str(path / "color" / "0000.png"), np.zeros((size[1], size[0], 3), np.uint8))
    if depth_size is not None:
        (path / "depth").mkdir()
        cv2.imwrite(str(path / "depth" / "0000.png"), np.zeros((depth_size[1], depth_size[0]), np.uint16))
    return path


def test_a_folder_or_video_source_becomes_the_camera_unless_the_config_states_another_size(tmp_path) -> None:
    from common.errors import ConfigError
    from common.source_camera import resolve_camera

    video = _video(tmp_path / "clip.avi", (320, 240), 12.0)
    cfg = resolve_camera(load_config(None, overrides=['camera_source.kind="video"', f'camera_source.color="{video}"']))
    assert (cfg.camera.width, cfg.camera.height, cfg.camera.fps) == (320, 240, 12.0)
    assert cfg.is_given("camera_source.kind")  # still knows what was stated
    stated_fps = resolve_camera(load_config(None, overrides=['camera_source.kind="video"', f'camera_source.color="{video}"',
                                                             "camera.fps=30"]))
    assert (stated_fps.camera.width, stated_fps.camera.fps) == (320, 30.0)  # the user's rate wins
    with pytest.raises(ConfigError, match=r"camera.width/camera.height = 640x480, but .*clip.avi is 320x240"):
        resolve_camera(load_config(None, overrides=['camera_source.kind="video"', f'camera_source.color="{video}"',
                                                    "camera.width=640", "camera.height=480"]))
    folder = _folder(tmp_path / "f", (200, 100), (200, 100))
    cfg = resolve_camera(load_config(None, overrides=['camera_source.kind="folder"', f'camera_source.color="{folder / "color"}"',
                                                      f'camera_source.depth="{folder / "depth"}"']))
    assert (cfg.camera.width, cfg.camera.height, cfg.camera.fps) == (200, 100, 30.0)  # a folder has no rate
    odd = _folder(tmp_path / "g", (200, 100), (100, 50))
    with pytest.raises(ConfigError, match="camera_source.depth .* is 100x50, the color images 200x100"):
        resolve_camera(load_config(None, overrides=['camera_source.kind="folder"', f'camera_source.color="{odd / "color"}"',
                                                    f'camera_source.depth="{odd / "depth"}"']))


def test_heeler_robot_refuses_a_video_of_another_size_than_the_config_insists_on(tmp_path) -> None:
    video = _video(tmp_path / "clip.avi", (320, 240), 12.0, frames=4)
    proc = heeler("robot", "--set", 'camera_source.kind="video"', "--set", f'camera_source.color="{video}"',
                  "--set", "camera.width=640", *_no_robot())
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert err.strip().splitlines()[-1] == (f"heeler robot: error: --set: camera.width = 640x480, but {video} is 320x240 "
                                            "(leave camera.width/height out to take the size from the files)")


def test_a_video_of_its_own_size_streams_at_its_own_rate_and_the_workstation_decodes_it(tmp_path) -> None:
    """One config for both (as configs/local.toml): the robot streams a 320x240 12 fps video, the workstation
    reads the same config and decodes its frames at that size. The rate is the robot's, from frame counters and
    stamps (a loaded machine can only make it slower, never faster than the 12 fps it is paced at; at the
    default camera.fps it would be 30)."""
    video = _video(tmp_path / "clip.avi", (320, 240), 12.0)
    port = free_port()
    sets = [*endpoint_overrides(port), "--set", 'camera_source.kind="video"', "--set", f'camera_source.color="{video}"']
    robot = heeler("robot", *sets)
    ws = probe = None
    try:
        probe = _probe(port)
        sent: list[tuple[int, int]] = []  # (frame counter, header stamp)
        probe.wire.subscribe(keys.COLOR, lambda msg, info: sent.append((info.frame, m.stamp_ns(msg.header.stamp))))
        ws = heeler("workstation", *sets, "--save-frames", str(tmp_path / "saved"))
        assert wait_until(lambda: int(probe.value("workstation/streams", "frames", "0") or 0) >= 12, 60), probe.status["robot1"]
        first = sorted((tmp_path / "saved").glob("*_color.png"))[0]
        assert cv2.imread(str(first)).shape == (240, 320, 3)
        assert probe.value("workstation/streams", "bad:robot1/camera/color/image_raw/compressed") is None
        assert wait_until(lambda: len(sent) >= 12, 30)
        (f0, t0), (f1, t1) = sent[0], sent[-1]
        rate = (f1 - f0) / ((t1 - t0) / 1e9)
        assert rate < 13.0, rate
        print(f"workstation decoded 320x240 frames; the robot streamed them at {rate:.1f} fps (video: 12 fps)")
    finally:
        if probe is not None:
            probe.close()
        for p in (ws, robot):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in (ws, robot):
            if p is not None:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
