"""Per-track evidence over a short window: what lets heeler revert a wrong pick.

A single frame decides badly when two look-alikes overlap or a tracker hands the target's id to
someone else. Each track therefore carries exponentially windowed averages (time constant
``window`` frames) of how well its height and color match the target's long-term model, counted
only over clear views (its box not overlapping another), plus the run of consecutive frames it
scored as the target. The identifier reads these to re-identify and to correct itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TrackRecord:
    first_seen: int
    last_seen: int
    height: float = float("nan")   # windowed f2 (height match against the target's reference)
    height_n: int = 0
    color: float = float("nan")    # windowed f1
    color_n: int = 0
    streak: int = 0                # consecutive frames with a score >= accept


class TrackEvidence:
    """Windowed per-track height/color match and target-score streaks."""

    def __init__(self, window: int, *, forget_after: int = 300) -> None:
        self.alpha = 1.0 / max(window, 1)
        self.forget_after = forget_after
        self.tracks: dict[int, TrackRecord] = {}

    def update(self, frame_no: int, track_ids: np.ndarray, scores: np.ndarray, color: np.ndarray,
               height: np.ndarray, clear_view: np.ndarray, accept: float) -> None:
        # Python floats, NaN tested as x != x: a frame's few people cost no numpy call each.
        alpha, tracks, previous = self.alpha, self.tracks, frame_no - 1
        for tid, s, c, h, clear in zip(track_ids.tolist(), scores.tolist(), color.tolist(), height.tolist(),
                                       clear_view.tolist()):
            rec = tracks.get(tid)
            if rec is None:
                rec = tracks[tid] = TrackRecord(first_seen=frame_no, last_seen=frame_no)
            rec.streak = (rec.streak + 1 if rec.last_seen == previous else 1) if s >= accept else 0
            rec.last_seen = frame_no
            if clear and h == h:
                old = rec.height
                rec.height, rec.height_n = (h if old != old else old + alpha * (h - old)), rec.height_n + 1
            if clear and c == c:
                old = rec.color
                rec.color, rec.color_n = (c if old != old else old + alpha * (c - old)), rec.color_n + 1
        if len(tracks) > 64:
            stale = [t for t, r in tracks.items() if r.last_seen < frame_no - self.forget_after]
            for t in stale:
                del tracks[t]

    def get(self, track_id: int) -> TrackRecord | None:
        return self.tracks.get(track_id)

    def clear(self) -> None:
        self.tracks.clear()
