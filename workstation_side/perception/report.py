"""What perception says about itself: its own cost, the last frame as it saw it, and its status line."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from common import messages as m
from common.status import OK, WARN
from workstation_side.identifier import Verdict
from workstation_side.tracking.tracker import Track


@dataclass
class PerceptionTiming:
    """What perception itself cost: frames, wall and CPU seconds inside ``handle`` (no decoding, no simulator).

    CPU is the process's (``time.process_time``, every thread): onnxruntime infers on threads of its
    own, which the calling thread's clock would miss. Whatever else the process runs meanwhile counts too.
    """

    frames: int = 0
    wall_s: float = 0.0
    cpu_s: float = 0.0

    @property
    def fps(self) -> float:
        """Frames per CPU second of perception: the rate one core could sustain."""
        return self.frames / self.cpu_s if self.cpu_s > 0 else math.nan


@dataclass
class FrameResult:
    """One frame as perception saw it (kept for the evaluator and the plots; not sent anywhere)."""

    stamp_ns: int
    frame: int
    verdict: Verdict
    tracks: list[Track]
    boxes: np.ndarray


def perception_status(last: FrameResult | None, values: dict[str, Any]) -> Any:
    """The diagnostic status of perception: the identifier's state and target, and ``values`` (counters)."""
    state = last.verdict.state if last else "waiting"
    target = last.verdict.target_track_id if last else None
    values = {"state": state, "target_track": -1 if target is None else target,
              "people": 0 if last is None else len(last.boxes), **values}
    level = WARN if state == "lost" else OK
    return m.diagnostic_status("perception", level, f"{state}, target track {values['target_track']}", values)
