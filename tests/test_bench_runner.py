"""The benches' run pool (bench/runner.py): results in the jobs' order from worker processes, each handed
over as it finishes (so a killed bench keeps them), and a progress bar that moves with the simulated
seconds the workers report — also without tqdm. No simulation here: jobs that only report and return."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

from bench import runner


def _work(job: tuple[int, float], report) -> dict:
    """A job that 'simulates' ``seconds`` in 1 s steps, reporting each; job 99 fails."""
    index, seconds = job
    if index == 99:
        raise RuntimeError("job 99 fails")
    t = 0.0
    while t < seconds:
        t += 1.0
        report(t)
    return {"index": index, "simulated": t}


def _plain(monkeypatch) -> None:
    """No tqdm (the README's install), and a progress line on every report."""
    monkeypatch.setitem(sys.modules, "tqdm", None)
    monkeypatch.setattr(runner, "PLAIN_EVERY_S", 0.0)


@pytest.mark.parametrize("workers", [1, 2])
def test_results_in_job_order_each_handed_over_as_it_finishes(workers) -> None:
    jobs = [(i, float(s)) for i, s in enumerate([5, 1, 3, 2])]
    seen: list[int] = []
    out = runner.run_pool(jobs, _work, workers=workers, expected_s=lambda j: j[1], progress=False,
                          label=lambda j, r: str(r["index"]), on_result=lambda i, j, r: seen.append(i))
    assert [r["index"] for r in out] == [0, 1, 2, 3]
    assert [r["simulated"] for r in out] == [5.0, 1.0, 3.0, 2.0]
    assert sorted(seen) == [0, 1, 2, 3]


@pytest.mark.parametrize("workers", [1, 2])
def test_progress_moves_with_reported_simulated_time_before_a_run_finishes(workers, monkeypatch, capsys) -> None:
    _plain(monkeypatch)
    jobs = [(0, 6.0), (1, 4.0)]
    runner.run_pool(jobs, _work, workers=workers, expected_s=lambda j: 10.0, label=lambda j, r: f"job {r['index']}")
    lines = capsys.readouterr().err.splitlines()
    progress = [tuple(map(int, m.groups())) for m in (re.match(r"\[(\d+)/2 runs, (\d+)/20 sim s", ln) for ln in lines) if m]
    assert progress, lines
    # Partial simulated time is shown while no run has finished yet, and it never goes back.
    assert any(done == 0 and 0 < sim < 20 for done, sim in progress), lines
    assert [sim for _, sim in progress] == sorted(sim for _, sim in progress)
    # A finished run is credited its whole expected share (it ended before its scenario's duration).
    assert progress[-1] == (2, 20)
    assert "job 1" in lines[-1] or "job 0" in lines[-1]


def test_a_failing_job_stops_the_pool_and_what_finished_was_handed_over(tmp_path) -> None:
    path = tmp_path / "runs.json"
    kept: dict[int, dict] = {}

    def keep(i: int, job, result) -> None:
        kept[i] = result
        runner.write_json_atomic(path, {"runs": [kept[k] for k in sorted(kept)]})

    jobs = [(0, 1.0), (1, 1.0), (99, 1.0)]
    with pytest.raises(RuntimeError, match="job 99 fails"):
        runner.run_pool(jobs, _work, workers=1, expected_s=lambda j: 1.0, label=lambda j, r: "", progress=False,
                        on_result=keep)
    doc = json.loads(path.read_text())
    assert [r["index"] for r in doc["runs"]] == [0, 1]
    assert [p.name for p in tmp_path.iterdir()] == ["runs.json"]  # no temporary file left beside it


def test_json_has_null_for_nan_and_short_labels_for_scenario_paths(tmp_path) -> None:
    path = tmp_path / "doc.json"
    runner.write_json_atomic(path, {"rate": float("nan"), "rows": [1.0, float("inf")]})
    assert json.loads(path.read_text()) == {"rate": None, "rows": [1.0, None]}
    assert runner.group_label("/tmp/stress/s017.toml") == "s017"
    assert runner.group_label("configs/scenarios/corridor_blue.toml") == "corridor_blue"
    assert runner.group_label("corridor_blue") == "corridor_blue"


def test_a_bench_killed_with_sigterm_ends_its_workers(tmp_path) -> None:
    import os
    import signal
    import subprocess
    import time

    repo = str(Path(runner.__file__).resolve().parents[1])
    script = tmp_path / "bench.py"
    script.write_text(
        f"import sys\nsys.path.insert(0, {repo!r})\n"
        "from bench import runner\n"
        "from tests.test_bench_runner import _sleeper\n"
        "if __name__ == '__main__':\n"
        f"    runner.run_pool([{str(tmp_path)!r} + '/a', {str(tmp_path)!r} + '/b'], _sleeper, workers=2,\n"
        "                    expected_s=lambda j: 1.0, label=lambda j, r: '', progress=False)\n")
    proc = subprocess.Popen([sys.executable, str(script)], cwd=repo)
    pids: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while len(pids) < 2 and time.monotonic() < deadline:  # each worker writes who it is, then sleeps
            time.sleep(0.1)
            pids = [int(p.read_text()) for p in tmp_path.glob("*.pid") if p.read_text().strip()]
        assert len(pids) == 2, "the workers never started"
        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=30) == 128 + signal.SIGTERM
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(p) for p in pids):
            time.sleep(0.1)
        assert not any(_alive(p) for p in pids)
    finally:
        if proc.poll() is None:
            proc.kill()
        for p in pids:
            if _alive(p):
                os.kill(p, signal.SIGKILL)


def _sleeper(job: str, report) -> str:
    """A job that says which process runs it (job.pid) and sleeps."""
    import os
    import time

    tmp = Path(f"{job}.tmp")
    tmp.write_text(str(os.getpid()))
    tmp.rename(f"{job}.pid")
    time.sleep(60)
    return job


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (ended, not yet reaped by its parent) is not running
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ", 1)[1][0] != "Z"
    except OSError:
        return False
