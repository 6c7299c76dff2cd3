"""Helpers of the network tests: a probe, a stand-in workstation that drives, PKI and TLS configs.

``python -m tests.network_util commander --config FILE`` is the stand-in for a workstation
whose control stage drives: it announces the ``workstation`` liveliness token and publishes
cmd_vel at a fixed rate until it is stopped (SIGSTOP freezes both, as a frozen workstation).
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Sequence

from common import keys
from common import messages as m
from common.certs import issue_set
from common.config import HeelerConfig, load_config
from common.transport import Wire


class Probe:
    """A test-side Zenoh client watching odometry and status of some robots."""

    def __init__(self, cfg: HeelerConfig, namespaces: Sequence[str] = ("robot1",), *, role: str = "probe") -> None:
        first = Wire.open(cfg, role, namespace=namespaces[0])
        self.wires = {ns: (first if i == 0 else first.sharing(ns)) for i, ns in enumerate(namespaces)}
        self.odom: dict[str, list[tuple[float, float, float]]] = {ns: [] for ns in namespaces}  # (t, x, vx)
        # (the robot's stamp, vx): when the robot itself says it was at that speed, whatever the delivery took
        self.stamped: dict[str, list[tuple[float, float]]] = {ns: [] for ns in namespaces}
        # the robot's wall-clock stamps of the statuses in which its safety layer commanded the base to 0
        self.safety_stops: dict[str, list[float]] = {ns: [] for ns in namespaces}
        self.status: dict[str, dict[str, dict[str, str]]] = {ns: {} for ns in namespaces}
        self.messages: dict[str, dict[str, str]] = {ns: {} for ns in namespaces}
        self._lock = threading.Lock()
        for ns, wire in self.wires.items():
            wire.subscribe(keys.ODOM, lambda msg, info, ns=ns: self._on_odom(ns, msg))
            wire.subscribe(keys.STATUS, lambda msg, info, ns=ns: self._on_status(ns, msg))

    @property
    def wire(self) -> Wire:
        return next(iter(self.wires.values()))

    def _on_odom(self, ns: str, msg: Any) -> None:
        with self._lock:
            self.odom[ns].append((time.monotonic(), msg.pose.pose.position.x, msg.twist.twist.linear.x))
            self.stamped[ns].append((m.stamp_ns(msg.header.stamp) / 1e9, msg.twist.twist.linear.x))

    def _on_status(self, ns: str, msg: Any) -> None:
        with self._lock:
            for st in msg.status:
                values = self.status[ns][st.name] = m.status_values(st)
                self.messages[ns][st.name] = st.message
                if st.name == "robot/safety" and values.get("stop_reason") and float(values.get("vx", "nan")) == 0.0:
                    self.safety_stops[ns].append(m.stamp_ns(msg.header.stamp) / 1e9)

    def latest_odom(self, ns: str = "robot1") -> tuple[float, float, float] | None:
        with self._lock:
            return self.odom[ns][-1] if self.odom[ns] else None

    def odom_since(self, t: float, ns: str = "robot1") -> list[tuple[float, float, float]]:
        with self._lock:
            return [o for o in self.odom[ns] if o[0] >= t]

    def first_stop(self, after_wall_s: float, ns: str = "robot1") -> float | None:
        """The robot's own stamp (wall-clock seconds, time.time()) of its first odometry at vx = 0 stamped after
        ``after_wall_s``, or None: when it stopped, not when the news reached this process."""
        with self._lock:
            return next((t for t, vx in self.stamped[ns] if t >= after_wall_s and vx == 0.0), None)

    def first_safety_stop(self, after_wall_s: float, ns: str = "robot1") -> float | None:
        """The robot's own stamp (time.time() seconds) of its first status after ``after_wall_s`` in which the
        safety layer commands the base to 0 (the robot publishes it the moment a stop begins); None if none yet.
        For a paced simulator, whose odometry carries the world's clock and whose base brakes in world time."""
        with self._lock:
            return next((t for t in self.safety_stops[ns] if t >= after_wall_s), None)

    def value(self, name: str, key: str, default: str | None = None, ns: str = "robot1") -> str | None:
        with self._lock:
            return self.status[ns].get(name, {}).get(key, default)

    def message(self, name: str, ns: str = "robot1") -> str:
        with self._lock:
            return self.messages[ns].get(name, "")

    def close(self) -> None:
        for wire in reversed(list(self.wires.values())):
            wire.close()


class OutputDrain:
    """Reads a child's stdout and stderr continuously (a full pipe would stall it) and keeps the lines."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.lines: list[str] = []
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=self._read, args=(s,), daemon=True)
                         for s in (proc.stdout, proc.stderr) if s is not None]
        for t in self._threads:
            t.start()

    def _read(self, stream: Any) -> None:
        for line in stream:
            with self._lock:
                self.lines.append(line)

    def matching(self, *parts: str) -> list[str]:
        with self._lock:
            return [ln for ln in self.lines if all(p in ln for p in parts)]


def make_pki(folder: Path, names: Sequence[str]) -> Path:
    """A CA and certificates for ``names`` in ``folder`` (localhost, 127.0.0.1)."""
    issue_set(folder, list(names))
    return folder


def tls_toml(pki: Path, identity: str) -> str:
    """The [zenoh.tls] table of a process with certificate ``identity`` from ``pki``."""
    return (f'[zenoh.tls]\nroot_ca = "{pki / "ca.pem"}"\ncertificate = "{pki / f"{identity}.pem"}"\n'
            f'private_key = "{pki / f"{identity}.key"}"\n')


def stop_all(*procs: subprocess.Popen | None) -> None:
    """SIGINT, then wait, then kill: every process a test started."""
    live = [p for p in procs if p is not None and p.poll() is None]
    for p in live:
        try:
            p.send_signal(signal.SIGCONT)
            p.send_signal(signal.SIGINT)
        except ProcessLookupError:
            pass
    for p in live:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def start_commander(*args: str, prefix: Sequence[str] = ()) -> subprocess.Popen:
    """Start the stand-in workstation (``args``: --config/--set/--vx/--rate), optionally under ``prefix``
    (e.g. ``ip netns exec NS``)."""
    from tests.conftest import REPO

    return subprocess.Popen([*prefix, sys.executable, "-m", "tests.network_util", "commander", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _commander(args: argparse.Namespace) -> int:
    cfg = load_config(args.config, overrides=args.overrides)
    wire = Wire.open(cfg, "workstation")
    wire.announce("workstation")
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    period = 1.0 / args.rate
    print("commander up", flush=True)
    while not stop.wait(period):
        wire.publish(keys.CMD_VEL, m.twist(args.vx, 0.0))
    wire.close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.network_util")
    sub = ap.add_subparsers(dest="what", required=True)
    c = sub.add_parser("commander", help="announce a workstation and publish cmd_vel until stopped")
    c.add_argument("--config")
    c.add_argument("--set", dest="overrides", action="append", default=[])
    c.add_argument("--vx", type=float, default=0.3)
    c.add_argument("--rate", type=float, default=20.0)
    args = ap.parse_args(argv)
    return _commander(args)


if __name__ == "__main__":
    sys.exit(main())
