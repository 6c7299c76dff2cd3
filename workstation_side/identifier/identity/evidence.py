"""Each track's appearance evidence over a window of time, so a decision rests on more than one frame.

Per track: the classifier's score averaged with a time constant of ``window_s`` (an exponential window over
time, so it means the same at 7 fps as at 30), counted only on frames where the person was seen clearly (in
view, no other box over them: an overlapped ROI shows someone else's clothes), with how long and over how
many frames it has been gathered. All tracks of a frame are updated together, in arrays.
"""

from __future__ import annotations

import numpy as np

_FORGET_S = 30.0  # a track not seen for this long is forgotten


class Evidence:
    """Windowed appearance scores per track id."""

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self.clear()

    def clear(self) -> None:
        self.ids = np.zeros(0, dtype=np.int64)
        self.score = np.zeros(0)        # windowed mean score
        self.since_s = np.zeros(0)      # first clear view
        self.last_s = np.zeros(0)       # latest clear view
        self.frames = np.zeros(0, dtype=np.int64)

    def _rows(self, track_ids: np.ndarray) -> np.ndarray:
        """Rows of these tracks, new rows added for tracks not known yet."""
        known = np.isin(track_ids, self.ids)
        new = track_ids[~known]
        if len(new):
            self.ids = np.concatenate([self.ids, new])
            self.score = np.concatenate([self.score, np.full(len(new), np.nan)])
            self.since_s = np.concatenate([self.since_s, np.full(len(new), np.nan)])
            self.last_s = np.concatenate([self.last_s, np.full(len(new), np.nan)])
            self.frames = np.concatenate([self.frames, np.zeros(len(new), dtype=np.int64)])
        order = np.argsort(self.ids)
        return order[np.searchsorted(self.ids, track_ids, sorter=order)]

    def update(self, now_s: float, track_ids: np.ndarray, scores: np.ndarray, clear: np.ndarray) -> None:
        """This frame's scores; only clear views (and known scores) count."""
        use = clear & np.isfinite(scores)
        if use.any():
            r = self._rows(track_ids[use])
            s = scores[use]
            dt = np.where(np.isfinite(self.last_s[r]), now_s - self.last_s[r], 0.0)
            alpha = 1.0 - np.exp(-np.maximum(dt, 1e-3) / self.window_s)
            fresh = np.isnan(self.score[r])
            self.score[r] = np.where(fresh, s, self.score[r] + alpha * (s - self.score[r]))
            self.since_s[r] = np.where(fresh, now_s, self.since_s[r])
            self.last_s[r] = now_s
            self.frames[r] += 1
        if len(self.ids) > 64:
            keep = ~(now_s - self.last_s > _FORGET_S)
            self.ids, self.score, self.since_s = self.ids[keep], self.score[keep], self.since_s[keep]
            self.last_s, self.frames = self.last_s[keep], self.frames[keep]

    def restart(self, track_id: int) -> None:
        """Forget a track's evidence (it is somebody else from now on)."""
        gone = self.ids == track_id
        self.score[gone], self.since_s[gone], self.last_s[gone], self.frames[gone] = np.nan, np.nan, np.nan, 0

    def of(self, track_ids: np.ndarray, now_s: float, min_frames: int) -> tuple[np.ndarray, np.ndarray]:
        """(windowed score, whether it has been gathered for a whole window and ``min_frames``, the latest within
        the last window: it says what the person looks like now) of each track; NaN/False without evidence."""
        if not len(self.ids):
            return np.full(len(track_ids), np.nan), np.zeros(len(track_ids), dtype=bool)
        order = np.argsort(self.ids)
        pos = np.clip(np.searchsorted(self.ids, track_ids, sorter=order), 0, len(self.ids) - 1)
        r = order[pos]
        found = self.ids[r] == track_ids
        score = np.where(found, self.score[r], np.nan)
        enough = found & (self.frames[r] >= min_frames) & (now_s - self.since_s[r] >= self.window_s * (1 - 1e-6)) \
            & (now_s - self.last_s[r] <= self.window_s)
        return score, enough
