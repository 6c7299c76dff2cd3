"""``heeler record``, ``heeler replay`` and ``heeler bag info|repair``."""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

from common.cli import (Command, add_config_arguments, add_connect_arguments, connecting, load_config_from_args,
                        wait_for_shutdown)


def _recording_overrides(args: argparse.Namespace, flags: dict[str, str]) -> None:
    """Turn the command's own flags into ``--set recording.*`` overrides (validated like the config)."""
    for attr, key in flags.items():
        value = getattr(args, attr, None)
        if value is not None:
            args.overrides.append(f"recording.{key}={json.dumps(value)}")


# -- heeler record ---------------------------------------------------------------------------

def _add_record_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="DIR",
                        help="the rosbag2 directory to create (must not exist)")
    parser.add_argument("--keys", nargs="+", metavar="KEY", default=["**"],
                        help="key expressions relative to the robot's namespace, e.g. 'camera/**' scan "
                             "(a leading / makes one absolute; default: everything under the namespace)")
    parser.add_argument("--duration", type=float, metavar="SECONDS", help="stop after this long")
    parser.add_argument("--split-size", type=float, metavar="MB", help="start a new file at this size (0: never)")
    parser.add_argument("--split-duration", type=float, metavar="SECONDS",
                        help="start a new file after this long (0: never)")
    parser.add_argument("--compression", choices=["none", "zstd"], help="chunk compression")
    parser.add_argument("--type", dest="types", action="append", metavar="NAME=TYPE",
                        help="record a key outside the topic table as this type, e.g. my/temp=std_msgs/msg/Float32")
    add_connect_arguments(parser)


def _run_record(args: argparse.Namespace) -> int:
    from common.errors import BagError
    from common.recording.recorder import Recorder
    from common.recording.topics import parse_types
    from common.status import StatusReporter
    from common.transport import Wire

    _recording_overrides(args, {"split_size": "split_size_mb", "split_duration": "split_duration_s",
                                "compression": "compression", "types": "types"})
    cfg = load_config_from_args(args)
    if args.output.exists():  # refuse before waiting for a robot
        raise BagError(f"{args.output} exists already, not overwriting")
    parse_types(cfg.recording.types)
    with connecting(args, duration_s=args.duration) as deadline:  # --duration counts the wait for the robot too
        wire = Wire.open(cfg, "recorder")
    try:
        recorder = Recorder(wire, args.output, cfg.recording, patterns=args.keys, namespaces=cfg.robot.served)
        recorder.start()
        wire.announce("recorder")  # after start: a process that sees it alive knows it is subscribed
        status = StatusReporter(wire, period_s=cfg.status.period_s)
        status.add(recorder.status)
        status.start()
        stop = threading.Event()
        while not stop.is_set() and recorder.error is None:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                break
            wait_for_shutdown(stop, timeout_s=0.5 if left is None else min(0.5, left))
        status.stop()
        summary = recorder.stop()
    finally:
        wire.close()
    print(summary.line())
    if recorder.error is not None:
        print(f"heeler record: recording stopped: {recorder.error}; `heeler bag repair {args.output}` "
              "recovers what was written", file=sys.stderr)
        return 1
    return 0


RECORD = Command(
    name="record",
    help="record a robot's Zenoh streams into a rosbag2 directory (MCAP storage)",
    add_arguments=_add_record_arguments,
    run=_run_record,
    description="Record every message under the robot's namespace (or --keys), bytes exactly as received, with "
                "receive time, sender time and frame counter, into a rosbag2 directory with MCAP storage that "
                "ros2 bag, rosbags and Foxglove open. Ctrl-C closes it cleanly; after a kill, `heeler bag repair`.",
)


# -- heeler replay ---------------------------------------------------------------------------

def _add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("bag", type=Path, help="the recording (rosbag2 directory or .mcap file)")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor of the original timing (default 1)")
    parser.add_argument("--loop", action="store_true", help="start over at the end")
    parser.add_argument("--keys", nargs="+", metavar="KEY", default=[],
                        help="replay only these key expressions (relative to the namespace; default: all)")
    parser.add_argument("--exclude", nargs="+", metavar="KEY", default=[],
                        help="do not replay these, e.g. target detections status")
    parser.add_argument("--start", type=float, metavar="S", help="begin S seconds into the recording")
    parser.add_argument("--end", type=float, metavar="E", help="stop E seconds into the recording")
    parser.add_argument("--lockstep", action="store_true",
                        help="no timing: send each camera frame once the consumer acked the previous one on "
                             "replay/ack (run `heeler workstation --lockstep`)")
    parser.add_argument("--wait-for", metavar="ROLE", help="start once a process of ROLE (e.g. workstation) is up")
    parser.add_argument("--as-client", action="store_true",
                        help="connect to a running robot/router instead of standing in for the robot")
    add_connect_arguments(parser)


def _run_replay(args: argparse.Namespace) -> int:
    from common.recording.bag import Bag
    from common.recording.replayer import Replayer, ReplayOptions
    from common.transport import Wire

    cfg = load_config_from_args(args)
    bag = Bag(args.bag)
    options = ReplayOptions(rate=args.rate, loop=args.loop, start_s=args.start, end_s=args.end,
                            keys=tuple(args.keys), exclude=tuple(args.exclude), lockstep=args.lockstep,
                            wait_for=args.wait_for)
    # Without --as-client the replayer is the robot: it listens where the robot would, so a
    # workstation at the desk connects to it unchanged.
    with connecting(args):
        wire = Wire.open(cfg, "replayer" if args.as_client else "robot")
    stop = threading.Event()
    try:
        replayer = Replayer(wire, bag, cfg.recording, options)
        wire.announce("replayer" if args.as_client else "robot")
        done: list = []
        worker = threading.Thread(target=lambda: done.append(replayer.run(stop)), name="replay")
        worker.start()
        while worker.is_alive() and not stop.is_set():
            wait_for_shutdown(stop, timeout_s=0.2)  # Ctrl-C sets stop; the replay ends at its next message
        worker.join()
        time.sleep(0.3)  # let the last reliable messages leave before the session closes
        replayer.close()
    finally:
        wire.close()
    print(done[0].line() if done else "replay stopped")
    return 0


REPLAY = Command(
    name="replay",
    help="replay a recording on its keys, with the original timing (scaled) or in lockstep with a consumer",
    add_arguments=_add_replay_arguments,
    run=_run_replay,
    description="Publish a recording's messages on their keys: bytes as recorded, frame counters reproduced, "
                "camera_info answered as the robot does. By default the replayer stands in for the robot "
                "(listens on its endpoints). --lockstep feeds one frame per consumer ack, so a replayed run gives "
                "the same results every time.",
)


# -- heeler bag info|repair ------------------------------------------------------------------

def _add_bag_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bag_command", metavar="info|repair", required=True)
    info = sub.add_parser("info", help="topics, counts, duration, rates and sizes of a recording")
    info.add_argument("bag", type=Path)
    repair = sub.add_parser("repair", help="make a recording whose recorder was killed readable again")
    add_config_arguments(repair)
    repair.add_argument("bag", type=Path)
    repair.add_argument("--no-backup", action="store_true", help="delete the damaged original instead of keeping "
                        "it as BAG.damaged")
    repair.add_argument("--force", action="store_true", help="rewrite even a recording that looks intact")


def _run_bag(args: argparse.Namespace) -> int:
    if args.bag_command == "info":
        from common.recording.info import bag_info, format_info

        print(format_info(bag_info(args.bag)))
        return 0
    from common.recording.repair import repair_bag

    cfg = load_config_from_args(args)
    report = repair_bag(args.bag, cfg.recording, backup=not args.no_backup, force=args.force)
    print(report.line())
    for name, problem in report.damaged_files.items():
        print(f"  {name}: {problem}")
    return 0


BAG = Command(
    name="bag",
    help="inspect (info) or repair a recording",
    add_arguments=_add_bag_arguments,
    run=_run_bag,
    description="heeler bag info BAG: topics, types, counts, rates, sizes, lag and damage of a recording. "
                "heeler bag repair BAG: rewrite a recording whose recorder was killed from its intact chunks.",
)
