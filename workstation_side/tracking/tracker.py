"""Multi-person tracker: Kalman prediction, gated optimal assignment in two passes, track lifetimes.

Per frame: every track predicts its box; confident detections are assigned to all tracks,
then the weaker ones (often a person half hidden by another) to the tracks still unmatched,
as ByteTrack does; confident leftovers start tentative tracks. A track is confirmed after
``min_hits`` matches and survives ``max_misses`` frames unseen, coasting on its velocity, so
an id outlives a short occlusion and the identifier can keep accumulating evidence on it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from common.config.perception import TrackerSection
from workstation_side.detection.types import Detections
from workstation_side.tracking.association import Cost, assign, cost_from_config
from workstation_side.tracking.kalman import BoxKalman, KalmanNoise


@dataclass(frozen=True)
class Track:
    """One tracked person after an update (a snapshot; the tracker keeps its own state).

    ``box`` is the detection the track took this frame, or its predicted box when it took
    none (``misses > 0``); ``detection_index`` is that detection's row in the frame's
    Detections (-1 if none). ``truth_id`` is the simulator's person id of the detection it
    last took, for evaluation only (None without truth).
    """

    track_id: int
    box: np.ndarray
    score: float
    hits: int
    misses: int
    age: int
    confirmed: bool
    detection_index: int
    velocity: np.ndarray = field(repr=False)
    truth_id: int | None = None
    floor_xy: np.ndarray = field(default_factory=lambda: np.full(2, np.nan), repr=False)
    floor_velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan), repr=False)
    floor_cov: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan), repr=False)
    last_seen_ns: int | None = None
    descriptor: Any = field(default=None, repr=False)
    height_m: float = float("nan")

    @property
    def time_since_update(self) -> int:
        return self.misses

    @property
    def visible(self) -> bool:
        """Seen in the current frame."""
        return self.misses == 0

    def unseen_s(self, now_ns: int) -> float:
        """Seconds since the track last took a detection (NaN with the image tracker)."""
        return float("nan") if self.last_seen_ns is None else (now_ns - self.last_seen_ns) / 1e9


class _LiveTrack:
    """The tracker's mutable state of one track."""

    def __init__(self, track_id: int, detections: Detections, row: int, min_hits: int,
                 noise: KalmanNoise) -> None:
        self.track_id = track_id
        self.box = detections.boxes[row].copy()
        self.kalman = BoxKalman(self.box, noise)
        self.score = float(detections.scores[row])
        self.truth_id = _truth(detections.truth_ids, row)
        self.hits = 1
        self.misses = 0
        self.age = 1
        self.confirmed = min_hits <= 1
        self.detection_index = row

    def predict(self) -> None:
        self.kalman.predict()
        self.age += 1
        self.box = self.kalman.box

    def take(self, detections: Detections, row: int, min_hits: int) -> None:
        self.box = detections.boxes[row].copy()
        self.kalman.update(self.box)
        self.score = float(detections.scores[row])
        truth_id = _truth(detections.truth_ids, row)
        if truth_id is not None:
            self.truth_id = truth_id
        self.hits += 1
        self.misses = 0
        self.detection_index = row
        self.confirmed = self.confirmed or self.hits >= min_hits

    def miss(self) -> None:
        self.misses += 1
        self.detection_index = -1

    def snapshot(self) -> Track:
        return Track(self.track_id, self.box.copy(), float(self.score), self.hits, self.misses, self.age,
                     self.confirmed, self.detection_index, self.kalman.velocity, self.truth_id)


class Tracker:
    """Links each frame's detections to persistent track ids; one entry point, :meth:`update`."""

    def __init__(self, cfg: TrackerSection, *, cost: Cost | None = None) -> None:
        self.cfg = cfg
        self.cost = cost if cost is not None else cost_from_config(cfg)
        self.noise = KalmanNoise(cfg.position_noise, cfg.velocity_noise, cfg.measurement_noise)
        self._tracks: list[_LiveTrack] = []
        self._next_id = 1

    def update(self, detections: Detections, context: Any = None) -> list[Track]:
        """Advance one frame with this frame's detections; every live track, in id order.

        ``context`` (a :class:`~workstation_side.tracking.context.FrameContext`) is not needed by the image
        tracker; it is accepted so both trackers are driven alike."""
        for t in self._tracks:
            t.predict()
        confident = detections.scores >= self.cfg.new_track_score
        waiting = list(range(len(self._tracks)))
        waiting, newcomers = self._match(waiting, np.flatnonzero(confident), detections)
        waiting, _ = self._match(waiting, np.flatnonzero(~confident), detections)
        for i in waiting:
            self._tracks[i].miss()
        for d in newcomers:
            self._tracks.append(_LiveTrack(self._next_id, detections, int(d), self.cfg.min_hits, self.noise))
            self._next_id += 1
        self._tracks = [t for t in self._tracks if self._alive(t)]
        return [t.snapshot() for t in self._tracks]

    def _match(self, track_rows: list[int], det_rows: np.ndarray,
               detections: Detections) -> tuple[list[int], np.ndarray]:
        """Assign ``det_rows`` to the tracks ``track_rows``; returns the tracks and detections left over."""
        if not track_rows or det_rows.size == 0:
            return track_rows, det_rows
        predicted = np.stack([self._tracks[i].box for i in track_rows])
        cost = self.cost(predicted, detections.boxes[det_rows])
        pairs, lone_tracks, lone_dets = assign(cost, self.cost.limit)
        for r, c in pairs:
            self._tracks[track_rows[r]].take(detections, int(det_rows[c]), self.cfg.min_hits)
        return [track_rows[r] for r in lone_tracks], det_rows[lone_dets]

    def _alive(self, t: _LiveTrack) -> bool:
        if t.misses == 0:
            return True
        return t.confirmed and t.misses <= self.cfg.max_misses

    @property
    def tracks(self) -> list[Track]:
        """The live tracks as of the last update."""
        return [t.snapshot() for t in self._tracks]


def _truth(truth_ids: np.ndarray | None, row: int) -> int | None:
    return None if truth_ids is None else int(truth_ids[row])
