"""``heeler robot``: run the robot process."""

from __future__ import annotations

import argparse
import threading

from common.cli import Command, add_config_arguments, load_config_from_args


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)


def _run(args: argparse.Namespace) -> int:
    from common.source_camera import resolve_camera

    cfg = load_config_from_args(args)  # a bad config is refused before the heavy imports
    cfg = resolve_camera(cfg, config_path=args.config or "--set")  # a folder's or video's size, a video's rate
    from robot_side.process import RobotProcess

    RobotProcess(cfg, config_path=args.config or "--set", config_file=args.config,
                 overrides=args.overrides).run(threading.Event())
    return 0


ROBOT = Command(
    name="robot",
    help="run the robot process (camera, base, safety; stages placed on the robot)",
    add_arguments=_add_arguments,
    run=_run,
    description="Run the robot process: publishes camera frames and odometry, drives the base from cmd_vel "
                "through the safety layer, and runs the stages [placement] puts on the robot.",
)
