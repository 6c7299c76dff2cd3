"""`heeler sim` as the robot process over real Zenoh on loopback, and its quick-look output."""

from __future__ import annotations

import subprocess
import sys
import threading

import cv2
from conftest import REPO, endpoint_overrides, free_port, heeler, wait_until

from common import keys
from common import messages as m
from common.config import load_config
from common.transport import Wire


def test_heeler_sim_publishes_streams_truth_scan_odom_and_drives_from_cmd_vel():
    port = free_port()
    sets = endpoint_overrides(port)
    proc = heeler("sim", "--scenario", "corridor_blue", "--seed", "3", *sets)
    wire = None
    try:
        cfg = load_config(None, overrides=[s for s in sets if s != "--set"])
        wire = Wire.open(cfg, "workstation")
        got: dict[str, list] = {t.name: [] for t in (keys.COLOR, keys.DEPTH, keys.SIM_TRUTH, keys.SCAN, keys.ODOM)}
        lock = threading.Lock()
        for topic in (keys.COLOR, keys.DEPTH, keys.SIM_TRUTH, keys.SCAN, keys.ODOM):
            def keep(msg, info, name=topic.name):
                with lock:
                    got[name].append(msg)
            wire.subscribe(topic, keep)
        assert wait_until(lambda: all(len(v) >= 3 for v in got.values()), timeout_s=20.0), \
            {k: len(v) for k, v in got.items()}
        for _ in range(60):  # 1.2 s of driving forward
            wire.publish(keys.CMD_VEL, m.twist(0.3, 0.0))
            threading.Event().wait(0.02)
        with lock:
            odom = got[keys.ODOM.name][-1]
            truth, color = got[keys.SIM_TRUTH.name][-1], got[keys.COLOR.name][-1]
        assert odom.pose.pose.position.x > 0.1
        assert truth.scenario == "corridor_blue" and truth.seed == 3 and truth.people[truth.target_id].name == "A"
        # Truth and images of a rendered frame carry the same stamp.
        stamps = {m.stamp_ns(t.header.stamp) for t in got[keys.SIM_TRUTH.name]}
        assert m.stamp_ns(color.header.stamp) in stamps
    finally:
        if wire is not None:
            wire.close()
        proc.terminate()
        proc.communicate(timeout=10)


def test_heeler_sim_look_writes_color_and_16_bit_depth_pngs(tmp_path):
    out = subprocess.run([sys.executable, "-m", "common.cli", "sim", "--scenario", "corridor_white", "--look",
                          str(tmp_path), "--frames", "6", "--every", "3"], cwd=REPO, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["00001_color.png", "00001_depth.png", "00004_color.png", "00004_depth.png"]
    depth = cv2.imread(str(tmp_path / "00004_depth.png"), cv2.IMREAD_UNCHANGED)
    assert depth.dtype.name == "uint16" and depth.shape == (480, 640) and depth.max() > 1000


def test_heeler_sim_rejects_a_bad_scenario_in_one_line():
    out = subprocess.run([sys.executable, "-m", "common.cli", "sim", "--scenario", "nowhere", "--look", "/tmp/x"],
                         cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "no such scenario" in out.stderr and "Traceback" not in out.stderr


def test_heeler_sim_sheet_shows_the_moments_asked_for_and_refuses_one_past_the_end(tmp_path):
    out = tmp_path / "sheet.png"
    ok = subprocess.run([sys.executable, "-m", "common.cli", "sim", "--sheet", str(out), "--scenario", "short_follow",
                         "--at", "1,6.5"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0, ok.stderr
    sheet = cv2.imread(str(out))
    assert sheet.shape[1] == 2 * 384  # two moments, each color | depth at 0.3 scale
    late = subprocess.run([sys.executable, "-m", "common.cli", "sim", "--sheet", str(out), "--scenario", "short_follow",
                           "--at", "2,99"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert late.returncode == 2 and "short_follow lasts 15 s" in late.stderr and "Traceback" not in late.stderr
