"""`heeler demo` for real: the simulated robot and the workstation as two processes over Zenoh on
loopback follow the target of the short scenario, and the run's row says it succeeded; and a
one-run `heeler bench paper` writes the JSON the README documents."""

from __future__ import annotations

import json
import re
import subprocess
import sys

from tests.conftest import REPO


def test_two_process_demo_over_zenoh_ends_with_a_successful_row() -> None:
    out = subprocess.run([sys.executable, "-m", "common.cli", "demo", "--scenario", "short_follow"], cwd=REPO,
                         capture_output=True, text=True, timeout=150)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    text = out.stdout
    assert "two processes over Zenoh" in text and "result: SUCCESS" in text
    assert re.search(r"^Experiment status\s+O\s+1/1", text, re.M)
    assert re.search(r"\] frame +\d+  tracking", text)  # live status lines while it ran
    images = re.search(r"camera/depth/image_raw/compressedDepth\s+([\d.]+) MB", text)
    assert images and float(images.group(1)) > 10  # perception on the workstation: the images crossed


def test_bench_paper_writes_rows_and_summary(tmp_path) -> None:
    path = tmp_path / "paper.json"
    out = subprocess.run([sys.executable, "-m", "common.cli", "bench", "paper", "--runs", "1", "--scenarios",
                          "short_follow", "--jobs", "1", "--no-progress", "--json", str(path)], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    doc = json.loads(path.read_text())
    (run,) = doc["runs"]
    assert {"scenario", "features", "seed", "success", "N", "N_m", "n", "fps"} <= set(run)
    assert run["scenario"] == "short_follow" and run["features"] == 4 and run["seed"] == 0 and run["success"]
    assert run["n"] <= run["N"] and run["N_m"] <= run["N"] and run["fps"] > 0
    s = doc["summary"]["short_follow/4"]
    assert s["runs"] == 1 and s["successes"] == 1 and s["tracking_rate"] == run["n"] / run["N"]
    assert "Table 1" in out.stdout and "Successful tracking rate" in out.stdout
