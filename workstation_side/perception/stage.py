"""The perception stage: decode → detect → track → features → identify, one camera frame at a time.

Input: paired, decoded frames (``common.frames.FRAME``), the operator's ``target/select``, and
with the oracle detector the simulator's ``sim/truth`` (the boxes come from it; a frame and its
truth share one stamp). Output per frame: ``target`` (heeler_msgs/TargetState: the identifier's
state, the target, every person's features) and ``detections``; and ``resume`` whenever the
target is selected or re-confirmed after a loss (the robot's link-loss latch waits for one).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from common import keys
from common import messages as m
from common.camera import CameraModel
from common.config import HeelerConfig
from common.errors import SelectionError
from common.floor import OdometryBuffer
from common.frames import FRAME, CameraFrame
from common.stage import Output
from common.status import OK, WARN
from workstation_side.detection import make_detector
from workstation_side.detection.messages import detections_message
from workstation_side.detection.oracle import OracleDetector, TruthMatcher
from workstation_side.detection.types import Detections
from workstation_side.identifier import Observation, TargetIdentifier, Verdict
from workstation_side.identifier.features import measure
from workstation_side.perception.messages import target_state
from workstation_side.perception.selection import AutoSelect, nearest_near_centre
from workstation_side.tracking import FrameContext, make_tracker
from workstation_side.tracking.tracker import Track

log = logging.getLogger(__name__)

PIXEL, TRACK, NEAREST, CLEAR = 0, 1, 2, 3  # heeler_msgs/SelectTarget modes


@dataclass
class PerceptionTiming:
    """What perception itself cost: frames, wall and CPU seconds inside ``handle`` (no decoding, no simulator).

    CPU is the process's (``time.process_time``, every thread): onnxruntime infers on threads of its
    own, which the calling thread's clock would miss. Whatever else the process runs meanwhile counts too.
    """

    frames: int = 0
    wall_s: float = 0.0
    cpu_s: float = 0.0

    @property
    def fps(self) -> float:
        """Frames per CPU second of perception: the rate one core could sustain."""
        return self.frames / self.cpu_s if self.cpu_s > 0 else math.nan


@dataclass
class FrameResult:
    """One frame as perception saw it (kept for the evaluator and the plots; not sent anywhere)."""

    stamp_ns: int
    frame: int
    verdict: Verdict
    tracks: list[Track]
    boxes: np.ndarray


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
        self.inputs = (FRAME, keys.SELECT) + ((keys.SIM_TRUTH,) if self.uses_truth else ()) \
            + ((keys.ODOM,) if cfg.tracker.kind == "floor" else ())
        self.truth = TruthMatcher()
        self.tracker = make_tracker(cfg)
        self.odometry = OdometryBuffer()  # the base's pose at each frame's stamp (the floor tracker's odom frame)
        self.camera = CameraModel.from_config(cam)
        self.identifier = TargetIdentifier(cfg.identifier, self.camera)
        self.auto = AutoSelect(self.pcfg.auto_select_frames, self.pcfg.centre_band) \
            if self.pcfg.auto_select == "nearest" else None
        self.timing = PerceptionTiming()
        self.selection_epoch = 0
        self.selections = 0
        self.selection_errors = 0
        self.frames_without_truth = 0
        self.reconfirmations = 0
        self.last: FrameResult | None = None
        self.on_frame: Any = None  # called with each FrameResult (lockstep evaluation, plots)
        self._request: Any = None
        self._retrying: Any = None  # the request being tried again, and how many more frames it may take
        self._retries_left = 0
        self._pending: CameraFrame | None = None
        self._last_state = "waiting"
        self._after_gap = False  # frames stopped for reconfirm_gap_s: the next tracking verdict re-confirms

    # -- the stage ---------------------------------------------------------------------------------
    def handle(self, topic: Any, msg: Any, now_ns: int) -> Iterable[Output]:
        if topic.name == keys.ODOM.name:
            self.odometry.add_message(msg)
            return ()
        if topic.name == keys.SIM_TRUTH.name:
            self.truth.add(msg)
            if self._pending is not None and self.truth.match(self._pending.stamp_ns) is not None:
                frame, self._pending = self._pending, None  # its truth came after the images
                return self._timed(frame)
            return ()
        if topic.name == keys.SELECT.name:
            self._request = msg
            if int(msg.mode) == CLEAR:
                self._request = None
                self.identifier.clear()
                self.auto = None  # the operator cleared: do not pick someone again by ourselves
                log.info("target cleared")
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
        truth = self.truth.match(frame.stamp_ns)
        if truth is None:
            if self._pending is not None:
                self.frames_without_truth += 1  # the one waiting before never got its truth
            self._pending = frame
            return None
        return self.detector.detect(truth)

    def _frame(self, frame: CameraFrame) -> list[Output]:
        found = self._detect(frame)
        if found is None:
            return []
        tracks = self.tracker.update(found, FrameContext(frame.stamp_ns, frame.color, frame.depth,
                                                        self.odometry.pose_at(frame.stamp_ns)))
        people = [t for t in tracks if t.visible and (t.confirmed or not self.pcfg.confirmed_only)]
        boxes = np.array([t.box for t in people], dtype=np.float64).reshape(-1, 4)
        obs = Observation(frame.color, frame.depth, np.array([t.track_id for t in people], dtype=np.int64), boxes,
                          stamp_ns=frame.stamp_ns)
        out: list[Output] = []
        verdict = self._select(obs, frame.stamp_ns, out)
        if verdict is None:
            verdict = self.identifier.update(obs)
        # The identifier's clock has just taken this frame's stamp: how long since the one before.
        self._after_gap = self._after_gap or self.identifier.clock.last_gap_s > self.pcfg.reconfirm_gap_s
        if verdict.state == "tracking" and (self._last_state == "lost" or self._after_gap):
            self._after_gap = False
            self.reconfirmations += 1
            out.append((keys.RESUME, m.resume(frame.stamp_ns, m.RESUME_RECONFIRMED, time.time_ns(),
                                              verdict.target_track_id)))
        self._last_state = verdict.state
        out.insert(0, (keys.TARGET, target_state(
            verdict, boxes, stamp_ns=frame.stamp_ns, frame=frame.frame, frame_id=frame.frame_id,
            target_height_m=self.identifier.memory.height_m, selection_epoch=self.selection_epoch,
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
        tid = self.identifier.memory.track_id
        for t in tracks:
            if t.track_id == tid and 0 < t.misses <= n:
                return tid, t.box, float(self.camera.horizontal_angle_deg((t.box[0] + t.box[2]) / 2.0))
        return None

    # -- selection ---------------------------------------------------------------------------------
    def _select(self, obs: Observation, stamp_ns: int, out: list[Output]) -> Verdict | None:
        """Apply a pending selection (or auto-select) on this frame; its verdict, or None if there was none."""
        request, self._request = self._request, None
        if request is not None and request is not self._retrying:
            self._retrying, self._retries_left = request, self.pcfg.select_retry_frames
        kwargs: dict[str, Any] | None = None
        if request is not None:
            try:
                kwargs = self._request_target(request, obs)
            except SelectionError as exc:
                return self._refused(request, exc)
        elif self.auto is not None and self.identifier.state_name == "waiting":
            d = measure(self.camera, obs.boxes, obs.depth, depth_stride=self.cfg.identifier.depth_stride).distance_m
            tid = self.auto.update(obs.track_ids, obs.boxes, d, self.cfg.camera.width)
            kwargs = None if tid is None else {"track_id": tid}
        if kwargs is None:
            return None
        try:
            verdict = self.identifier.select(obs, **kwargs)
        except SelectionError as exc:
            return self._refused(request, exc)
        self.auto = None
        self.selections += 1
        self.selection_epoch = time.time_ns()
        log.info("target selected: track %s (%s)", verdict.target_track_id, kwargs)
        out.append((keys.RESUME, m.resume(stamp_ns, m.RESUME_SELECTED, self.selection_epoch, verdict.target_track_id)))
        return verdict

    def _refused(self, request: Any, exc: SelectionError) -> None:
        """A selection that found nobody: tried again on the next frames (it may show the person the operator
        saw), up to ``select_retry_frames``; then refused."""
        if request is not None and self._retries_left > 0:
            self._retries_left -= 1
            self._request = request
            return None
        self.selection_errors += 1
        log.warning("selection refused: %s", exc)
        return None

    def _request_target(self, msg: Any, obs: Observation) -> dict[str, Any] | None:
        mode = int(msg.mode)
        if mode == PIXEL:
            return {"pixel": (float(msg.u), float(msg.v))}
        if mode == TRACK:
            return {"track_id": int(msg.track_id)}
        if mode == NEAREST:
            if not len(obs.track_ids):
                raise SelectionError("nobody in view")
            d = measure(self.camera, obs.boxes, obs.depth, depth_stride=self.cfg.identifier.depth_stride).distance_m
            return {"track_id": nearest_near_centre(obs.track_ids, obs.boxes, d, width=self.cfg.camera.width,
                                                    band=self.pcfg.centre_band)}
        self.selection_errors += 1
        log.warning("selection refused: unknown mode %d", mode)
        return None

    # -- reporting ---------------------------------------------------------------------------------
    def status(self) -> Any:
        last = self.last
        state = last.verdict.state if last else "waiting"
        target = last.verdict.target_track_id if last else None
        values = {"state": state, "target_track": -1 if target is None else target, "frames": self.timing.frames,
                  "fps_cpu": self.timing.fps, "people": 0 if last is None else len(last.boxes),
                  "selections": self.selections, "selection_errors": self.selection_errors,
                  "reconfirmations": self.reconfirmations, "frames_without_truth": self.frames_without_truth,
                  "detector": self.cfg.detector.kind}
        level = WARN if state == "lost" else OK
        return m.diagnostic_status("perception", level, f"{state}, target track {values['target_track']}", values)
