"""The perception stage: detect → track → identify, one camera frame at a time.

Input: paired, decoded frames (``common.frames.FRAME``), the operator's ``target/select``, odometry (the
robot's pose at each frame's stamp puts people on the floor), and with the oracle detector the simulator's
``sim/truth`` (the boxes come from it; :mod:`.truth` pairs a frame with it). Output per frame: ``target``
(heeler_msgs/TargetState: the identifier's state, the target, every person's features) and
``detections``; and ``resume`` whenever the target is selected (:mod:`.selection`) or re-confirmed after
a loss (the robot's link-loss latch waits for one).
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Iterable

import numpy as np

from common import keys
from common import messages as m
from common.camera import CameraModel
from common.config import HeelerConfig
from common.floor import FloorGeometry, OdometryBuffer, Pose2D
from common.frames import FRAME, CameraFrame
from common.stage import Output
from workstation_side.detection import make_detector
from workstation_side.detection.messages import detections_message
from workstation_side.detection.oracle import OracleDetector
from workstation_side.detection.types import Detections
from workstation_side.identifier import Observation, TargetIdentifier, Verdict
from workstation_side.perception.messages import target_state
from workstation_side.perception.overlap import Overlap
from workstation_side.perception.report import FrameResult, PerceptionTiming, perception_status
from workstation_side.perception.selection import CLEAR, NEAREST, PIXEL, TRACK, Selection
from workstation_side.perception.truth import TruthPairing
from workstation_side.tracking import FrameContext, make_tracker
from workstation_side.tracking.floor import floor_noise
from workstation_side.tracking.tracker import Track

log = logging.getLogger(__name__)

__all__ = ["PerceptionStage", "PIXEL", "TRACK", "NEAREST", "CLEAR"]


def observation(frame: CameraFrame, people: list[Track], pose: Pose2D | None) -> Observation:
    """What the identifier is given of a frame: the images, the tracks' ids and boxes, and what the tracker
    knows of each on the floor (NaN with the image tracker)."""
    ids = np.array([t.track_id for t in people], dtype=np.int64)
    boxes = np.array([t.box for t in people], dtype=np.float64).reshape(-1, 4)
    n = len(people)
    return Observation(
        frame.color, frame.depth, ids, boxes, stamp_ns=frame.stamp_ns,
        floor_xy=np.array([t.floor_xy for t in people], dtype=np.float64).reshape(n, 2),
        floor_cov=np.array([t.floor_cov for t in people], dtype=np.float64).reshape(n, 2, 2),
        floor_velocity=np.array([t.floor_velocity for t in people], dtype=np.float64).reshape(n, 2),
        visible=np.array([t.visible for t in people], dtype=bool).reshape(n),
        height_m=np.array([t.height_m for t in people], dtype=np.float64).reshape(n),
        pose=None if pose is None else (pose.x, pose.y, pose.yaw))


class PerceptionStage:
    """Stage: frames in, target and detections out; the identifier's state lives here."""

    name = "perception"
    outputs = (keys.TARGET, keys.DETECTIONS, keys.RESUME)

    def __init__(self, cfg: HeelerConfig, *, detector: Any = None) -> None:
        self.cfg = cfg
        self.pcfg = cfg.perception
        cam = cfg.camera
        self.uses_truth = cfg.detector.kind == "oracle"
        self.detector = detector if detector is not None else make_detector(
            cfg.detector, oracle=lambda _c: OracleDetector(cfg.oracle, width=cam.width, height=cam.height))
        self.inputs = (FRAME, keys.SELECT, keys.ODOM) + ((keys.SIM_TRUTH,) if self.uses_truth else ())
        self.truth = TruthPairing()
        self.odometry = OdometryBuffer()  # the base's pose at each frame's stamp (people on the floor)
        self.tracker = make_tracker(cfg)
        self.camera = CameraModel.from_config(cam)
        self.identifier = TargetIdentifier(cfg.identifier, self.camera, appearance=cfg.appearance, floor=FloorGeometry(
            self.camera, mount_xy=(cam.mount_x_m, cam.mount_y_m), noise=floor_noise(cfg.tracker)))
        self.selection = Selection(self.pcfg, self.camera, depth_stride=cfg.identifier.depth_stride)
        self.timing = PerceptionTiming()
        self.reconfirmations = 0
        self.last: FrameResult | None = None
        self.on_frame: Any = None  # called with each FrameResult (lockstep evaluation, plots)
        self._last_state = "waiting"
        self._after_gap = False  # frames stopped for reconfirm_gap_s: the next tracking verdict re-confirms
        # Held while a frame is tracked and identified, and while a selection or odometry is taken in: with
        # ``live()`` those run on different threads.
        self._lock = threading.Lock()
        self.overlap: Overlap | None = None
        self._last_cpu: float | None = None

    def live(self, publish: Any) -> None:
        """Frames come from the wire from now on (the bus calls this once it has subscribed; never in
        lockstep): with ``detector.overlap``, detect each frame on a thread of its own while the one
        before is tracked and identified on another, publishing with ``publish(topic, msg)``
        (:mod:`.overlap`). The oracle detector (the simulator's truth, paired by stamp) stays in line."""
        if self.overlap is None and self.cfg.detector.overlap and not self.uses_truth:
            self.overlap = Overlap(self._detect, self._finish_locked, publish, on_done=self._count,
                                   name=self.name)

    def close(self) -> None:
        """Stop the overlap threads, if any (tests and benches; the processes' threads end with them)."""
        if self.overlap is not None:
            self.overlap.close()

    # -- the stage ---------------------------------------------------------------------------------
    def handle(self, topic: Any, msg: Any, now_ns: int) -> Iterable[Output]:
        if topic.name == keys.SIM_TRUTH.name:
            waiting = self.truth.add_truth(msg)
            return self._timed(waiting) if waiting is not None else ()
        if topic.name == keys.ODOM.name:
            with self._lock:
                self.odometry.add_message(msg)
            return ()
        if topic.name == keys.SELECT.name:
            with self._lock:
                self.selection.request(msg, self.identifier)
            return ()
        if self.overlap is not None:
            self.overlap.offer(msg)
            return ()
        return self._timed(msg)

    def _timed(self, frame: CameraFrame) -> list[Output]:
        w0, c0 = time.perf_counter(), time.process_time()
        out = self._frame(frame)
        if out:
            t = self.timing
            t.frames += 1
            t.wall_s += time.perf_counter() - w0
            t.cpu_s += time.process_time() - c0
        return out

    def _detect(self, frame: CameraFrame) -> Detections | None:
        if not self.uses_truth:
            return self.detector.detect(frame.color)
        truth = self.truth.truth_of(frame)
        return None if truth is None else self.detector.detect(truth)

    def _count(self, started: float) -> None:
        """A frame finished by the overlap threads: its wall time from the start of its detection (its
        latency in perception), and the process's CPU since the frame before (the threads overlap, so
        per frame the process's CPU is what counts)."""
        now_cpu = time.process_time()
        t = self.timing
        t.frames += 1
        t.wall_s += time.perf_counter() - started
        if self._last_cpu is not None:
            t.cpu_s += now_cpu - self._last_cpu
        self._last_cpu = now_cpu

    def _frame(self, frame: CameraFrame) -> list[Output]:
        found = self._detect(frame)
        if found is None:
            return []
        return self._finish_locked(frame, found)

    def _finish_locked(self, frame: CameraFrame, found: Detections) -> list[Output]:
        with self._lock:
            return self._finish(frame, found)

    def _finish(self, frame: CameraFrame, found: Detections) -> list[Output]:
        """Track, identify and say so: everything of a frame after its detection."""
        pose = self.odometry.pose_at(frame.stamp_ns)
        tracks = self.tracker.update(found, FrameContext(frame.stamp_ns, frame.color, frame.depth, pose))
        people = [t for t in tracks if t.visible and (t.confirmed or not self.pcfg.confirmed_only)]
        obs = observation(frame, people, pose)
        boxes = obs.boxes
        out: list[Output] = []
        verdict, resume = self.selection.apply(obs, self.identifier, frame.stamp_ns)
        if resume is not None:
            out.append((keys.RESUME, resume))
        if verdict is None:
            verdict = self.identifier.update(obs)
        # The identifier's clock has just taken this frame's stamp: how long since the one before.
        self._after_gap = self._after_gap or self.identifier.last_gap_s > self.pcfg.reconfirm_gap_s
        if verdict.state == "tracking" and (self._last_state == "lost" or self._after_gap):
            self._after_gap = False
            self.reconfirmations += 1
            out.append((keys.RESUME, m.resume(frame.stamp_ns, m.RESUME_RECONFIRMED, time.time_ns(),
                                              verdict.target_track_id)))
        self._last_state = verdict.state
        out.insert(0, (keys.TARGET, target_state(
            verdict, boxes, stamp_ns=frame.stamp_ns, frame=frame.frame, frame_id=frame.frame_id,
            target_height_m=verdict.target_height_m, selection_epoch=self.selection.epoch,
            predicted=self._coasting(verdict, tracks))))
        out.insert(1, (keys.DETECTIONS, detections_message(found, stamp_ns=frame.stamp_ns, frame_id=frame.frame_id,
                                                           tracks=tracks)))
        self.last = FrameResult(frame.stamp_ns, frame.frame, verdict, people, boxes)
        if self.on_frame is not None:
            self.on_frame(self.last)
        return out

    def _coasting(self, verdict: Verdict, tracks: list[Track]) -> tuple[int, np.ndarray, float] | None:
        """The lost target's track while the tracker bridges a short detector miss: (id, box, angle)."""
        n = self.pcfg.coast_frames
        if verdict.state != "lost" or not 0 < verdict.frames_lost <= n:
            return None
        tid = verdict.last_track_id
        for t in tracks:
            if t.track_id == tid and 0 < t.misses <= n:
                return tid, t.box, float(self.camera.horizontal_angle_deg((t.box[0] + t.box[2]) / 2.0))
        return None

    # -- reporting ---------------------------------------------------------------------------------
    def status(self) -> Any:
        return perception_status(self.last, {
            "frames": self.timing.frames, "fps_cpu": self.timing.fps, "selections": self.selection.selections,
            "selection_errors": self.selection.errors, "reconfirmations": self.reconfirmations,
            "frames_without_truth": self.truth.frames_without_truth, "detector": self.cfg.detector.kind})
