"""The camera's measured frame interval, so that rates the identifier allows per frame mean the same per
second at 10 fps as at 30.

Several settings are per frame at the nominal 30 fps (how far the target may move unseen per frame, how
long location counts while it is lost): at 10 fps a frame is three nominal frames. Frames carry their
stamps; the interval is the median of the recent stamp differences (robust to a dropped or late frame).
"""

from __future__ import annotations

import collections
import statistics

NOMINAL_FPS = 30.0       # the frame rate the per-frame settings are stated at
_KEEP = 15               # stamp differences the median is taken over
_MAX_INTERVAL_S = 1.0    # a longer gap (paused stream, restart) says nothing about the camera's rate


class FrameClock:
    """Measured frame interval from stamps; ``scale`` = nominal frames per real frame (1 without stamps)."""

    def __init__(self) -> None:
        self._last_ns: int | None = None
        self._gaps: collections.deque[float] = collections.deque(maxlen=_KEEP)
        self.interval_s = 1.0 / NOMINAL_FPS
        self.last_gap_s = 0.0  # the latest stamp difference, long gaps included (a paused stream, a cut link)

    def tick(self, stamp_ns: int | None) -> None:
        """One frame with this stamp (None: no stamp, the nominal rate is assumed)."""
        if stamp_ns is None:
            return
        if self._last_ns is not None:
            self.last_gap_s = (stamp_ns - self._last_ns) / 1e9
        if self._last_ns is not None and 0 < stamp_ns - self._last_ns <= _MAX_INTERVAL_S * 1e9:
            self._gaps.append((stamp_ns - self._last_ns) / 1e9)
            self.interval_s = statistics.median(self._gaps)
        self._last_ns = stamp_ns

    @property
    def scale(self) -> float:
        return self.interval_s * NOMINAL_FPS

    def reset(self) -> None:
        self.__init__()
