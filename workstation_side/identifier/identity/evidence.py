"""Each track's appearance evidence over a window of time, so a decision rests on more than one frame.

Per track: the classifier's scores of the frames in which the person was seen clearly (in view, no other
box over them: an overlapped ROI shows someone else's clothes) within the last ``window_s`` — a window of
time, so it means the same at 7 fps as at 30 — their mean, and how long the person has been seen clearly
without a break of more than a window. All tracks of a frame are updated together, in arrays (a ring of
the latest ``SLOTS`` scores per track).
"""

from __future__ import annotations

import numpy as np

SLOTS = 64        # the latest scores kept per track (a window at 30 fps is ~10 of them)
_FORGET_S = 30.0  # a track not seen clearly for this long is forgotten


class Evidence:
    """Windowed appearance scores per track id."""

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self.clear()

    def clear(self) -> None:
        self.ids = np.zeros(0, dtype=np.int64)
        self.times = np.zeros((0, SLOTS))   # stamps of the scores (NaN: empty slot)
        self.scores = np.zeros((0, SLOTS))
        self.next = np.zeros(0, dtype=np.int64)  # the slot the next score goes to
        self.since_s = np.zeros(0)          # start of the current unbroken run of clear views

    def _rows(self, track_ids: np.ndarray) -> np.ndarray:
        """Rows of these tracks, new rows added for tracks not known yet."""
        new = track_ids[~np.isin(track_ids, self.ids)]
        if len(new):
            k = len(new)
            self.ids = np.concatenate([self.ids, new])
            self.times = np.concatenate([self.times, np.full((k, SLOTS), np.nan)])
            self.scores = np.concatenate([self.scores, np.full((k, SLOTS), np.nan)])
            self.next = np.concatenate([self.next, np.zeros(k, dtype=np.int64)])
            self.since_s = np.concatenate([self.since_s, np.full(k, np.nan)])
        order = np.argsort(self.ids)
        return order[np.searchsorted(self.ids, track_ids, sorter=order)]

    def update(self, now_s: float, track_ids: np.ndarray, scores: np.ndarray, clear: np.ndarray) -> None:
        """This frame's scores; only clear views (and known scores) count."""
        use = clear & np.isfinite(scores)
        if use.any():
            r = self._rows(track_ids[use])
            latest = np.where(np.isnan(self.times[r]), -np.inf, self.times[r]).max(axis=1)
            broken = ~(now_s - latest <= self.window_s)  # no clear view for a window: a new run starts
            self.since_s[r] = np.where(broken, now_s, self.since_s[r])
            self.times[r, self.next[r]] = now_s
            self.scores[r, self.next[r]] = scores[use]
            self.next[r] = (self.next[r] + 1) % SLOTS
        if len(self.ids) > 64:
            latest = np.where(np.isnan(self.times), -np.inf, self.times).max(axis=1)
            keep = now_s - latest <= _FORGET_S
            self.ids, self.times, self.scores = self.ids[keep], self.times[keep], self.scores[keep]
            self.next, self.since_s = self.next[keep], self.since_s[keep]

    def restart(self, track_id: int) -> None:
        """Forget a track's evidence (it is somebody else from now on)."""
        gone = self.ids == track_id
        self.times[gone], self.scores[gone], self.since_s[gone] = np.nan, np.nan, np.nan

    def of(self, track_ids: np.ndarray, now_s: float, min_frames: int) -> tuple[np.ndarray, np.ndarray]:
        """(mean score of the last window, whether the person has been seen clearly for a whole window without a
        break, in ``min_frames`` frames of it) of each track; NaN/False without evidence in the window."""
        n = len(track_ids)
        if not len(self.ids):
            return np.full(n, np.nan), np.zeros(n, dtype=bool)
        order = np.argsort(self.ids)
        r = order[np.clip(np.searchsorted(self.ids, track_ids, sorter=order), 0, len(self.ids) - 1)]
        found = self.ids[r] == track_ids
        recent = now_s - self.times[r] <= self.window_s * (1 + 1e-6)  # NaN slots are not recent
        count = recent.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(recent, self.scores[r], 0.0).sum(axis=1) / count
        mean = np.where(found & (count > 0), mean, np.nan)
        enough = found & (count >= min_frames) & (now_s - self.since_s[r] >= self.window_s * (1 - 1e-6))
        return mean, enough
