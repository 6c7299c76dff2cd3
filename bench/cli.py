"""``heeler bench``: benchmarks a user runs by name (``heeler bench paper``, ``heeler bench stress``)."""

from __future__ import annotations

import argparse

from common.cli import Command


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench", metavar="BENCH", required=True)
    paper = sub.add_parser("paper", help="the paper's following experiments (Tables 1–5) in lockstep",
                           description="Lockstep runs of the simulated robot following its target: corridor_blue, "
                                       "corridor_white, corridor_black with four features and corridor_black with two "
                                       "(paper §4.3), printed as the paper's Tables 2–5 and Table 1 beside its figures.")
    paper.add_argument("--runs", type=int, default=13, help="seeded runs per group (default 13; seeds 0..runs-1)")
    paper.add_argument("--scenarios", metavar="A,B,...",
                       help="run these scenarios instead of the paper's groups (e.g. side_by_side_same_direction,"
                            "side_by_side_opposite,pass_between_two,target_hidden_2s)")
    paper.add_argument("--features", type=lambda s: [int(x) for x in s.split(",")], default=[4], metavar="4|2|2,4",
                       help="with --scenarios: the feature sets to run (default 4)")
    paper.add_argument("--detector", type=lambda s: [d.strip() for d in s.split(",") if d.strip()],
                       default=["oracle"], metavar="oracle|ssdlite|ssdlite,oracle",
                       help="the person detector in the loop (default oracle); ssdlite: the packaged model on the "
                            "rendered frames; both: their tables side by side, same seeds")
    paper.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    paper.add_argument("--json", metavar="OUT", help="write every run and the summary as JSON")
    paper.add_argument("--plots", metavar="DIR", help="write PNG plots like the paper's Figs. 10–14 (seed 0 of each color)")
    paper.add_argument("--quick", action="store_true", help="3 runs per group (a quick look)")
    paper.add_argument("--no-progress", action="store_true", help="no progress bar")
    paper.add_argument("--config", metavar="FILE", help="base TOML configuration (default: built-in defaults)")
    paper.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                       help="override one setting for every run (repeatable)")


    stress = sub.add_parser("stress", help="following through random look-alike scenarios, failures by cause",
                            description="N random scenarios on the paper's map from the seed (look-alikes at the door, "
                                        "beside the corridor and near its end, companions, occluders, crossers, stops, "
                                        "lighting; each physically valid and decidable by a careful watcher), run in "
                                        "lockstep and judged as `bench paper` judges; every failure named by its cause.")
    stress.add_argument("--n", type=int, default=100, help="scenarios (default 100; scenario i of a seed is always the same)")
    stress.add_argument("--seed", type=int, default=1, help="seed of the scenarios (default 1)")
    stress.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    stress.add_argument("--json", metavar="OUT", help="write every run and the summary as JSON, after each run")
    stress.add_argument("--save", metavar="DIR", help="keep the scenario files here (replay: heeler demo --scenario FILE)")
    stress.add_argument("--features", type=lambda s: [int(s)], default=[4], metavar="4|2", help="identifier features (default 4)")
    stress.add_argument("--short", action="store_true", help="short walks (to x 9.5-11 m) with look-alikes only: a quick look")
    stress.add_argument("--only", type=lambda s: [int(x) for x in s.split(",")], metavar="I,J,...",
                        help="run only these scenarios of the seed (e.g. the failures of a run, after a change)")
    stress.add_argument("--no-progress", action="store_true", help="no progress bar")
    stress.add_argument("--config", metavar="FILE", help="base TOML configuration (default: built-in defaults)")
    stress.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                        help="override one setting for every run (repeatable)")


def _run(args: argparse.Namespace) -> int:
    from common.errors import ConfigError

    if args.bench == "paper":
        from bench.paper import main

        if args.quick:
            args.runs = min(args.runs, 3)
        if args.runs < 1 or args.jobs < 1 or any(f not in (2, 4) for f in args.features):
            raise ConfigError("heeler bench paper", "--runs/--jobs/--features", "runs and jobs ≥ 1, features 2 or 4")
        if not args.detector or any(d not in ("oracle", "ssdlite") for d in args.detector):
            raise ConfigError("heeler bench paper", "--detector", f"= {','.join(args.detector)}: oracle, ssdlite "
                                                                  "or both (comma-separated)")
        return main(args)
    if args.bench == "stress":
        from bench.stress import main as stress_main

        if (args.n < 1 or args.jobs < 1 or args.seed < 0 or args.features[0] not in (2, 4)
                or any(i < 0 for i in args.only or ())):
            raise ConfigError("heeler bench stress", "--n/--jobs/--seed/--features/--only",
                              "n and jobs ≥ 1, seed ≥ 0, features 2 or 4, indices ≥ 0")
        return stress_main(args)
    return 2


BENCH = Command(
    name="bench",
    help="benchmarks: `heeler bench paper` (the paper's following experiments), `heeler bench stress` (random look-alikes)",
    add_arguments=_add_arguments,
    run=_run,
    description="Benchmarks a user runs by name. paper: the paper's §4.3 following experiments as its tables. "
                "stress: random look-alike scenarios on the paper's map, failures by cause.",
)
