"""``heeler sim``: run the simulator as the robot process, or take a quick look at a scenario."""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from common.cli import Command, add_config_arguments
from common.errors import ConfigError


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("--scenario", metavar="NAME", help="scenario name in configs/scenarios/ or a TOML path "
                        "(default: [sim] scenario); with --sheet a comma-separated list")
    parser.add_argument("--seed", type=int, help="seed of the run (default: [sim] seed, else the scenario's)")
    parser.add_argument("--look", metavar="OUT", type=Path,
                        help="do not start the robot: write the rendered streams, the robot trailing the target, "
                             "as PNGs into folder OUT or as a video when OUT ends in .mp4/.avi")
    parser.add_argument("--frames", type=int, help="with --look: this many frames (default: the whole scenario)")
    parser.add_argument("--every", type=int, default=1, help="with --look: keep every n-th frame")
    parser.add_argument("--sheet", metavar="PNG", type=Path, help="write a contact sheet of the scenarios and exit")
    parser.add_argument("--at", metavar="T1,T2,...", type=_times,
                        help="with --sheet: the moments to show, in simulated seconds (default: the start and three "
                             "points of the target's walk)")
    parser.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")


def _times(text: str) -> list[float]:
    """``--at``: comma-separated simulated times, each a finite number of seconds ≥ 0."""
    try:
        times = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give times in seconds, e.g. 2,10.5,30") from None
    if not times or not all(0.0 <= t < float("inf") for t in times):
        raise argparse.ArgumentTypeError(f"{text!r}: give one or more times in seconds, each 0 or more")
    return times


def _sets(args: argparse.Namespace, *, as_robot: bool) -> list[str]:
    """The overrides this command applies on top of --config (--set, the sim devices, --scenario, --seed)."""
    sets = list(args.overrides)
    if as_robot:
        sets += ['camera_source.kind="sim"', 'base.kind="sim"', 'lidar.kind="sim"']
    if args.scenario and not args.sheet:
        sets.append(f'sim.scenario="{args.scenario}"')
    if args.seed is not None:
        sets.append(f"sim.seed={args.seed}")
    return sets


def _config(args: argparse.Namespace, *, as_robot: bool):  # -> HeelerConfig
    from common.config import load_config

    return load_config(args.config, overrides=_sets(args, as_robot=as_robot))


def _run(args: argparse.Namespace) -> int:
    from robot_side.sim.scenario import scenario_names

    if args.list:
        print("\n".join(scenario_names()))
        return 0
    if args.every < 1:
        raise ConfigError("--every", str(args.every), "must be >= 1")
    if args.at and not args.sheet:
        raise ConfigError("--at", ",".join(f"{t:g}" for t in args.at), "only with --sheet")
    if args.sheet:
        from robot_side.sim.looks import contact_sheet

        cfg = _config(args, as_robot=False)
        names = args.scenario.split(",") if args.scenario else scenario_names()
        print(contact_sheet(cfg, names, args.sheet, times=args.at))
        return 0
    if args.look:
        from robot_side.sim.looks import write_look
        from robot_side.sim.world import SimWorld

        cfg = _config(args, as_robot=False)
        n = write_look(SimWorld.from_config(cfg), args.look, frames=args.frames, every=args.every, fps=cfg.camera.fps)
        print(f"{n} frames written to {args.look}")
        return 0
    from robot_side.process import RobotProcess

    cfg = _config(args, as_robot=True)
    RobotProcess(cfg, config_path=args.config or "--set", config_file=args.config,
                 overrides=_sets(args, as_robot=True)).run(threading.Event())
    return 0


SIM = Command(
    name="sim",
    help="run the simulator as the robot (camera, LiDAR, base, sim/truth), or write a quick look at a scenario",
    add_arguments=_add_arguments,
    run=_run,
    description="Run the robot process with the simulator as its camera, LiDAR and base (publishes the camera "
                "streams, scan, odom and sim/truth; drives from cmd_vel through the safety layer). --look and --sheet "
                "render a scenario to files instead.",
)
