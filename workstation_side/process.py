"""The workstation process: receive, decode and pair the robot's streams, run placed stages."""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any, Sequence

import cv2

from common import keys
from common import messages as m
from common.config import HeelerConfig
from common.frames import FRAME, CameraFrame, FramePairer
from common.recording.lockstep import ImageAcker, StampClock
from common.stage import Bus
from common.status import OK, WARN, StatusReporter
from common.transport import Wire
from workstation_side.monitor import FollowMonitor
from workstation_side.placement import build_stages
from workstation_side.stream_stats import StreamStats

log = logging.getLogger(__name__)


class FrameSaver:
    """Stage: writes every decoded frame as PNGs named by stamp (debugging, tests)."""

    name = "frame_saver"
    inputs = (FRAME,)
    outputs = ()

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self.saved = 0

    def handle(self, topic: Any, frame: CameraFrame, now_ns: int) -> tuple:
        cv2.imwrite(str(self.folder / f"{frame.stamp_ns}_color.png"), frame.color)
        if frame.depth is not None:
            cv2.imwrite(str(self.folder / f"{frame.stamp_ns}_depth.png"), frame.depth)
        self.saved += 1
        return ()


class FrameCounter:
    """Stage: counts decoded frames (and keeps the latest) for status."""

    name = "frame_counter"
    inputs = (FRAME,)
    outputs = ()

    def __init__(self) -> None:
        self.frames = 0
        self.with_depth = 0
        self.latest: CameraFrame | None = None

    def handle(self, topic: Any, frame: CameraFrame, now_ns: int) -> tuple:
        self.frames += 1
        self.with_depth += frame.depth is not None
        self.latest = frame
        return ()


class RobotPipeline:
    """What the workstation runs for one robot: its streams, pairing, the placed stages, its status.

    ``stages`` names the placeable stages to run here (default: those ``[placement]`` puts on the
    workstation). Camera frames are received and paired only where perception runs (or frames are
    saved, or replayed in lockstep): with perception on the robot no image crosses the network.
    ``lockstep``: for `heeler replay --lockstep`, every message in order, each frame acked.
    """

    def __init__(self, cfg: HeelerConfig, wire: Wire, *, save_frames: Path | None = None,
                 stages: Sequence[str] | None = None, role: str = "workstation", lockstep: bool = False) -> None:
        self.cfg = cfg
        self.wire = wire
        self.namespace = wire.namespace
        self.role = role
        self.stage_names = list(cfg.placement.on("workstation") if stages is None else stages)
        self.stats = StreamStats(window_s=cfg.streams.report_period_s)
        # Lockstep replay: the clock is the recorded stamps, so time-dependent stages replay identically.
        self.lockstep = lockstep
        self.clock = StampClock() if lockstep else None
        self.bus = Bus(self.wire, clock_ns=self.clock, observer=self._observe)
        self.pairer: FramePairer | None = None
        self.counter = FrameCounter()
        if "perception" in self.stage_names or save_frames is not None or lockstep:
            self.pairer = self.bus.add(FramePairer(tolerance_s=cfg.streams.pair_tolerance_s,
                                                   window=cfg.streams.pair_window,
                                                   shape=(cfg.camera.height, cfg.camera.width)))
            self.bus.add(self.counter)
        if save_frames is not None:
            self.bus.add(FrameSaver(save_frames))
        self.stages = {s.name: self.bus.add(s) for s in build_stages(cfg, self.stage_names)}
        self.monitor = self.bus.add(FollowMonitor(status_name=f"{role}/follow"))
        self.status = StatusReporter(self.wire, period_s=cfg.status.period_s)
        self.status.add(self._streams_status)
        self.status.add(self.monitor.status)
        for stage in self.stages.values():
            self.status.add(stage.status)
        self._robot_alive: dict[str, bool] = {}

    def _observe(self, topic: Any, msg: Any, info: Any) -> None:
        if self.clock is not None:
            self.clock.observe(topic, msg, info)
        self.stats.observe(topic, msg, info)

    def _on_robot(self, key: str, alive: bool) -> None:
        self._robot_alive[key] = alive
        log.info("robot process %s %s", key, "appeared" if alive else "went away")

    @property
    def robot_alive(self) -> bool:
        return any(self._robot_alive.values())

    def _streams_status(self) -> Any:
        received = self.wire.bytes_received()
        values: dict[str, Any] = {"frames": self.counter.frames, "frames_with_depth": self.counter.with_depth,
                                  "pairs_dropped_unpaired": self.pairer.unpaired_dropped if self.pairer else 0,
                                  "robot_alive": self.robot_alive, "stages": ",".join(self.stage_names),
                                  "bytes_received": sum(received.values())}
        values.update({f"bytes:{keys.split_key(self.namespace, k) if k.startswith(self.namespace + '/') else k}": n
                       for k, n in received.items()})
        for r in self.stats.reports():
            name = keys.split_key(self.wire.namespace, r.key) if r.key.startswith(self.wire.namespace + "/") else r.key
            values.update({f"{name}/fps": r.fps, f"{name}/bytes_per_s": r.bytes_per_s,
                           f"{name}/latency_p50_ms": r.latency_p50_ms, f"{name}/latency_p99_ms": r.latency_p99_ms,
                           f"{name}/skipped": r.skipped})
        bad = self.wire.bad_input.counts
        values.update({f"bad:{k}": v for k, v in bad.items()})
        level = WARN if bad or not self.robot_alive else OK
        return m.diagnostic_status(f"{self.role}/streams", level,
                                   f"{self.counter.frames} frames, {sum(bad.values())} bad input(s)", values)

    def start(self) -> None:
        self.wire.announce(self.role)
        self.wire.watch_alive("robot", self._on_robot)
        if self.lockstep:  # last, so it acks after every stage; its publisher declared before the first frame
            self.bus.add(ImageAcker())
            self.wire.publisher(keys.REPLAY_ACK)
        self.bus.connect(ordered=self.lockstep)
        self.status.start()

    def stop(self) -> None:
        self.status.stop()
        self.wire.close()


class WorkstationProcess:
    """Serves one robot, or several on one Zenoh session (``[robot] namespaces``): one pipeline each."""

    def __init__(self, cfg: HeelerConfig, *, save_frames: Path | None = None, stages: Sequence[str] | None = None,
                 role: str = "workstation", lockstep: bool = False) -> None:
        """``stages``: run these placeable stages (default: those placed on the workstation); ``role``: the
        liveliness role ("companion" for the stages placed on the robot, which the link guard ignores);
        ``lockstep``: see :class:`RobotPipeline`."""
        self.cfg = cfg
        served = cfg.robot.served
        first = Wire.open(cfg, "workstation", namespace=served[0])
        wires = [first] + [first.sharing(ns) for ns in served[1:]]
        # With several robots each pipeline saves into its own subfolder, named by namespace.
        self.pipelines = [RobotPipeline(cfg, w, save_frames=None if save_frames is None else
                                        (save_frames if len(served) == 1 else save_frames / w.namespace),
                                        stages=stages, role=role, lockstep=lockstep)
                          for w in wires]
        self._stop = threading.Event()
        self._reporter = threading.Thread(target=self._log_loop, name="report", daemon=True)

    # The single-robot view (the first pipeline), as before multi-robot support.
    @property
    def wire(self) -> Wire:
        return self.pipelines[0].wire

    @property
    def bus(self) -> Bus:
        return self.pipelines[0].bus

    @property
    def counter(self) -> FrameCounter:
        return self.pipelines[0].counter

    @property
    def pairer(self) -> FramePairer | None:
        return self.pipelines[0].pairer

    @property
    def stats(self) -> StreamStats:
        return self.pipelines[0].stats

    def pipeline(self, namespace: str) -> RobotPipeline:
        """The pipeline of one robot; KeyError if this process does not serve it."""
        for p in self.pipelines:
            if p.namespace == namespace:
                return p
        raise KeyError(namespace)

    def _log_loop(self) -> None:
        period = self.cfg.streams.report_period_s
        while not self._stop.wait(period):
            for p in self.pipelines:
                for r in p.stats.reports():
                    log.info("%s: %.1f fps, %.2f MB/s, latency p50 %.1f ms p99 %.1f ms, skipped %d",
                             r.key, r.fps, r.bytes_per_s / 1e6, r.latency_p50_ms, r.latency_p99_ms, r.skipped)
                log.info("%s: %s", p.namespace, p.monitor.line())
                if p.wire.bad_input.total:
                    log.info("bad input so far (%s): %s", p.namespace, p.wire.bad_input.counts)

    def start(self) -> "WorkstationProcess":
        for p in self.pipelines:
            p.start()
        self._reporter.start()
        log.info("workstation for %s up: connecting to %s", ", ".join(p.namespace for p in self.pipelines),
                 list(self.cfg.zenoh.workstation.connect))
        return self

    def stop(self) -> None:
        self._stop.set()
        for p in reversed(self.pipelines):  # the first pipeline's wire owns the session: close it last
            p.stop()

    def run(self, stop: threading.Event, *, duration_s: float | None = None) -> None:
        from common.cli import wait_for_shutdown

        self.start()
        try:
            wait_for_shutdown(stop, timeout_s=duration_s)
        finally:
            self.stop()
