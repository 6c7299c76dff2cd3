"""What the identifier is given (:class:`Observation`), what it works on (:class:`Frame`) and what it answers
(:class:`Verdict`): the vocabulary every decision is written in, kept apart from the code that decides."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workstation_side.identifier.features import Measurements


def _optional(value: np.ndarray | None, shape: tuple[int, ...], dtype: type) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=dtype)
    if arr.shape != shape:
        raise ValueError(f"expected shape {shape}, not {arr.shape}")
    return arr


@dataclass(frozen=True)
class Observation:
    """One frame of people: BGR image, optional uint16 depth in mm, track ids and boxes (u_min, v_min, u_max, v_max).

    ``stamp_ns``, the frame's stamp, lets the identifier measure time (without it: 30 fps is assumed).
    What a floor tracker knows of each track, when it runs (each optional, one row per person):
    ``floor_xy`` (N, 2) odometry metres and ``floor_cov`` (N, 2, 2) their covariance, ``floor_velocity``
    (N, 2) m/s, ``visible`` (N,) whether the person was detected in this frame (a hidden or out-of-view
    track coasts: its box is a prediction), ``height_m`` (N,) the track's height. ``pose`` (x, y, yaw):
    the robot in the odometry frame at the frame's stamp, so positions measured here can be put there.
    """

    color: np.ndarray
    depth: np.ndarray | None
    track_ids: np.ndarray
    boxes: np.ndarray
    stamp_ns: int | None = None
    floor_xy: np.ndarray | None = None
    floor_cov: np.ndarray | None = None
    floor_velocity: np.ndarray | None = None
    visible: np.ndarray | None = None
    height_m: np.ndarray | None = None
    pose: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        ids = np.asarray(self.track_ids, dtype=np.int64).reshape(-1)
        boxes = np.asarray(self.boxes, dtype=np.float64).reshape(-1, 4)
        n = len(ids)
        if n != len(boxes):
            raise ValueError(f"{n} track ids but {len(boxes)} boxes")
        if len(set(ids.tolist())) != n:
            raise ValueError("track ids of one frame must be unique")
        if self.color.ndim != 3 or self.color.shape[2] != 3:
            raise ValueError(f"color must be H x W x 3 BGR, not {self.color.shape}")
        if self.depth is not None and self.depth.shape[:2] != self.color.shape[:2]:
            raise ValueError(f"depth {self.depth.shape} does not match color {self.color.shape}")
        object.__setattr__(self, "track_ids", ids)
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "floor_xy", _optional(self.floor_xy, (n, 2), np.float64))
        object.__setattr__(self, "floor_cov", _optional(self.floor_cov, (n, 2, 2), np.float64))
        object.__setattr__(self, "floor_velocity", _optional(self.floor_velocity, (n, 2), np.float64))
        object.__setattr__(self, "visible", _optional(self.visible, (n,), bool))
        object.__setattr__(self, "height_m", _optional(self.height_m, (n,), np.float64))


_NAN_PAIR = np.full(2, np.nan)


@dataclass(frozen=True)
class Verdict:
    """The identifier's answer for one frame; per-person arrays follow the observation's order."""

    state: str
    target_track_id: int | None
    target_index: int | None
    confidence: float
    track_ids: np.ndarray
    features: np.ndarray      # (N, 4) color, height, location, IoU; NaN where unknown
    scores: np.ndarray        # (N,) classifier probability of being the target (NaN while waiting)
    distance_m: np.ndarray    # (N,) forward distance, NaN without valid depth
    height_m: np.ndarray      # (N,)
    angle_h_deg: np.ndarray   # (N,) positive to the left
    is_target: np.ndarray     # (N,) bool
    frames_lost: int = 0
    target_height_m: float = float("nan")  # the target's learnt height
    last_track_id: int | None = None  # the track the target was last confirmed on (while lost: its last one)
    # Where the target is on the floor (odometry metres): seen now, or — while it is hidden — where it was
    # last seen moved on by its velocity for a short while; NaN when unknown. ``seconds_lost`` since seen.
    target_floor_xy: np.ndarray = field(default_factory=_NAN_PAIR.copy)  # a fresh one each (np.full: µs)
    seconds_lost: float = 0.0


@dataclass
class Frame:
    """One observation as the identifier worked on it: measurements, features, the classifier's scores."""

    frame_no: int
    time_s: float             # the frame's stamp (s), or frame count / 30 without stamps
    obs: Observation
    meas: Measurements
    features: np.ndarray      # (N, 4) of the Verdict: color, height, location, IoU (NaN where a mode has none)
    X: np.ndarray             # the classifier's input
    scores: np.ndarray
    overlap: np.ndarray       # largest mIoU with another box of the frame
    visible: np.ndarray       # (N,) detected in this frame (not a coasting prediction)
    colors: Any = None        # what the mode learns the target's colours from (the ROIs' pixel bins)
    clear: np.ndarray | None = None      # (N,) seen clearly: detected, in view, no other box over them
    floor_xy: np.ndarray | None = None   # (N, 2) odometry metres, NaN where unknown
    floor_cov: np.ndarray | None = None  # (N, 2, 2)
    _index: dict[int, int] = field(default_factory=dict)

    def index_of(self, track_id: int | None) -> int | None:
        """Row of a track in this frame (None when absent)."""
        if track_id is None:
            return None
        if not self._index:
            self._index = {t: i for i, t in enumerate(self.obs.track_ids.tolist())}
        return self._index.get(int(track_id))

    @property
    def n(self) -> int:
        return len(self.obs.track_ids)
