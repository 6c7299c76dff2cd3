"""Lockstep real-time factor on one core, and where a frame's wall time goes.

    python bench/realtime.py [--scenario corridor_blue] [--seed 0] [--detector oracle,ssdlite]
                             [--seconds 20] [--encode] [--profile DIR]
    python bench/realtime.py --against OLD_CHECKOUT [--repeat 3] [...]

Per detector, one following run as ``heeler bench paper`` runs it (two hosts, perception and
control, the evaluator; ``--encode``: images as JPEG/PNG across the link, as ``heeler demo
--lockstep --encode``), on one core (OpenCV and onnxruntime on one thread); then the simulator
with only the oracle stage (what the simulator alone costs). Each prints its real-time factor
and the wall ms per frame split into the renderer, the rest of the simulation, each stage, the
evaluator, the link's CDR coding and the loop itself (Bus dispatch, message routing). On a shared
machine wall time counts other jobs' time slices too, so the factor is also given per CPU second of
this process (``time.process_time``; one thread: the one-core figure), which load changes far less.
``--profile DIR`` also writes a cProfile of each run (``python -m pstats DIR/oracle.prof``).

``--against DIR`` compares this checkout with another (e.g. ``git worktree add /tmp/old main``): the
same runs, each in a fresh process of either checkout in turn, ``--repeat`` times, and prints both
real-time factors (medians) and their ratio — side by side in one run, as timings on a shared machine
must be. Only what both checkouts have is used (``follow_config``, ``lockstep_follow``, the runner).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import cv2  # noqa: E402

from bench.follow import follow_config, lockstep_follow  # noqa: E402
from bench.lockstep import LockstepResult, LockstepRunner  # noqa: E402
from common import keys  # noqa: E402
from common.config import HeelerConfig  # noqa: E402
from workstation_side.detection.oracle import OracleDetector  # noqa: E402

SIM_PARTS = ("render", "truth", "base", "odom", "scan", "camera")
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}  # numpy's BLAS too


class OracleOnly:
    """Stage: the oracle's detections of every frame, and nothing else (the simulator's own cost)."""

    name, inputs, outputs = "oracle only", (keys.SIM_TRUTH,), ()

    def __init__(self, cfg: HeelerConfig) -> None:
        self.oracle, self.boxes = OracleDetector(cfg.oracle), 0

    def handle(self, topic: Any, msg: Any, now_ns: int) -> tuple:
        self.boxes += len(self.oracle.detect(msg))
        return ()


def split(runner: LockstepRunner, wall_s: float, frames: int) -> list[tuple[str, float]]:
    """(part, ms per frame) of a run, the loop's own share last; they add up to the wall time."""
    timing = runner.timing
    parts = [(name, timing[name]) for name in SIM_PARTS if timing[name] > 0]
    parts += sorted(((n, s) for n, s in timing.items() if n not in SIM_PARTS), key=lambda kv: -kv[1])
    parts.append(("loop, bus dispatch", wall_s - sum(s for _, s in parts)))
    return [(name, 1000.0 * s / max(frames, 1)) for name, s in parts]


def _profiled(profile: Path | None, name: str, fn: Any) -> Any:
    if profile is None:
        return fn()
    prof = cProfile.Profile()
    out = prof.runcall(fn)
    profile.mkdir(parents=True, exist_ok=True)
    prof.dump_stats(profile / f"{name}.prof")
    return out


Run = tuple[str, LockstepRunner, LockstepResult, float, str]  # title, runner, result, CPU seconds, note


def _setup_note(total_wall_s: float, res: LockstepResult) -> str:
    """What a run costs besides its frames: building the stages, the world and the evaluator (wall seconds)."""
    return f"; set-up before the first frame {max(total_wall_s - res.wall_s, 0.0):.2f} s wall"


def follow_run(args: argparse.Namespace, detector: str) -> Run:
    cfg = follow_config(scenario=args.scenario, seed=args.seed, detector=detector,
                        overrides=["detector.threads=1", *args.overrides])
    cpu0, wall0 = time.process_time(), time.perf_counter()
    run = _profiled(args.profile, detector,
                    lambda: lockstep_follow(cfg, encode=args.encode, max_s=args.seconds, timed=True))
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    note = f"{run.row.status} ({run.row.reason}), tracking rate {run.row.rate:.3f}" + _setup_note(wall, run.result)
    return f"follow, {detector}" + (", encoded" if args.encode else ""), run.runner, run.result, cpu, note


def oracle_only_run(args: argparse.Namespace) -> Run:
    cfg = follow_config(scenario=args.scenario, seed=args.seed, overrides=args.overrides)
    wall0 = time.perf_counter()
    runner = LockstepRunner(cfg, [OracleOnly(cfg)], timed=True)
    cpu0 = time.process_time()
    res = _profiled(args.profile, "oracle_only", lambda: runner.run(seconds=args.seconds or 20.0))
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    color, depth = runner.images
    return "simulator + oracle stage only", runner, res, cpu, \
        f"images rendered: color {color}, depth {depth}" + _setup_note(wall, res)


# One run in a fresh process of a checkout (its cwd): only APIs that older checkouts have too.
_ONE_RUN = """
import json, sys, time
import cv2
cv2.setNumThreads(1)
from bench.follow import follow_config, lockstep_follow
from bench.lockstep import LockstepRunner
from common import keys, messages
from workstation_side.detection.oracle import OracleDetector
kind, scenario, seed, seconds, sets, encode = json.loads(sys.argv[1])
messages.typestore()  # built once per process: not part of a run
cfg = follow_config(scenario=scenario, seed=seed, detector="oracle" if kind == "oracle only" else kind,
                    overrides=["detector.threads=1", *sets])
cpu0 = time.process_time()
if kind == "oracle only":
    class Only:
        name, inputs, outputs = "oracle only", (keys.SIM_TRUTH,), ()
        def __init__(self): self.oracle = OracleDetector(cfg.oracle)
        def handle(self, topic, msg, now_ns):
            self.oracle.detect(msg)
            return ()
    res = LockstepRunner(cfg, [Only()]).run(seconds=seconds or 20.0)
else:
    res = lockstep_follow(cfg, max_s=seconds, encode=encode).result
print(json.dumps([res.sim_s, res.wall_s, time.process_time() - cpu0, res.frames]))
"""


def compare(args: argparse.Namespace, kinds: list[str]) -> None:
    """Each run alternately in the other checkout and this one; medians of the real-time factors."""
    here = Path(__file__).resolve().parent.parent
    print(f"heeler lockstep real-time factor, {args.against} (before) against {here} (after): {args.scenario} "
          f"seed {args.seed}, one core, median of {args.repeat}" + (", images encoded" if args.encode else ""))
    for kind in kinds:
        spec = json.dumps([kind, args.scenario, args.seed, args.seconds, args.overrides, args.encode])
        got: dict[tuple[str, str], list[float]] = {}
        for _ in range(args.repeat):
            for name, tree in (("before", args.against), ("after", here)):
                out = subprocess.run([sys.executable, "-c", _ONE_RUN, spec], cwd=tree, capture_output=True,
                                     text=True, check=True, env={**os.environ, **ONE_THREAD})
                sim_s, wall_s, cpu_s, frames = json.loads(out.stdout.strip().splitlines()[-1])
                got.setdefault((name, "wall"), []).append(sim_s / wall_s)
                got.setdefault((name, "cpu"), []).append(sim_s / cpu_s)
        for clock in ("cpu", "wall"):
            before, after = (statistics.median(got[(k, clock)]) for k in ("before", "after"))
            print(f"  {kind:12s} per {clock:4s} s: before {before:5.2f}x  after {after:5.2f}x  ratio "
                  f"{after / before:4.2f}  ({frames} frames; runs: before "
                  f"{', '.join(f'{f:.2f}' for f in got[('before', clock)])}; after "
                  f"{', '.join(f'{f:.2f}' for f in got[('after', clock)])})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="corridor_blue")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--detector", default="oracle,ssdlite", help="comma-separated: oracle, ssdlite")
    ap.add_argument("--seconds", type=float, help="simulated seconds per run (default: the whole run)")
    ap.add_argument("--encode", action="store_true", help="images as JPEG/PNG across the link")
    ap.add_argument("--profile", type=Path, metavar="DIR", help="write a cProfile of each run here")
    ap.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides")
    ap.add_argument("--against", type=Path, metavar="DIR", help="compare with the checkout in DIR (before)")
    ap.add_argument("--repeat", type=int, default=3, help="with --against: runs per checkout (default 3)")
    args = ap.parse_args()
    kinds = [d.strip() for d in args.detector.split(",") if d.strip()]
    if args.against is not None:
        compare(args, kinds + ["oracle only"])
        return
    cv2.setNumThreads(1)
    runs = [follow_run(args, d) for d in kinds] + [oracle_only_run(args)]
    print(f"heeler lockstep real-time factor: {args.scenario} seed {args.seed}, one core"
          + (" (cProfile on: slower)" if args.profile else ""))
    for title, runner, res, cpu, note in runs:
        parts = split(runner, res.wall_s, res.frames)
        total = sum(ms for _, ms in parts)
        print(f"\n{title}: {res.sim_s:.1f} s simulated, {res.frames} frames, real-time factor "
              f"{res.realtime_factor:.2f}x wall, {res.sim_s / cpu:.2f}x per CPU second ({total:.2f} wall ms per "
              f"frame); {note}")
        for name, ms in parts:
            print(f"  {name:34s} {ms:7.2f} ms/frame  {100 * ms / total:5.1f} %")


if __name__ == "__main__":
    main()
