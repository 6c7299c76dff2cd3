"""Simulator speed: ms per rendered 640x480 frame (color + depth + ids, and each alone), ms per LiDAR scan, lockstep.

    python bench/sim.py [--frames 200] [--threads 1] [--ref DIR] [--rounds 2] [--parts]

Rendering is measured with the robot trailing the target by 2 m through corridor_blue (the
benchmark's frames: up to seven people, the lab, the corridor, the glass). Each pose is rendered
``--repeat`` times and the fastest counts, in CPU time of the rendering thread: on a machine shared
with other jobs that is the least disturbed figure. ``--ref DIR`` times another checkout's renderer
(e.g. ``git worktree add /tmp/main main``) on the same poses, alternating with this one ``--rounds``
times, and prints the ratio. The lockstep factor runs the oracle detector as a stage. ``--parts`` splits a full
render into its parts (CPU ms of the rendering thread per frame, each pose rendered once, so the background
is cast for every pose as in a moving robot's lockstep run).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def render_cpu_ms(frames: int, repeat: int, overrides: list[str], outputs: dict[str, bool] | None = None) -> list[float]:
    """Fastest-of-``repeat`` CPU ms per pose of ``frames`` poses along the target's walk (this process's code)."""
    from common.config import load_config
    from robot_side.sim.rig import TrailRig
    from robot_side.sim.world import SimWorld

    cfg = load_config(None, overrides=overrides)
    world = SimWorld.from_config(cfg)
    rig = TrailRig(world, distance_m=2.0)
    step = world.walks[world.scenario.target_index].end_s / frames
    out = []
    for i in range(frames):
        world.advance(step)
        rig.place()
        best = float("inf")
        for _ in range(repeat):
            t = time.thread_time()
            if outputs is None:
                world.render(0)
            else:
                world.renderer.render(world.pose(), world.looks, world.states(), i, **outputs)
            best = min(best, time.thread_time() - t)
        out.append(1000.0 * best)
    return out


# The renderer's parts: (label, module, object path, attribute); each is timed where it is called.
PARTS = (("background (walls, floor, ceiling)", "robot_side.sim.render", "Renderer", "_background_of"),
         ("bodies", "robot_side.sim.render", None, "bodies_of"),
         ("people: projection", "robot_side.sim.people_layer", "PeopleLayer", "_project"),
         ("people: fill", "robot_side.sim.people_layer", "PeopleLayer", "_fill"),
         ("people: shading pass", "robot_side.sim.people_layer", "PeopleLayer", "_shade"),
         ("people: visible boxes", "robot_side.sim.people_layer", None, "_measure"),
         ("depth sensor", "robot_side.sim.depth_sensor", "StructuredLight", "measure"),
         ("camera noise and blur", "robot_side.sim.render", "Renderer", "_camera"))


def render_parts_ms(frames: int) -> tuple[float, list[tuple[str, float]]]:
    """CPU ms per full render and per part (the rest last), one render per pose along the target's walk."""
    import importlib

    from common.config import load_config
    from robot_side.sim.rig import TrailRig
    from robot_side.sim.world import SimWorld

    spent: dict[str, float] = {label: 0.0 for label, *_ in PARTS}
    undo = []
    for label, module, owner, name in PARTS:
        holder = importlib.import_module(module)
        holder = getattr(holder, owner) if owner else holder
        inner = getattr(holder, name)

        def timed(*a: object, _inner=inner, _label=label, **k: object) -> object:
            t = time.thread_time()
            try:
                return _inner(*a, **k)
            finally:
                spent[_label] += time.thread_time() - t

        setattr(holder, name, timed)
        undo.append((holder, name, inner))
    try:
        world = SimWorld.from_config(load_config(None))
        rig = TrailRig(world, distance_m=2.0)
        step = world.walks[world.scenario.target_index].end_s / frames
        world.render(0)  # compiled passes loaded before timing
        for k in spent:
            spent[k] = 0.0
        total = 0.0
        for _ in range(frames):
            world.advance(step)
            rig.place()
            t = time.thread_time()
            world.render(0)
            total += time.thread_time() - t
    finally:
        for holder, name, inner in undo:
            setattr(holder, name, inner)
    parts = [(label, 1000.0 * s / frames) for label, s in spent.items()]
    return 1000.0 * total / frames, parts + [("the rest", 1000.0 * total / frames - sum(ms for _, ms in parts))]


def scan_ms(cfg, scans: int) -> list[float]:
    from robot_side.sim.world import SimWorld

    world = SimWorld.from_config(cfg)
    world.advance(20.0)
    out = []
    for _ in range(scans):
        t = time.thread_time()
        world.scan(0)
        out.append(1000 * (time.thread_time() - t))
    return out


def _summary(ms: list[float]) -> str:
    p95 = sorted(ms)[int(0.95 * (len(ms) - 1))]
    return f"median {statistics.median(ms):6.2f} ms  mean {statistics.mean(ms):6.2f} ms  p95 {p95:6.2f} ms"


def _in_checkout(repo: Path, frames: int, repeat: int) -> list[float]:
    """The render timing run by a child process whose imports come from ``repo``."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(repo), "--frames", str(frames),
           "--repeat", str(repeat)]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3, help="renders per pose; the fastest counts")
    ap.add_argument("--threads", type=int, default=1, help="OpenCV threads (1 = the one-core figure)")
    ap.add_argument("--ref", type=Path, help="another checkout whose renderer to time beside this one")
    ap.add_argument("--rounds", type=int, default=2, help="with --ref: alternating rounds of both")
    ap.add_argument("--parts", action="store_true", help="split a full render into its parts (CPU ms per frame)")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    import cv2

    cv2.setNumThreads(args.threads)
    if args.child:
        sys.path.insert(0, str(args.child))
        print(json.dumps(render_cpu_ms(args.frames, args.repeat, [])))
        return
    sys.path.insert(0, str(REPO))
    if args.parts:
        total, parts = render_parts_ms(args.frames)
        print(f"render color + depth + ids, corridor_blue, robot 2 m behind, one render per pose, {args.frames} poses: "
              f"{total:.2f} CPU ms per frame")
        for label, ms in parts:
            print(f"  {label:36s} {ms:6.2f} ms  {100 * ms / total:5.1f} %")
        return
    if args.ref:
        mine, ref = [], []
        for _ in range(args.rounds):
            ref += _in_checkout(args.ref, args.frames, args.repeat)
            mine += _in_checkout(REPO, args.frames, args.repeat)
        print(f"render, color + depth + ids, corridor_blue, robot 2 m behind, fastest of {args.repeat} per pose, "
              f"{args.rounds} alternating rounds:")
        print(f"  {str(args.ref):30s} {_summary(ref)}")
        print(f"  {str(REPO):30s} {_summary(mine)}")
        print(f"  this / ref: {statistics.median(mine) / statistics.median(ref):.2f} (medians), "
              f"{statistics.mean(mine) / statistics.mean(ref):.2f} (means)")
        return
    from bench.lockstep import LockstepRunner
    from common import keys
    from common.config import load_config
    from workstation_side.detection.oracle import OracleDetector

    class OracleStage:
        name, inputs, outputs = "oracle", (keys.SIM_TRUTH,), ()

        def __init__(self, cfg) -> None:
            self.oracle, self.boxes = OracleDetector(cfg.oracle), 0

        def handle(self, topic, msg, now_ns):
            self.boxes += len(self.oracle.detect(msg))
            return ()

    cfg = load_config(None)
    print(f"heeler sim benchmark: corridor_blue, {cfg.camera.width}x{cfg.camera.height}, OpenCV threads {args.threads}, "
          f"CPU ms of the rendering thread, fastest of {args.repeat} per pose")
    rows = [("render color + depth + ids", render_cpu_ms(args.frames, args.repeat, [])),
            ("  ids and truth only", render_cpu_ms(args.frames, args.repeat, [], {"color": False, "depth": False})),
            ("  color + ids", render_cpu_ms(args.frames, args.repeat, [], {"depth": False})),
            ("  depth + ids", render_cpu_ms(args.frames, args.repeat, [], {"color": False})),
            ("render, noise off", render_cpu_ms(args.frames, args.repeat, ["sim.noise=false"])),
            ("render, full-res background", render_cpu_ms(args.frames // 2, args.repeat, ["sim.background_scale=1"])),
            (f"LiDAR scan ({cfg.sim.lidar_samples} beams)", scan_ms(cfg, args.frames))]
    base = statistics.median(rows[0][1])
    for name, ms in rows:
        print(f"  {name:32s} {_summary(ms)}  ({statistics.median(ms) / base:4.2f}x full render)")
    stage = OracleStage(cfg)
    runner = LockstepRunner(cfg, [stage])
    res = runner.run(seconds=20.0)
    print(f"  lockstep (sim + oracle stage)    {res.frames} frames, {res.scans} scans, {res.sim_s:.1f} s simulated "
          f"in {res.wall_s:.2f} s wall: real-time factor {res.realtime_factor:.2f}x "
          f"({1000 * res.wall_s / res.frames:.2f} ms per frame, all events)")


if __name__ == "__main__":
    main()
