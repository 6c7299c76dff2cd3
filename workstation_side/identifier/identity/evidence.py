"""Each track's evidence over a window of time, so a decision rests on more than one frame.

Per track: the classifier's scores of the frames in which the person was seen clearly (in view, no other
box over them: an overlapped ROI shows someone else's clothes) within the last ``window_s`` — a window of
time, so it means the same at 7 fps as at 30 — their mean, and how long the person has been seen clearly
without a break of more than a window; and the median of their measured heights over the last
``height_span_s`` (one frame's height is a few centimetres off — the box's top, the depth — which is what
a look-alike differs by). All tracks of a frame are updated together, in arrays (a ring of the latest
``SLOTS`` values per track).
"""

from __future__ import annotations

import numpy as np

SLOTS = 64        # the latest scores kept per track (a window at 30 fps is ~10 of them)
_FORGET_S = 30.0  # a track not seen clearly for this long is forgotten


class Evidence:
    """Windowed appearance scores per track id."""

    def __init__(self, window_s: float, height_span_s: float) -> None:
        self.window_s, self.height_span_s = window_s, height_span_s
        self.clear()

    def clear(self) -> None:
        self.ids = np.zeros(0, dtype=np.int64)
        self.times = np.zeros((0, SLOTS))   # stamps of the scores (NaN: empty slot)
        self.scores = np.zeros((0, SLOTS))
        self.next = np.zeros(0, dtype=np.int64)  # the slot the next score goes to
        self.since_s = np.zeros(0)          # start of the current unbroken run of clear views
        self.height_times = np.zeros((0, SLOTS))
        self.heights = np.zeros((0, SLOTS))
        self.height_next = np.zeros(0, dtype=np.int64)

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
            self.height_times = np.concatenate([self.height_times, np.full((k, SLOTS), np.nan)])
            self.heights = np.concatenate([self.heights, np.full((k, SLOTS), np.nan)])
            self.height_next = np.concatenate([self.height_next, np.zeros(k, dtype=np.int64)])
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
            self.height_times, self.heights = self.height_times[keep], self.heights[keep]
            self.height_next = self.height_next[keep]

    def height(self, now_s: float, track_ids: np.ndarray, heights_m: np.ndarray) -> np.ndarray:
        """Add this frame's measured heights (NaN: none) and return each track's median of the last
        ``height_span_s`` (NaN: none measured)."""
        if not len(track_ids):
            return np.zeros(0)
        r = self._rows(track_ids)
        use = np.isfinite(heights_m)
        ru = r[use]
        self.height_times[ru, self.height_next[ru]] = now_s
        self.heights[ru, self.height_next[ru]] = heights_m[use]
        self.height_next[ru] = (self.height_next[ru] + 1) % SLOTS
        recent = now_s - self.height_times[r] <= self.height_span_s
        values = np.where(recent, self.heights[r], np.nan)
        out = np.full(len(r), np.nan)
        some = recent.any(axis=1)
        if some.any():
            out[some] = np.nanmedian(values[some], axis=1)
        return out

    def restart(self, track_id: int) -> None:
        """Forget a track's evidence (it is somebody else from now on)."""
        gone = self.ids == track_id
        self.times[gone], self.scores[gone], self.since_s[gone] = np.nan, np.nan, np.nan
        self.height_times[gone], self.heights[gone] = np.nan, np.nan

    def of(self, track_ids: np.ndarray, now_s: float, min_frames: int,
           span_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(mean score of the last window, whether the person has been seen clearly for a whole window without a
        break, in ``min_frames`` frames of it) of each track; NaN/False without evidence in the window. The window
        is ``window_s``, or ``span_s`` when given (at most what the ring of ``SLOTS`` scores holds)."""
        window_s = self.window_s if span_s is None else span_s
        n = len(track_ids)
        if not len(self.ids):
            return np.full(n, np.nan), np.zeros(n, dtype=bool)
        order = np.argsort(self.ids)
        r = order[np.clip(np.searchsorted(self.ids, track_ids, sorter=order), 0, len(self.ids) - 1)]
        found = self.ids[r] == track_ids
        recent = now_s - self.times[r] <= window_s * (1 + 1e-6)  # NaN slots are not recent
        count = recent.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(recent, self.scores[r], 0.0).sum(axis=1) / count
        mean = np.where(found & (count > 0), mean, np.nan)
        enough = found & (count >= min_frames) & (now_s - self.since_s[r] >= window_s * (1 - 1e-6))
        return mean, enough
