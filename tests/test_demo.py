"""`heeler demo` for real: the simulated robot and the workstation as two processes over Zenoh on
loopback follow the target of the short scenario, and the run's row says it succeeded; and a
one-run `heeler bench paper` writes the JSON the README documents. The demo serves the browser page
while it runs (`--ui`)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import urllib.request

from tests.conftest import REPO, free_port, wait_until


def _page_serves(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=1.0) as r:
            return r.status == 200 and b"robot1" in r.read()
    except OSError:
        return False


def test_two_process_demo_over_zenoh_ends_with_a_successful_row() -> None:
    ui = f"127.0.0.1:{free_port()}"
    proc = subprocess.Popen([sys.executable, "-m", "common.cli", "demo", "--scenario", "short_follow", "--ui", ui],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        served = wait_until(lambda: _page_serves(f"http://{ui}/api/robots"), 60, 0.2)
        text, err = proc.communicate(timeout=150)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, text[-3000:] + err[-3000:]
    assert served, "the demo's page never answered"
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
