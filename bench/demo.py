"""``heeler demo``: the simulated robot follows its target, end to end, and the run is judged.

By default two processes talk over Zenoh on a free loopback port, as on a real robot: ``heeler sim``
(the robot: simulated camera, LiDAR and base, safety) and ``heeler workstation`` (perception with the
oracle detector, the follow controller), the target auto-selected. The demo itself is one more
client: it reads ``sim/truth``, ``target`` and ``status``, prints live status, and at the end the
run's column of the paper's table; exit code 0 when the run succeeded. ``--lockstep`` runs the same
stages in-process on the simulated clock instead (faster than real time, deterministic): images go to
perception decoded, as in ``heeler bench paper``; ``--encode`` sends them as the wire carries them
(JPEG, compressedDepth) and counts their bytes.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import socket
import subprocess
import sys
import threading
import time
from typing import Any, Sequence

from common.cli import Command

FINISH_GRACE_S = 30.0  # wall seconds past the scenario's duration before the demo gives up waiting
# Two processes: the world starts once the workstation is up and waits while its perception is behind
# (docs/sim.md, paced), so a loaded machine runs the same scenario slower instead of losing the target to it.
WAIT_FOR_WORKSTATION_S = 120.0
PACE_LAG_S = 0.15


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def demo_overrides(args: argparse.Namespace) -> list[str]:
    """The settings every process of the demo shares (on top of --config)."""
    return [f'sim.scenario="{args.scenario}"', 'detector.kind="oracle"', 'perception.auto_select="nearest"',
            f"identifier.two_features={'true' if args.features == 2 else 'false'}",
            f'placement.perception="{args.placement}"', f'placement.control="{args.placement}"',
            *([f"sim.seed={args.seed}"] if args.seed is not None else []), *args.overrides]


class Watcher:
    """The demo's own client: truth, verdicts and status into an evaluator; live status lines."""

    def __init__(self, cfg: Any, evaluator: Any) -> None:
        from common import keys
        from common.transport import Wire

        self.ev = evaluator
        self.lock = threading.RLock()
        self.status: dict[str, dict[str, str]] = {}
        self.messages: dict[str, str] = {}
        self.truth: Any = None
        self.target: Any = None
        self.targets = 0
        self.wire = Wire.open(cfg, "demo")
        self.wire.announce("viewer")
        self.wire.subscribe(keys.SIM_TRUTH, self._on_truth)
        self.wire.subscribe(keys.TARGET, self._on_target)
        self.wire.subscribe(keys.DETECTIONS, self._on_detections)
        self.wire.subscribe(keys.STATUS, self._on_status)

    def _on_truth(self, msg: Any, info: Any) -> None:
        with self.lock:
            self.truth = msg
            self.ev.on_truth(msg)

    def _on_target(self, msg: Any, info: Any) -> None:
        with self.lock:
            self.target = msg
            self.targets += 1
            self.ev.on_target(msg)

    def _on_detections(self, msg: Any, info: Any) -> None:
        with self.lock:
            self.ev.on_detections(msg)

    def _on_status(self, msg: Any, info: Any) -> None:
        from common import messages as m

        with self.lock:
            for st in msg.status:
                self.status[st.name] = m.status_values(st)
                self.messages[st.name] = st.message

    def situation(self) -> str:
        """The controller's state and, when something limits the robot, the safety layer's reason."""
        with self.lock:
            control = self.status.get("control", {}).get("state", "?")
            safety = self.messages.get("robot/safety", "")
        return f"control {control}" + (f"; safety: {safety}" if safety and safety != "clear" else "")

    def value(self, name: str, key: str, default: float = math.nan) -> float:
        with self.lock:
            try:
                return float(self.status.get(name, {}).get(key, default))
            except ValueError:
                return default

    def close(self) -> None:
        self.wire.close()


def status_line(sim_s: float, target: Any, rate: str, truth: Any) -> str:
    """One line of live status: time, frame, state, target distance and angle, a rate, robot position."""
    from workstation_side.perception.messages import state_name

    if target is None:
        return f"[{sim_s:6.1f} s] waiting for perception"
    d = float(target.distance_m)
    robot = f"robot ({truth.robot_x:5.2f}, {truth.robot_y:5.2f})" if truth is not None else ""
    return (f"[{sim_s:6.1f} s] frame {target.frame:5d}  {state_name(target):9s} track {target.track_id:3d}  "
            f"{(f'{d:4.2f} m' if math.isfinite(d) else '  -   '):7s} {math.degrees(target.angle_rad):+4.0f}°  "
            f"{rate}  {robot}")


def _stop(procs: Sequence[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def run_two_processes(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """The sim and the workstation as processes over Zenoh; returns (row, network figures)."""
    from bench.evaluation import RunEvaluator
    from common.config import load_config
    from robot_side.sim.pacing import BEHIND_RATE
    from robot_side.sim.scenario import load_scenario

    port = _free_port()
    ep = json.dumps([f"tcp/127.0.0.1:{port}"])
    sets = [f"sim.wait_for_workstation_s={WAIT_FOR_WORKSTATION_S}", f"sim.pace_lag_s={PACE_LAG_S}",
            *demo_overrides(args), f"zenoh.robot.listen={ep}", f"zenoh.workstation.connect={ep}"]
    cfg = load_config(args.config, overrides=sets)
    scenario = load_scenario(cfg.sim.scenario, seed=cfg.sim.seed if cfg.sim.seed >= 0 else None)
    base = [sys.executable, "-m", "common.cli", *(["-q"] if not args.verbose else [])]
    conf = (["--config", args.config] if args.config else []) + [a for s in sets for a in ("--set", s)]
    # The workstation first: as a client it waits for the robot, so perception is up when the world starts.
    ui = ["--ui", args.ui] if args.ui else []
    procs = [subprocess.Popen([*base, "workstation", *conf, *ui])]
    if args.ui:
        print(f"the page: http://{args.ui}/ (click a person to select them; the demo auto-selects at start)", flush=True)
    watcher = None
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # so the processes are stopped on the way out
    try:
        procs.append(subprocess.Popen([*base, "sim", *conf]))
        watcher = Watcher(cfg, RunEvaluator(cfg.oracle, camera_fps=cfg.camera.fps, image_width=cfg.camera.width))
        # A hang guard only: the run ends when the world's time does (a paced world may run slower than real time)
        deadline = time.monotonic() + WAIT_FOR_WORKSTATION_S + scenario.spec.duration_s / BEHIND_RATE + FINISH_GRACE_S
        last_print, frames0, t0 = 0.0, 0, time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(0.1)
            if any(p.poll() is not None for p in procs):
                raise RuntimeError("a demo process ended early (exit codes "
                                   f"{[p.poll() for p in procs]}); run with -v to see its log")
            with watcher.lock:
                truth, target, n, finished = watcher.truth, watcher.target, watcher.targets, watcher.ev.finished
            if finished or (truth is not None and truth.sim_time_s >= scenario.spec.duration_s):
                break
            now = time.monotonic()
            if now - last_print >= 1.0 and truth is not None:
                fps = (n - frames0) / (now - t0) if now > t0 else 0.0
                print(status_line(truth.sim_time_s, target, f"{fps:5.1f} fps", truth), watcher.situation(), flush=True)
                last_print, frames0, t0 = now, n, now
        time.sleep(1.2)  # one more status period: the final byte counts
        role = "workstation"
        with watcher.lock:
            st = dict(watcher.status.get(f"{role}/streams", {}))
            ev = watcher.ev
            row = ev.row(scenario=scenario.name, features=args.features, seed=scenario.seed,
                         fps=watcher.value("perception", "fps_cpu"))
        first = ev.first_truth.sim_time_s if ev.first_truth is not None else 0.0
        last = ev.last_truth.sim_time_s if ev.last_truth is not None else 0.0
        net = {"placement": args.placement, "bytes_received": int(float(st.get("bytes_received", "0"))),
               "by_key": {k[6:]: int(float(v)) for k, v in st.items() if k.startswith("bytes:")},
               "sim_s": last - first}
        return row, net
    finally:
        _stop(list(reversed(procs)))
        if watcher is not None:
            watcher.close()


def run_lockstep(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """The same stages in one process on the simulated clock, with live status every simulated second."""
    from bench.follow import follow_config, lockstep_follow

    cfg = follow_config(args.config, scenario=args.scenario, seed=args.seed, features=args.features,
                        placement=args.placement, overrides=args.overrides)
    latest: list[Any] = [None]
    t0 = time.perf_counter()

    def on_frame(f: Any) -> None:
        if f.frame % int(cfg.camera.fps) == 0:
            factor = f.time_s / max(time.perf_counter() - t0, 1e-9)
            print(status_line(f.time_s, latest[0], f"{factor:4.1f}x real time", f.truth), flush=True)

    run = lockstep_follow(cfg, encode=args.encode, on_frame=on_frame,
                          on_target=lambda msg: latest.__setitem__(0, msg))
    net = {"placement": args.placement, "bytes_received": sum(n for (d, _), n in run.runner.link.bytes.items()
                                                               if d == "robot→workstation"),
           "by_key": run.bytes_by_topic(), "sim_s": run.result.sim_s,
           "note": "" if args.encode else "in one process the hosts hand over images and messages as they are "
                                          "(--encode sends and counts what the wire would carry)"}
    return run.row, net


def _print_network(net: dict[str, Any]) -> None:
    if net.get("note"):
        print(f"\nnetwork ({net['placement']} placement): not measured — {net['note']}")
        return
    total, secs = net["bytes_received"], max(net.get("sim_s", 0.0), 1e-9)
    print(f"\nnetwork ({net['placement']} placement): the workstation received {total / 1e6:.2f} MB "
          f"in {secs:.0f} s ({total / secs / 1e3:.1f} kB/s)")
    for key, n in sorted(net["by_key"].items(), key=lambda kv: -kv[1]):
        print(f"  {key:48s} {n / 1e6:9.3f} MB")


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="corridor_blue", help="scenario (default corridor_blue)")
    parser.add_argument("--features", type=int, choices=(2, 4), default=4, help="identifier features (default 4)")
    parser.add_argument("--seed", type=int, help="seed of the run (default: the scenario's)")
    parser.add_argument("--lockstep", action="store_true",
                        help="run in one process on the simulated clock (faster than real time) instead of two over Zenoh")
    parser.add_argument("--encode", action="store_true",
                        help="with --lockstep: images cross between the hosts as JPEG/compressedDepth, bytes counted "
                             "(slower; default: passed decoded, as in `heeler bench paper`)")
    parser.add_argument("--placement", choices=("workstation", "robot"),
                        help="where perception and control run (robot: the robot starts them as its companion; "
                             "default: as --config says, else workstation)")
    parser.add_argument("--config", metavar="FILE", help="base TOML configuration (e.g. configs/perception-on-robot.toml)")
    parser.add_argument("--ui", metavar="HOST:PORT", nargs="?", const="127.0.0.1:8080",
                        help="serve the browser page from the workstation process (default 127.0.0.1:8080; docs/ui.md)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                        help="override one setting (repeatable)")


def _run(args: argparse.Namespace) -> int:
    from bench.paper import group_table

    if args.placement is None:
        from common.config import load_config

        args.placement = load_config(args.config, overrides=args.overrides).placement.perception
    if args.ui and args.lockstep:
        from common.errors import ConfigError

        raise ConfigError("--ui", args.ui, "the page needs the two-process demo (no --lockstep)")
    if args.encode and not args.lockstep:
        from common.errors import ConfigError

        raise ConfigError("--encode", "", "only with --lockstep (two processes always send what the wire carries)")
    mode = ("lockstep" + (", images encoded" if args.encode else "")) if args.lockstep else "two processes over Zenoh"
    print(f"heeler demo: {args.scenario}, {args.features} features, perception and control on the {args.placement}, "
          f"{mode}", flush=True)
    row, net = run_lockstep(args) if args.lockstep else run_two_processes(args)
    print()
    print(group_table(f"{row.scenario}/{row.features}", [row]))
    _print_network(net)
    print(f"\nresult: {'SUCCESS' if row.success else 'FAILED'} ({row.reason}); tracking rate {row.rate:.3f}, "
          f"{row.N} frames", flush=True)
    return 0 if row.success else 1


DEMO = Command(
    name="demo",
    help="the simulated robot follows its target end to end (two processes over Zenoh); prints the run's table row",
    add_arguments=_add_arguments,
    run=_run,
    description="Run the simulated robot and the workstation as two processes over Zenoh on loopback, the target "
                "auto-selected, with live status; at the end print the run's column of the paper's table. "
                "Exit code 0 when the robot arrived following the true target.",
)
