"""The companion process: the stages ``[placement]`` puts on the robot, run next to the robot process.

``robot_side`` never imports ``workstation_side``, so when perception or control is placed on the
robot, the robot process starts ``python -m workstation_side --stages ...`` with the same
configuration, connected to the robot's own session over loopback, and supervises it: restarted
when it dies (after a pause that grows with repeated failures), stopped with the robot. Images
then travel over loopback on the robot host; only what the workstation asks for (target,
detections, status, odometry) crosses the network.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import threading
import time
from typing import Sequence

from common.config import HeelerConfig

log = logging.getLogger(__name__)

RESTART_S = (1.0, 2.0, 5.0, 10.0)  # pauses before restarting a companion that died, one per failure in a row
STEADY_S = 30.0                     # a companion that ran this long had not been failing


def loopback_endpoints(cfg: HeelerConfig) -> list[str]:
    """Where a process on the robot host reaches the robot's session: its listen endpoints on 127.0.0.1
    (a robot that is a client of a router: that router)."""
    out = []
    for ep in cfg.zenoh.robot.listen:
        proto, _, rest = ep.partition("/")
        host, _, port = rest.rpartition(":")
        out.append(f"{proto}/127.0.0.1:{port}" if host in ("0.0.0.0", "[::]", "") else ep)
    return out or list(cfg.zenoh.robot.connect)


def companion_command(cfg: HeelerConfig, stages: Sequence[str], *, config_path: str | None,
                      overrides: Sequence[str] = (), quiet: bool | None = None) -> list[str]:
    """The command line of the companion: the same configuration, a client of the robot's session;
    ``quiet`` (default: when this process logs warnings only) passes -q on."""
    if quiet is None:
        quiet = logging.getLogger().getEffectiveLevel() >= logging.WARNING
    cmd = [sys.executable, "-m", "workstation_side", *(["-q"] if quiet else []), "--stages", ",".join(stages)]
    if config_path:
        cmd += ["--config", config_path]
    for o in overrides:
        cmd += ["--set", o]
    cmd += ["--set", 'zenoh.workstation.mode="client"',
            "--set", f"zenoh.workstation.connect={json.dumps(loopback_endpoints(cfg))}"]
    return cmd


class Companion:
    """Starts the companion process and keeps it running until :meth:`stop`."""

    def __init__(self, command: list[str]) -> None:
        self.command = command
        self.restarts = 0
        self.proc: subprocess.Popen | None = None
        self._lock = threading.Lock()  # no new process once stop() began
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._supervise, name="companion", daemon=True)

    def start(self) -> "Companion":
        log.info("starting the companion: %s", " ".join(self.command[1:]))
        self._thread.start()
        return self

    def _supervise(self) -> None:
        failures = 0
        while True:
            with self._lock:
                if self._stop.is_set():
                    return
                self.proc = subprocess.Popen(self.command)
            t0 = time.monotonic()
            code = self.proc.wait()
            if self._stop.is_set():
                return
            failures = 0 if time.monotonic() - t0 >= STEADY_S else failures + 1
            pause = RESTART_S[min(failures, len(RESTART_S)) - 1] if failures else RESTART_S[0]
            log.error("companion exited with %s; restarting in %.0f s", code, pause)
            self.restarts += 1
            if self._stop.wait(pause):
                return

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout_s: float = 5.0) -> None:
        with self._lock:
            self._stop.set()
            proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if self._thread.is_alive():
            self._thread.join(timeout=timeout_s)
