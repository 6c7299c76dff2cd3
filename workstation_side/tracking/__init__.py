"""Multi-person tracking: stable ids for the identifier to accumulate evidence on.

Two kinds (``tracker.kind``): the image tracker (boxes in the image) and the floor tracker (people on the
floor in the odometry frame, coasting while hidden). Both have one entry point,
``update(detections, context)``; :func:`make_tracker` builds the configured one.
"""

from __future__ import annotations

from typing import Any

from workstation_side.tracking.association import CentreDistanceCost, Cost, IouCost, assign
from workstation_side.tracking.context import FrameContext
from workstation_side.tracking.floor import FloorTracker
from workstation_side.tracking.tracker import Track, Tracker


def make_tracker(cfg: Any) -> Tracker | FloorTracker:
    """The tracker ``[tracker] kind`` names, from a HeelerConfig."""
    if cfg.tracker.kind == "floor":
        return FloorTracker.from_config(cfg)
    return Tracker(cfg.tracker)


__all__ = ["Tracker", "FloorTracker", "FrameContext", "Track", "Cost", "IouCost", "CentreDistanceCost", "assign",
           "make_tracker"]
