"""What the identifier remembers about the target between frames: its last tracked state (for
f3/f4), a motion estimate to predict it while hidden, its long-term height (for f2), where it was last
seen on the floor, and the tracks that were seen beside it (so they are not mistaken for it after an
occlusion)."""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from workstation_side.identifier.features import Reference

_VELOCITY_GAIN = 0.3     # EMA gain of the per-frame motion estimate
_VELOCITY_DAMPING = 0.9  # per hidden frame: a hidden person is assumed to slow down, not to fly off


@dataclass
class Whereabouts:
    """The target's last confirmed floor state (odometry frame)."""

    seen_s: float = float("nan")                  # when (the frame's stamp)
    xy: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    cov: np.ndarray = field(default_factory=lambda: np.eye(2) * 0.01)
    recent: deque = field(default_factory=lambda: deque(maxlen=64))  # (t, x, y) of the latest sightings

    @property
    def known(self) -> bool:
        return bool(np.isfinite(self.xy).all())

    def predicted(self, now_s: float, horizon_s: float) -> np.ndarray:
        """Where its last velocity takes it ``now_s``, for at most ``horizon_s`` (a hidden walker does not walk
        on for ever: after that it is where it was headed then)."""
        if not self.known:
            return np.full(2, np.nan)
        return self.xy + self.velocity * float(np.clip(now_s - self.seen_s, 0.0, horizon_s))


class TargetMemory:
    """The target's last tracked state, motion, reference height and companions."""

    def __init__(self, height_memory: int, height_gate_m: float) -> None:
        self.track_id: int | None = None
        self.box: np.ndarray | None = None
        self.angle_deg = float("nan")
        self.distance_m = float("nan")  # the target's last measured forward distance
        self.heights: deque[float] = deque(maxlen=height_memory)
        self._sorted_heights: list[float] = []  # the same heights in order: their median without sorting 60 floats
        self.height_gate_m = height_gate_m
        self.velocity = np.zeros(2)   # (pixels, degrees) per frame
        self.frames_lost = 0
        self.lost_span = 0.0  # the frames lost in nominal (30 fps) frames: what the per-frame rates apply to
        self.companions: set[int] = set()
        self.handed_over: int | None = None  # the target's id, seen on someone else since it was lost
        self.where = Whereabouts()  # where it was last seen on the floor (the identity mode)
        self.looks: deque[tuple[float, np.ndarray]] = deque(maxlen=256)  # (t, features) of its clear views
        self.met: dict[int, float] = {}  # when each track was last near enough to be swapped with it (identity)
        self._height = float("nan")

    @property
    def height_m(self) -> float:
        """The target's height: median of its recent confirmed heights (NaN before the first)."""
        return self._height

    def reference(self, *, use_location: bool, slack_per_frame_deg: float, max_slack_deg: float,
                  iou_frames: int, frame_scale: float = 1.0) -> Reference:
        """The state to compare people with: the last one, or while lost the damped prediction.

        While the target is hidden its angle is only known to within a slack that grows with the
        time lost, and after ``iou_frames`` (nominal frames) its old box says nothing any more (IoU
        unknown). The motion is per real frame; its damping is per nominal frame (``frame_scale`` of
        them per real frame), so a hidden person slows down alike at any frame rate.
        """
        if self.box is None or not use_location:
            return Reference(None, float("nan"), self.height_m)
        n = self.frames_lost
        if n == 0:
            return Reference(self.box, self.angle_deg, self.height_m)
        damping = _VELOCITY_DAMPING ** frame_scale
        travel = self.velocity * damping * (1 - damping ** n) / (1 - damping)
        box = self.box + np.array([travel[0], 0.0, travel[0], 0.0]) if self.lost_span <= iou_frames else None
        return Reference(box, self.angle_deg + travel[1], self.height_m,
                         angle_slack_deg=min(slack_per_frame_deg * self.lost_span, max_slack_deg))

    def observe(self, track_id: int, box: np.ndarray, angle_deg: float, *, continuous: bool,
                distance_m: float = float("nan")) -> None:
        """The target was seen: update the last tracked state and, if it continued, the motion."""
        box = np.asarray(box, dtype=np.float64)
        if not math.isnan(distance_m):
            self.distance_m = float(distance_m)
        if continuous and self.box is not None and self.frames_lost == 0:
            # Python floats: the numpy 2-vector expressions' IEEE operations, without a numpy call each.
            (u0, _, u1, _), (p0, _, p1, _) = box.tolist(), self.box.tolist()
            vu, va = self.velocity.tolist()
            du, da = (u0 + u1 - p0 - p1) / 2.0, float(angle_deg) - self.angle_deg
            self.velocity[0], self.velocity[1] = vu + _VELOCITY_GAIN * (du - vu), va + _VELOCITY_GAIN * (da - va)
        elif not continuous:
            self.velocity[:] = 0.0
        if track_id != self.track_id:
            self.handed_over = None
        self.track_id, self.box, self.angle_deg, self.frames_lost = track_id, box, float(angle_deg), 0
        self.lost_span = 0.0

    def confirm_height(self, height_m: float) -> None:
        """Add a height measured on a confirmed frame, unless it is far from the reference (an outlier)."""
        if math.isnan(height_m):
            return
        ref = self.height_m
        if math.isnan(ref) or abs(height_m - ref) <= self.height_gate_m:
            height_m = float(height_m)
            ordered, heights = self._sorted_heights, self.heights
            if len(heights) == heights.maxlen:
                del ordered[bisect.bisect_left(ordered, heights[0])]  # the one the deque drops
            heights.append(height_m)
            bisect.insort(ordered, height_m)
            n = len(ordered)  # statistics.median's arithmetic on the same sorted values
            self._height = ordered[n // 2] if n % 2 else (ordered[n // 2 - 1] + ordered[n // 2]) / 2

    def missed(self, frame_scale: float = 1.0) -> None:
        """One more frame without the target; it lasted ``frame_scale`` nominal frames."""
        self.frames_lost += 1
        self.lost_span += frame_scale

    def reset(self) -> None:
        self.__init__(self.heights.maxlen or 1, self.height_gate_m)
