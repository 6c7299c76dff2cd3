"""The simulator's truth beside its camera frames: with the oracle detector, a frame's boxes come from its
``sim/truth``, which may arrive just before or just after the images (matched by stamp)."""

from __future__ import annotations

from typing import Any

from common.frames import CameraFrame
from workstation_side.detection.oracle import TruthMatcher


class TruthPairing:
    """Pairs each camera frame with its SimTruth; a frame whose truth has not come yet waits (one at most)."""

    def __init__(self) -> None:
        self.matcher = TruthMatcher()
        self.pending: CameraFrame | None = None
        self.frames_without_truth = 0  # frames that waited and never got their truth

    def add_truth(self, truth: Any) -> CameraFrame | None:
        """A SimTruth came; the waiting frame it belongs to, if any (to be handled now)."""
        self.matcher.add(truth)
        if self.pending is not None and self.matcher.match(self.pending.stamp_ns) is not None:
            frame, self.pending = self.pending, None  # its truth came after the images
            return frame
        return None

    def truth_of(self, frame: CameraFrame) -> Any | None:
        """The frame's truth; None (and the frame waits for it) when it has not come yet."""
        truth = self.matcher.match(frame.stamp_ns)
        if truth is None:
            if self.pending is not None:
                self.frames_without_truth += 1  # the one waiting before never got its truth
            self.pending = frame
        return truth
