"""The run pool the lockstep benches share: worker processes, a progress bar in simulated time, results
kept run by run.

    def work(job: MyJob, report: Report) -> MyResult:   # module level: it is pickled to a worker
        ...  # call report(sim_s) now and then with the simulated seconds this job has done
             # (report(0.0, expected_s=...) once it knows its own length better than expected_s did)

    results = run_pool(jobs, work, workers=2, expected_s=lambda j: j.duration_s,
                       label=lambda j, r: f"{j.name}: {r.status}", on_result=keep)

* ``workers`` > 1 runs jobs in that many spawned processes (``workers`` 1: in this process, the
  same code path but for the pool); results come back in the jobs' order whatever order they finish.
* ``on_result(index, job, result)`` is called in the parent as each job finishes, so a bench can write
  what finished (:func:`write_json_atomic`) and a killed bench keeps it.
* The bar moves with the simulated seconds the workers report through a queue, not only per finished
  run: its total is the sum of ``expected_s`` (an upper bound, e.g. each scenario's duration), and a
  finished job is credited its whole share. tqdm draws it (a base dependency); where it is missing a plain
  line goes to stderr at most every ``PLAIN_EVERY_S`` and on each finished run.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Generic, Protocol, Sequence, TypeVar

J = TypeVar("J")
R = TypeVar("R")

PLAIN_EVERY_S = 10.0      # without tqdm: a progress line at most this often (and on every finished run)
REPORT_EVERY_SIM_S = 0.5  # a worker sends its simulated time at most this often
POLL_S = 0.25             # how often the parent looks at the progress queue while runs go on


class Report(Protocol):
    """What a job calls with its simulated seconds so far (and, once it knows, how many it will take at most)."""

    def __call__(self, sim_s: float, expected_s: float | None = None) -> None: ...


# -- in a worker ------------------------------------------------------------------------------------

_QUEUE: Any = None  # the worker's end of the progress queue (set by the pool's initializer)


def _init_worker(q: Any) -> None:
    global _QUEUE
    _QUEUE = q
    try:
        import cv2

        cv2.setNumThreads(1)  # the workers are the parallelism
    except ImportError:  # pragma: no cover - cv2 is a base dependency
        pass


class _QueueReport:
    """``report(sim_s)`` in a worker: the job's simulated seconds onto the queue, throttled."""

    def __init__(self, index: int) -> None:
        self.index, self.last = index, -math.inf

    def __call__(self, sim_s: float, expected_s: float | None = None) -> None:
        if (sim_s - self.last >= REPORT_EVERY_SIM_S or expected_s is not None) and _QUEUE is not None:
            self.last = sim_s
            _QUEUE.put((self.index, float(sim_s), expected_s))


def _call(work: Callable[[Any, Report], Any], index: int, job: Any) -> Any:
    return work(job, _QueueReport(index))


# -- in the parent ----------------------------------------------------------------------------------

class Progress:
    """Progress in simulated seconds over all jobs: tqdm when installed, else a plain line on stderr."""

    def __init__(self, expected_s: Sequence[float], *, enabled: bool = True, stream: Any = None) -> None:
        self.expected = [max(float(e), 1e-9) for e in expected_s]
        self.done_s = [0.0] * len(self.expected)
        self.finished = 0
        self.finished_jobs: set[int] = set()
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.last_text = ""
        self._t0 = time.monotonic()
        self._last_plain = -math.inf
        self._bar: Any = None
        self._shown = 0.0
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                tqdm = None
            if tqdm is not None:
                self._bar = tqdm(total=round(self.total_s), unit="sim s", file=self.stream, dynamic_ncols=True)

    @property
    def total_s(self) -> float:
        return sum(self.expected)

    @property
    def sim_s(self) -> float:
        return sum(self.done_s)

    def advance(self, index: int, sim_s: float, expected_s: float | None = None) -> None:
        """Job ``index`` has simulated ``sim_s`` seconds (never beyond its expected share, which it may correct)."""
        if expected_s is not None and index not in self.finished_jobs:
            self.expected[index] = max(float(expected_s), 1e-9)
            if self._bar is not None:
                self._bar.total = round(self.total_s)
        self.done_s[index] = max(self.done_s[index], min(float(sim_s), self.expected[index]))
        self._show(force=False)

    def finish(self, index: int, text: str) -> None:
        """Job ``index`` finished: its whole share is done."""
        self.done_s[index] = self.expected[index]
        self.finished += 1
        self.finished_jobs.add(index)
        self.last_text = text
        self._show(force=True)

    def line(self) -> str:
        """The plain progress line: runs, share of the simulated time, wall time, an estimate of what is left."""
        wall = time.monotonic() - self._t0
        share = self.sim_s / self.total_s if self.total_s > 0 else 1.0
        eta = f", ~{wall * (1.0 - share) / share:.0f} s left" if 0.0 < share < 1.0 else ""
        return (f"[{self.finished}/{len(self.expected)} runs, {self.sim_s:.0f}/{self.total_s:.0f} sim s "
                f"({100.0 * share:.0f} %), {wall:.0f} s{eta}] {self.last_text}")

    def _show(self, *, force: bool) -> None:
        if not self.enabled:
            return
        if self._bar is not None:
            target = min(self.sim_s, self.total_s)
            if target - self._shown >= 0.5 or force:
                self._bar.update(round(target) - round(self._shown))
                self._shown = target
            if force:
                self._bar.set_postfix_str(f"{self.finished}/{len(self.expected)} runs, {self.last_text}", refresh=True)
            return
        now = time.monotonic()
        if force or now - self._last_plain >= PLAIN_EVERY_S:
            self._last_plain = now
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class _Inline(Generic[J, R]):
    """``workers`` = 1: jobs in this process, reporting straight to the bar."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress

    def run(self, work: Callable[[J, Report], R], index: int, job: J) -> R:
        return work(job, lambda sim_s, expected_s=None: self.progress.advance(index, sim_s, expected_s))


def run_pool(jobs: Sequence[J], work: Callable[[J, Report], R], *, workers: int,
             expected_s: Callable[[J], float], label: Callable[[J, R], str],
             on_result: Callable[[int, J, R], None] | None = None, progress: bool = True) -> list[R]:
    """Every job through ``work`` in ``workers`` processes; the results in the jobs' order.

    A job that raises stops the pool (the runs not yet started are cancelled) and the error propagates;
    what finished before it has been passed to ``on_result``."""
    bar = Progress([expected_s(j) for j in jobs], enabled=progress)
    results: dict[int, R] = {}

    def finished(i: int, result: R) -> None:
        results[i] = result
        bar.finish(i, label(jobs[i], result))
        if on_result is not None:
            on_result(i, jobs[i], result)

    try:
        if workers <= 1 or len(jobs) <= 1:
            inline: _Inline[J, R] = _Inline(bar)
            for i, job in enumerate(jobs):
                finished(i, inline.run(work, i, job))
        else:
            _run_parallel(jobs, work, workers, bar, finished)
    finally:
        bar.close()
    return [results[i] for i in range(len(jobs))]


def _run_parallel(jobs: Sequence[J], work: Callable[[J, Report], R], workers: int, bar: Progress,
                  finished: Callable[[int, R], None]) -> None:
    ctx = mp.get_context("spawn")
    # A SimpleQueue's put writes to the pipe before it returns: a job's reports are readable before its result.
    q = ctx.SimpleQueue()
    pool = ctx.Pool(min(workers, len(jobs)), initializer=_init_worker, initargs=(q,))
    pending = {i: pool.apply_async(_call, (work, i, job)) for i, job in enumerate(jobs)}
    clean = False
    # A bench killed with SIGTERM (a timeout, `kill PID`) ends its workers too, through the finally below.
    previous = signal.signal(signal.SIGTERM, _exit) if threading.current_thread() is threading.main_thread() else None
    try:
        while pending:
            time.sleep(POLL_S)
            ready = sorted(k for k, r in pending.items() if r.ready())
            _drain(q, bar)  # after looking: every report of the jobs just finished is in
            for i in ready:
                finished(i, pending.pop(i).get())
        clean = True
    finally:
        if clean:
            pool.close()
        else:  # an error or an interrupt: the runs still going are of no use
            pool.terminate()
        pool.join()
        q.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _exit(signum: int, frame: Any) -> None:
    raise SystemExit(128 + signum)


def _drain(q: Any, bar: Progress) -> None:
    while not q.empty():
        bar.advance(*q.get())


# -- output -----------------------------------------------------------------------------------------

def group_label(scenario: str) -> str:
    """A short label for a scenario named by path (``/tmp/x/s017.toml`` → ``s017``); a name stays itself."""
    p = Path(scenario)
    return p.stem if p.suffix == ".toml" or "/" in scenario else scenario


def finite(x: Any) -> Any:
    """The document with NaN and infinities as null (JSON has neither)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    return x


def write_json_atomic(path: str | Path, doc: dict) -> None:
    """Write ``doc`` (NaN as null) so that a reader, or a bench killed meanwhile, sees the old or the new
    file, never half of one: a temporary file beside it, then a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(finite(doc), indent=1))
    os.replace(tmp, path)
