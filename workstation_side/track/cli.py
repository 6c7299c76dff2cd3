"""``heeler track INPUT``: the offline tracker — heeler's perception over a video, an image folder or a bag.

    heeler track VIDEO|FOLDER|BAG (--select X,Y@FRAME | --track ID@FRAME | --nearest)
                 [--out annotated.mp4] [--jsonl results.jsonl] [--gt gt.txt|gt.xml] [--depth DIR] [--fps FPS]

Every frame of the input is processed in order at the input's own size and rate, through the same
perception stage the workstation runs (:mod:`workstation_side.track.loop`), with the configured detector,
tracker and identifier (``--config``/``--set``, as every command).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from typing import Any

from common.cli import Command, add_config_arguments, load_config_from_args
from common.errors import HeelerError


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="INPUT", help="a video file, a folder of images (or with a frames/ or img1/ "
                                                     "subfolder), or a heeler bag (rosbag2 folder or .mcap)")
    who = parser.add_mutually_exclusive_group(required=True)
    who.add_argument("--select", metavar="X,Y@FRAME", help="follow the person at this pixel of frame FRAME "
                                                          "(1 = the first; as a click on the page)")
    who.add_argument("--track", metavar="ID@FRAME", help="follow the tracker's track ID from frame FRAME on")
    who.add_argument("--nearest", action="store_true",
                     help="follow the nearest person near the image centre of the first frame that shows someone")
    parser.add_argument("--out", metavar="VIDEO", help="write the annotated frames here (.mp4, .avi or .mkv): "
                                                       "target green, last known box yellow, others red")
    parser.add_argument("--jsonl", metavar="FILE", help="write one TargetState a line (JSON) here")
    parser.add_argument("--gt", metavar="FILE", help="ground truth, MOT (gt.txt) or CVML XML: print the share of "
                                                     "frames the target is named and the share someone else is")
    parser.add_argument("--gt-first", type=int, metavar="N", help="the ground truth's frame number of the input's "
                                                                  "first frame (default: 1 for MOT, the file's "
                                                                  "first for CVML)")
    parser.add_argument("--match-iou", type=float, default=0.3, metavar="IOU",
                        help="a box shows the truth person it overlaps most at this IoU or more (default 0.3)")
    parser.add_argument("--depth", metavar="DIR", help="an image folder's depth: 16-bit PNGs in mm, paired by order")
    parser.add_argument("--fps", type=float, metavar="FPS", help="the input's frame rate (default: the video's, "
                                                                 "a folder's seqinfo.ini, else camera.fps)")
    parser.add_argument("--robot", metavar="NS", help="a bag of several robots: whose camera to read")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_arguments(parser)


def _choice(args: argparse.Namespace) -> Any:
    from workstation_side.track.loop import Choice

    if args.select is not None:
        return Choice.parse("pixel", args.select)
    if args.track is not None:
        return Choice.parse("track", args.track)
    return Choice.parse("nearest")


def _progress(total: int | None, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc="heeler track", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1)


def _camera_keys_set(overrides: list[str]) -> set[str]:
    """The ``[camera]`` settings named by ``--set camera.KEY=VALUE``: the input's calibration leaves them be."""
    named = (item.partition("=")[0].strip() for item in overrides)
    return {key.removeprefix("camera.") for key in named if key.startswith("camera.")}


def _run(args: argparse.Namespace) -> int:
    from workstation_side.track.annotate import Annotator, VideoOut
    from workstation_side.track.loop import TrackLoop
    from workstation_side.track.results import JsonlOut
    from workstation_side.track.sources import open_input
    from workstation_side.track.truth import judge, read_truth

    if args.fps is not None and not 0.0 < args.fps <= 240.0:
        raise HeelerError(f"--fps {args.fps}: expected a rate in (0, 240]")
    if not 0.0 < args.match_iou <= 1.0:
        raise HeelerError(f"--match-iou {args.match_iou}: expected a value in (0, 1]")
    choice = _choice(args)
    cfg = load_config_from_args(args)
    truth = read_truth(args.gt, first=args.gt_first) if args.gt else None  # refused before any work
    source = open_input(args.input, depth=args.depth, fps=args.fps, default_fps=cfg.camera.fps, robot=args.robot)
    cfg = source.camera_config(cfg, keep=_camera_keys_set(args.overrides))
    total = f"{source.frames} frames" if source.frames is not None else "frames"
    print(f"heeler track: {source.kind} {source.path}: {total}, {source.width}x{source.height} at "
          f"{source.fps:.2f} fps ({source.fps_source}); detector {cfg.detector.kind}, tracker {cfg.tracker.kind}, "
          f"identifier {getattr(cfg.identifier, 'mode', 'paper')}", flush=True)
    if source.calibration is not None:
        c = cfg.camera
        print(f"camera from {source.calibration}: fx {c.fx:.1f} fy {c.fy:.1f} cx {c.cx:.1f} cy {c.cy:.1f} px, "
              f"{c.mount_height_m:.2f} m above the floor, pitched down {c.pitch_deg:.2f}°, roll {c.roll_deg:.2f}°")
    loop = TrackLoop(cfg, choice)
    video = VideoOut(args.out, width=source.width, height=source.height, fps=source.fps) if args.out else None
    jsonl = JsonlOut(args.jsonl) if args.jsonl else None
    annotator = Annotator()
    states: list[tuple[int, Any]] = []
    counts: Counter[str] = Counter()
    bar = _progress(source.frames, not args.no_progress)
    t0 = time.perf_counter()
    try:
        for tracked in loop.run(source):
            counts[tracked.state] += 1
            states.append((tracked.number, tracked.target))
            if video is not None:
                video.write(annotator.draw(tracked.frame.color, tracked.target, tracked.number, source.frames))
            if jsonl is not None:
                jsonl.write(tracked.number, tracked.target)
            bar.set_postfix_str(f"{tracked.state} #{tracked.target.track_id}", refresh=False)
            bar.update(1)
    finally:
        bar.close()
        if video is not None:
            video.close()
        if jsonl is not None:
            jsonl.close()
    wall = time.perf_counter() - t0
    n = len(states)
    dropped = [f"{k} {what}" for k, what in ((source.unpaired, "unpaired images"), (source.bad.total, "bad inputs"))
               if k]
    print(f"{n} frames in {wall:.1f} s ({n / wall if wall > 0 else 0:.1f} fps; perception "
          f"{loop.stage.timing.fps:.1f} frames per CPU second)" + (f"; dropped {', '.join(dropped)}" if dropped else ""))
    print("states: " + ", ".join(f"{k} {counts[k]}" for k in ("waiting", "training", "tracking", "lost") if counts[k]))
    if loop.selected_at is None:
        print(f"nobody was selected ({choice.mode} from frame {choice.at}): see the log for why", file=sys.stderr)
    else:
        print(f"target selected at frame {loop.selected_at}")
    for path, what in ((args.out, "annotated video"), (args.jsonl, "TargetStates")):
        if path:
            print(f"wrote {path} ({what}, {n} frames)")
    if truth is not None:
        for line in judge(truth, states, match_iou=args.match_iou).lines():
            print(line)
    return 0 if loop.selected_at is not None else 1  # nobody followed: the outputs show no target


TRACK = Command(
    name="track",
    help="the offline tracker: heeler's perception over a video, an image folder or a bag, frame by frame",
    add_arguments=_add_arguments,
    run=_run,
    description="Run heeler's perception (detector, tracker, identifier: the workstation's own stage) over every "
                "frame of a video, an image folder (with an optional depth folder) or a heeler bag, at the input's "
                "size and rate, following the person chosen by --select, --track or --nearest. Writes an annotated "
                "video (--out), one TargetState a line (--jsonl), and with --gt (MOT gt.txt or CVML XML) prints the "
                "share of frames the target is named and the share someone else is. docs/track.md has the details.",
)
