"""``heeler bench paper``: the paper's §4.3 experiments in lockstep, as its Tables 1–5, side by side.

Groups (13 seeded runs each by default): corridor_blue, corridor_white and corridor_black with four
features, and corridor_black with two (color + height, paper §4.3.2). Every run is a lockstep
run of the simulated robot and heeler's perception and control (oracle detector, or with
``--detector ssdlite`` the packaged detector on the rendered frames: its groups are labelled
``[ssdlite]`` and run the same seeds), judged by :mod:`bench.evaluation`. Runs go to ``--jobs``
worker processes; the same seed is always the same run.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from bench.evaluation import RunRow
from bench.paper_data import NO_TOTAL, PAPER, ROWS, SUCCESSFUL_ONLY, TABLE1
from bench.runner import Report, group_label, run_pool, write_json_atomic

DEFAULT_GROUPS = (("corridor_blue", 4), ("corridor_white", 4), ("corridor_black", 4), ("corridor_black", 2))
PLOT_SEED = 0  # the run of each color that is plotted (Figs. 10–14)


@dataclass(frozen=True)
class Job:
    scenario: str
    features: int
    seed: int
    keep_people: bool = False
    config: str | None = None
    overrides: tuple[str, ...] = ()
    detector: str = "oracle"

    @property
    def group(self) -> str:
        return f"{group_label(self.scenario)}/{self.features}" + ("" if self.detector == "oracle"
                                                                   else f" [{self.detector}]")


def paper_group(group: str) -> dict | None:
    """The paper's figures for a group, whichever detector ran it."""
    return PAPER.get(group.split(" [")[0])


def run_job(job: Job, report: Report) -> tuple[Job, RunRow, list | None]:
    """One lockstep run (in a worker process): its row, and its frame records when they are to be plotted."""
    import cv2

    from bench.follow import follow_config, lockstep_follow

    cv2.setNumThreads(1)  # the workers are the parallelism (and one run is the same run either way)
    cfg = follow_config(job.config, scenario=job.scenario, seed=job.seed, features=job.features,
                        detector=job.detector, overrides=("detector.threads=1", *job.overrides))
    run = lockstep_follow(cfg, keep_people=job.keep_people, on_frame=lambda f: report(f.time_s))
    return job, run.row, (run.evaluator.records if job.keep_people else None)


def expected_s(job: Job) -> float:
    """The most simulated time a job can take: its scenario's duration (it usually ends sooner, when judged)."""
    from robot_side.sim.scenario import load_scenario

    return load_scenario(job.scenario).spec.duration_s


def jobs_for(groups: Sequence[tuple[str, int]], runs: int, *, plots: bool, config: str | None = None,
             overrides: Sequence[str] = (), detectors: Sequence[str] = ("oracle",)) -> list[Job]:
    plotted: set[str] = set()
    out = []
    for detector in detectors:
        for scenario, features in groups:
            for seed in range(runs):
                keep = plots and seed == PLOT_SEED and features == 4 and scenario not in plotted
                if keep:
                    plotted.add(scenario)
                out.append(Job(scenario, features, seed, keep, config, tuple(overrides), detector))
    return out


Result = tuple[Job, RunRow, list | None]  # a run: its job, its row, its frame records when plotted


def run_all(jobs: list[Job], *, workers: int, progress: bool = True,
            on_result: Callable[[int, Job, Result], None] | None = None) -> list[Result]:
    """Every job, in ``workers`` processes, with a progress bar in simulated time on stderr."""
    return run_pool(jobs, run_job, workers=workers, expected_s=expected_s, progress=progress, on_result=on_result,
                    label=lambda job, res: f"{job.group} seed {job.seed}: {res[1].status} rate {res[1].rate:.3f}")


# -- statistics and tables --------------------------------------------------------------------------

def _value(row: RunRow, key: str) -> float:
    return float(getattr(row, key))


def group_stats(rows: Sequence[RunRow], key: str) -> tuple[float | None, float, float]:
    """(total, mean, sample std) of one table row over a group; rates over the successful runs, as the paper."""
    use = [r for r in rows if r.success] if key in SUCCESSFUL_ONLY else list(rows)
    vals = [_value(r, key) for r in use if math.isfinite(_value(r, key))]
    total = None if key in NO_TOTAL else sum(_value(r, key) for r in rows)
    mean = statistics.fmean(vals) if vals else math.nan
    std = statistics.stdev(vals) if len(vals) > 1 else math.nan
    return total, mean, std


def summary(rows: Sequence[RunRow]) -> dict[str, Any]:
    """The JSON summary of a group: runs, successes, tracking rates."""
    n, N = sum(r.n for r in rows), sum(r.N for r in rows)
    n_m, N_m = sum(r.n_m for r in rows), sum(r.N_m for r in rows)
    return {"runs": len(rows), "successes": sum(r.success for r in rows),
            "tracking_rate": n / N if N else math.nan,               # Σn / ΣN over every run
            "tracking_rate_model": n_m / N_m if N_m else math.nan,
            "mean_rate_successful": group_stats(rows, "rate")[1],    # the paper's "average" row
            "min_rate": min((r.rate for r in rows), default=math.nan),
            "wrong_frames": sum(r.wrong for r in rows),
            "fps": group_stats(rows, "fps")[1], "sim_ms_per_frame": group_stats(rows, "sim_ms")[1]}


def _fmt(x: float | None, key: str = "") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if key in ("N", "N_m", "n", "lost_model", "lost_noise", "lost") and float(x).is_integer():
        return f"{int(x)}"
    return f"{x:.2f}"


def group_table(group: str, rows: Sequence[RunRow]) -> str:
    """One group as the paper prints it (runs as columns), with heeler's and the paper's total/average/std."""
    paper = paper_group(group)
    title = f"{group} ({len(rows)} runs)" + (f" — paper Table {paper['table']}" if paper else "")
    head = ["Parameters"] + [f"s{r.seed}" for r in rows] + ["Total", "Average", "Std"]
    if paper:
        head += ["paper Total", "paper Avg", "paper Std"]
    body = [["Experiment status"] + [r.status for r in rows] + [f"{sum(r.success for r in rows)}/{len(rows)}", "-", "-"]
            + ([f"{paper['successes']}/{paper['runs']}", "-", "-"] if paper else [])]
    for key, label in ROWS:
        total, mean, std = group_stats(rows, key)
        cells = [label] + [_fmt(_value(r, key) if (r.success or key not in SUCCESSFUL_ONLY) else None, key)
                           for r in rows] + [_fmt(total, key), _fmt(mean), _fmt(std)]
        if paper:
            pt, pm, ps = paper["rows"][key]
            cells += [_fmt(pt, key), _fmt(pm), _fmt(ps)]
        body.append(cells)
    sim = group_stats(rows, "sim_ms")[1]
    widths = [max(len(r[i]) for r in [head] + body) for i in range(len(head))]
    lines = [title, "  ".join(h.ljust(widths[0]) if i == 0 else h.rjust(widths[i]) for i, h in enumerate(head))]
    lines.append("-" * len(lines[-1]))
    lines += ["  ".join(c.ljust(widths[0]) if i == 0 else c.rjust(widths[i]) for i, c in enumerate(r)) for r in body]
    failed = [f"s{r.seed}: {r.reason}" for r in rows if not r.success]
    rate = statistics.fmean(r.camera_fps for r in rows)
    lines.append(f"fps = perception frames per CPU second (one core); frames judged per second: {rate:.1f}"
                 + (f"; the simulator's own cost, not counted: {sim:.1f} ms/frame" if math.isfinite(sim) else ""))
    if failed:
        lines.append("failed: " + "; ".join(failed))
    return "\n".join(lines)


def table1(groups: dict[str, list[RunRow]]) -> str:
    """Table 1: successful experiments per feature set and shirt color, heeler against the paper."""
    w = 18 if any(" [" in g for g in groups) else 8  # room for "black [ssdlite]"
    lines = ["Table 1 — successful experiments", f"{'features':<22}{'shirt':<{w}}{'heeler':>10}{'paper':>10}"
             f"{'tracking rate':>15}"]
    shown = set()
    for group, feats, shirt in TABLE1:
        # The oracle's row, then a detector's beside it.
        for g in sorted((k for k in groups if paper_group(k) is PAPER[group]), key=lambda k: " [" in k):
            shown.add(g)
            s = summary(groups[g])
            paper = PAPER[group]
            label = f"{shirt} {g[len(group) + 1:]}".strip()
            lines.append(f"{feats:<22}{label:<{w}}{s['successes']:>7}/{s['runs']:<2}"
                         f"{paper['successes']:>7}/{paper['runs']:<2}{s['tracking_rate']:>15.3f}")
    others = [g for g in groups if g not in shown]
    for g in others:
        s = summary(groups[g])
        lines.append(f"{g:<{22 + w}}{s['successes']:>7}/{s['runs']:<2}{'':>10}{s['tracking_rate']:>15.3f}")
    return "\n".join(lines)


def document(results: Sequence[Result]) -> dict:
    """The JSON document of the runs so far: every run and the summary per group."""
    groups = _groups(results)
    return {"runs": [{**r.as_dict(), "group": j.group} for j, r, _ in results],
            "summary": {g: {**summary(rows), **({"paper_successes": paper_group(g)["successes"]}
                                                if paper_group(g) else {})}
                        for g, rows in groups.items()}}


def report(results: Sequence[Result]) -> tuple[str, dict]:
    """The printed tables and the JSON document of a bench."""
    groups = _groups(results)
    text = "\n\n".join([group_table(g, rows) for g, rows in groups.items()] + [table1(groups)])
    return text, document(results)


def _groups(results: Sequence[Result]) -> dict[str, list[RunRow]]:
    groups: dict[str, list[RunRow]] = {}
    for job, row, _ in results:
        groups.setdefault(job.group, []).append(row)
    return groups


def main(args: Any) -> int:
    if args.plots is not None:
        from bench.plots import require_pyplot

        require_pyplot()  # a missing matplotlib is said now (exit 2), not after the whole run
    groups = DEFAULT_GROUPS if not args.scenarios else tuple(
        (s.strip(), f) for s in args.scenarios.split(",") if s.strip() for f in args.features)
    jobs = jobs_for(groups, args.runs, plots=args.plots is not None, config=args.config, overrides=args.overrides,
                    detectors=args.detector)
    t0 = time.monotonic()
    command = " ".join(sys.argv)
    done: dict[int, Result] = {}

    def keep(index: int, _job: Job, result: Result) -> None:  # the JSON so far, after every run
        done[index] = result
        if args.json:
            write_json_atomic(args.json, {**document([done[k] for k in sorted(done)]), "command": command,
                                          "planned_runs": len(jobs), "complete": False})

    results = run_all(jobs, workers=args.jobs, progress=not args.no_progress, on_result=keep)
    text, doc = report(results)
    doc["wall_s"] = time.monotonic() - t0
    doc["command"] = command
    doc["planned_runs"], doc["complete"] = len(jobs), True
    print(text)
    print(f"\n{len(jobs)} runs in {doc['wall_s']:.0f} s with {args.jobs} worker(s)")
    if args.json:
        write_json_atomic(args.json, doc)
        print(f"wrote {args.json}")
    if args.plots is not None:
        from bench.plots import paper_figures

        for path in paper_figures({j.scenario: recs for j, _, recs in results if recs is not None}, Path(args.plots)):
            print(f"wrote {path}")
    return 0
