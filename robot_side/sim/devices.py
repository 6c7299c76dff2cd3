"""The simulator as the robot's devices: camera source, base and LiDAR over one SimWorld.

The sim base is the world's clock: ``update(dt)`` (called by the base loop at its rate)
advances the world, the camera source renders it when the streamer asks for a frame, and
the LiDAR thread scans it at its own rate. So ``heeler robot`` runs the simulator with
its loops unchanged, and a camera or LiDAR that is slow only drops frames or scans, it
never slows the world. Each rendered frame's SimTruth goes to ``world.on_truth`` (the robot
process publishes it on ``sim/truth``) with the render stamp, and the source hands the same
stamp to the streamer, so truth and images of a frame carry one ``header.stamp``.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable, Iterator

from common import messages as m
from common.config import HeelerConfig
from common.errors import ConfigError
from common.status import OK, WARN
from robot_side.base import OdomState
from robot_side.camera.sources import Frame, make_source
from robot_side.devices import Devices, make_lidar
from robot_side.sim.pacing import QUIET_S, ConsumerPace, WorldClock
from robot_side.sim.world import SimWorld

log = logging.getLogger(__name__)


class SimBase:
    """The Base protocol on the simulated robot; ``update`` moves world time (``time_scale`` world seconds per
    second, slowed further by ``pace`` while the workstation is behind)."""

    def __init__(self, world: SimWorld, *, time_scale: float = 1.0, pace: ConsumerPace | None = None) -> None:
        self.world, self.time_scale, self.pace = world, time_scale, pace

    def drive(self, vx: float, wz: float) -> None:
        self.world.robot.drive(vx, wz)

    def stop(self) -> None:
        self.world.robot.stop()

    def update(self, dt: float) -> OdomState:
        self.world.advance(dt * self.time_scale * (1.0 if self.pace is None else self.pace.rate()))
        return self.world.robot.odom()

    def close(self) -> None:
        self.stop()


class SimCameraSource:
    """A FrameSource that renders the world at its current time.

    ``period_s`` (a paced world): one frame per ``period_s`` of world time, however slowly it runs, so a
    world slowed down for a loaded workstation is not rendered more often than it moves (``tolerance_s``:
    half a base tick, the steps world time moves in)."""

    def __init__(self, world: SimWorld, *, clock_ns: Callable[[], int] = m.now_ns, period_s: float | None = None,
                 tolerance_s: float = 0.0) -> None:
        self.world, self._clock = world, clock_ns
        self.period_s, self.tolerance_s = period_s, tolerance_s
        self._next_s: float | None = None

    def _wait_for_world_time(self) -> None:
        """Until the world is a frame period on from the last frame (the ideal schedule, without bursts)."""
        if self.period_s is None:
            return
        now = self.world.time_s
        if self._next_s is None or now - self._next_s > self.period_s:
            self._next_s = now  # the first frame, or a frame late by more than a period: from now on
        while self.world.time_s < self._next_s - self.tolerance_s:
            time.sleep(0.002)
        self._next_s += self.period_s

    def frames(self) -> Iterator[Frame]:
        while True:
            self._wait_for_world_time()
            stamp = self._clock()
            f = self.world.render(stamp)
            if self.world.on_truth is not None:
                self.world.on_truth(f.truth)
            yield f.color, f.depth_mm, stamp


class SimLidar:
    """The Lidar protocol: a thread that scans the world ``rate_hz`` times a second."""

    def __init__(self, world: SimWorld, *, rate_hz: float = 10.0, clock_ns: Callable[[], int] = m.now_ns) -> None:
        self.world, self.period = world, 1.0 / rate_hz
        self._clock = clock_ns  # stamps (the rate is the wall clock's: the safety layer wants fresh scans)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.scans = 0
        self.error: Exception | None = None

    def start(self, on_scan: Callable[[Any], None]) -> None:
        self._thread = threading.Thread(target=self._run, args=(on_scan,), name="sim-lidar", daemon=True)
        self._thread.start()

    def _run(self, on_scan: Callable[[Any], None]) -> None:
        try:
            while not self._stop.wait(self.period):
                on_scan(self.world.scan(self._clock()))
                self.scans += 1
        except Exception as exc:  # report and stop scanning; the robot keeps running
            self.error = exc
            log.error("sim lidar stopped: %s", exc)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def status(self) -> Any:
        return m.diagnostic_status("robot/lidar", WARN if self.error else OK,
                                   f"sim: {self.error}" if self.error else "sim: scanning", {"scans": self.scans})


def sim_devices(cfg: HeelerConfig, *, config_path: str = "config") -> Devices:
    """The simulated robot's devices over one world (the camera or LiDAR may be real ones instead); paced
    (``sim.pace_lag_s`` > 0), they stamp with the world's clock and the world waits for the workstation."""
    world = sim_world(cfg, config_path=config_path)
    clock: Callable[[], int] = m.now_ns
    pace = None
    if cfg.sim.pace_lag_s > 0:
        clock = WorldClock(lambda: world.time_s)
        pace = ConsumerPace(cfg.sim.pace_lag_s, clock, first_verdict_s=max(QUIET_S, cfg.sim.wait_for_workstation_s))
    source = (SimCameraSource(world, clock_ns=clock, period_s=1.0 / cfg.camera.fps if pace else None,
                              tolerance_s=0.5 * cfg.sim.time_scale / cfg.base.rate_hz)
              if cfg.camera_source.kind == "sim" else make_source(cfg, config_path=config_path))
    lidar = (SimLidar(world, rate_hz=cfg.sim.lidar_rate_hz, clock_ns=clock) if cfg.lidar.kind == "sim"
             else make_lidar(cfg))
    return Devices(source=source, base=SimBase(world, time_scale=cfg.sim.time_scale, pace=pace), lidar=lidar,
                   sim=world, clock_ns=clock, pace=pace)


def sim_world(cfg: HeelerConfig, *, config_path: str = "config") -> SimWorld:
    """The world of ``[sim]``. Simulated devices need the sim base: its updates are the world's clock."""
    if cfg.base.kind != "sim":
        raise ConfigError(config_path, "base.kind",
                          f'= "{cfg.base.kind}": a simulated camera or LiDAR needs base.kind = "sim" '
                          "(the sim base advances the simulated world)")
    return SimWorld.from_config(cfg)
