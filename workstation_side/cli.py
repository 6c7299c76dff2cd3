"""``heeler workstation`` and ``heeler drive``."""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from common.cli import (Command, add_config_arguments, add_connect_arguments, connecting, load_config_from_args,
                        remaining)


def _add_workstation_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("--save-frames", metavar="DIR", type=Path,
                        help="write every decoded color/depth frame as PNG into DIR (debugging)")
    parser.add_argument("--duration", metavar="SECONDS", type=float, help="exit after this long")
    parser.add_argument("--lockstep", action="store_true",
                        help="for `heeler replay --lockstep`: take every message in order and ack each frame on "
                             "replay/ack once all stages handled it; the clock is the messages' stamps")
    parser.add_argument("--stages", metavar="NAMES",
                        help="run these stages (comma-separated: perception, control) instead of those [placement] "
                             "puts on the workstation; the robot starts its companion process this way")
    parser.add_argument("--ui", metavar="HOST:PORT", help="also serve the browser page here (docs/ui.md)")
    add_connect_arguments(parser)


def _run_workstation(args: argparse.Namespace) -> int:
    from common.config.workstation import PLACEABLE
    from common.errors import ConfigError

    from common.source_camera import resolve_camera

    cfg = load_config_from_args(args)  # a bad config is refused before the heavy imports
    # the robot's camera is its folder's or video's size: read the same files when they are on this host
    cfg = resolve_camera(cfg, config_path=args.config or "--set", elsewhere_ok=True)
    from workstation_side.process import WorkstationProcess
    from workstation_side.ui.service import parse_address

    stages = None
    if args.stages is not None:
        stages = [s.strip() for s in args.stages.split(",") if s.strip()]
        unknown = sorted(set(stages) - set(PLACEABLE))
        if unknown:
            raise ConfigError("--stages", ",".join(unknown), f"unknown stage(s); placeable: {', '.join(PLACEABLE)}")
    ui_address = parse_address(args.ui) if args.ui else None
    with connecting(args, duration_s=args.duration) as deadline:  # --duration counts the wait for the robot too
        process = WorkstationProcess(cfg, save_frames=args.save_frames, lockstep=args.lockstep, stages=stages,
                                     role="workstation" if stages is None else "companion")
    ui = None
    if ui_address is not None:  # the page shares the pipelines' Zenoh session: no second copy of the streams
        from workstation_side.ui.cli import serve

        ui = serve(cfg, {p.namespace: p.wire for p in process.pipelines}, ui_address)
    try:
        process.run(threading.Event(), duration_s=remaining(deadline))
    finally:
        if ui is not None:
            ui.stop()
    return 0


def _add_drive_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("vx", type=float, help="forward speed, m/s")
    parser.add_argument("wz", type=float, help="turn rate, rad/s (positive turns left)")
    parser.add_argument("--for", dest="duration", type=float, default=1.0, metavar="SECONDS",
                        help="how long to drive (default 1 s); a zero command follows")
    parser.add_argument("--rate", type=float, default=20.0, metavar="HZ", help="publishing rate (default 20)")
    parser.add_argument("--resume", action="store_true",
                        help="first clear the robot's link-loss stop (a manual resume; see docs/network.md)")
    add_connect_arguments(parser)


def _run_drive(args: argparse.Namespace) -> int:
    cfg = load_config_from_args(args)
    from workstation_side.drive import drive

    with connecting(args):  # --for is how long to drive once connected, not how long to wait
        sent = drive(cfg, args.vx, args.wz, args.duration, rate_hz=args.rate, resume=args.resume)
    print(f"sent {sent} cmd_vel ({args.vx} m/s, {args.wz} rad/s) over {args.duration} s to {cfg.robot.namespace}")
    return 0


WORKSTATION = Command(
    name="workstation",
    help="run the workstation process (receive streams; perception and control when placed here)",
    add_arguments=_add_workstation_arguments,
    run=_run_workstation,
    description="Run the workstation process: subscribes to the robot's camera streams, decodes and pairs "
                "them by stamp, reports fps, bandwidth and latency, and runs the stages placed on the workstation.",
)

DRIVE = Command(
    name="drive",
    help="publish a constant cmd_vel for a while (check that a robot moves)",
    add_arguments=_add_drive_arguments,
    run=_run_drive,
    description="Publish cmd_vel VX WZ at a fixed rate for --for seconds, then stop. A manual check of a robot.",
)
