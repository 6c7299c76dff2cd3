"""The per-frame loop of ``heeler track`` (and of bench/tud_loop.py): frames in order through heeler's own
perception stage — detect → track → identify — with the operator's selection given at its frame.

Nothing here is a second pipeline: every frame goes through
:class:`~workstation_side.perception.PerceptionStage`, the stage the workstation runs, by its public
inputs (camera frames, ``target/select``, odometry); what comes out is its ``target`` message
(heeler_msgs/TargetState). A researcher's numbers are therefore the robot's.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Iterable, Iterator

from common import keys
from common.config import HeelerConfig
from common.errors import HeelerError
from common.frames import FRAME
from workstation_side.perception import PerceptionStage
from workstation_side.perception.messages import state_name
from workstation_side.track.sources import InputFrame
from workstation_side.ui.commands import select_target


class ChoiceError(HeelerError):
    """A ``--select``, ``--track`` or ``--nearest`` that does not parse."""


@dataclass(frozen=True)
class Choice:
    """Whom to follow: a pixel (``--select X,Y@FRAME``), a track (``--track ID@FRAME``) or the nearest person
    near the image centre (``--nearest``), from frame ``at`` (1-based) on."""

    mode: str            # "pixel", "track" or "nearest"
    at: int = 1
    u: int = 0
    v: int = 0
    track_id: int = -1

    @classmethod
    def parse(cls, mode: str, text: str = "") -> "Choice":
        """``pixel`` "X,Y@FRAME", ``track`` "ID@FRAME" (``@FRAME`` optional: frame 1), ``nearest`` ["@FRAME"]."""
        what, _, at_text = text.partition("@")
        try:
            at = int(at_text) if at_text else 1
        except ValueError:
            raise ChoiceError(f"@{at_text}: the frame must be a whole number (1 = the first frame)") from None
        if at < 1:
            raise ChoiceError(f"@{at}: frames count from 1")
        if mode == "nearest":
            return cls("nearest", at)
        if mode == "pixel":
            found = re.fullmatch(r"\s*(\d+)\s*,\s*(\d+)\s*", what)
            if not found:
                raise ChoiceError(f"--select {text!r}: expected X,Y@FRAME (pixels of the image, e.g. 320,240@1)")
            return cls("pixel", at, u=int(found.group(1)), v=int(found.group(2)))
        if mode == "track":
            if not what.strip().isdigit():
                raise ChoiceError(f"--track {text!r}: expected ID@FRAME (a track id the tracker gave, e.g. 3@10)")
            return cls("track", at, track_id=int(what))
        raise ChoiceError(f"unknown selection {mode!r}")

    def message(self, stamp_ns: int) -> Any:
        """The heeler_msgs/SelectTarget the page would send for this choice."""
        return select_target(self.mode, u=self.u, v=self.v, track_id=self.track_id, stamp_ns=stamp_ns)


@dataclass(frozen=True)
class TrackedFrame:
    """One input frame after perception: the TargetState it published, and the stage's own record of the frame
    (``result.verdict``, ``result.tracks``: the people given to the identifier)."""

    number: int
    frame: Any     # common.frames.CameraFrame
    target: Any    # heeler_msgs/TargetState
    result: Any    # the stage's FrameResult

    @property
    def state(self) -> str:
        return state_name(self.target)


class TrackLoop:
    """One person followed through frames given in order, by a :class:`PerceptionStage` of its own.

    ``choice`` is handed to the stage as a ``target/select`` before frame ``choice.at``; "nearest" is asked
    again before each later frame that follows one with someone in it, until someone is selected (the first
    frames may show nobody, and a request that finds nobody is refused). Pixel and
    track selections are retried by the stage itself (``perception.select_retry_frames``), then refused.
    ``detector`` replaces the configured one (a bench replays recorded detections with it).
    """

    def __init__(self, cfg: HeelerConfig, choice: Choice | None, *, detector: Any = None) -> None:
        self.stage = PerceptionStage(cfg, detector=detector)
        self.choice = choice
        self.selected_at: int | None = None  # the frame the identifier first named a target in
        self._people_before = 0  # people the identifier was given in the frame before

    def step(self, item: InputFrame) -> TrackedFrame:
        """Perception's answer for one frame (its odometry first, then the selection when it is due)."""
        stage, frame = self.stage, item.frame
        for odom in item.odometry:
            stage.handle(keys.ODOM, odom, frame.stamp_ns)
        if self._select_now(item.number):
            stage.handle(keys.SELECT, self.choice.message(frame.stamp_ns), frame.stamp_ns)
        outputs = list(stage.handle(FRAME, frame, frame.stamp_ns))
        target = next(msg for topic, msg in outputs if topic.name == keys.TARGET.name)
        tracked = TrackedFrame(item.number, frame, target, stage.last)
        self._people_before = len(target.people)
        if self.selected_at is None and tracked.state in ("training", "tracking") and target.track_id >= 0:
            self.selected_at = item.number
        return tracked

    def _select_now(self, number: int) -> bool:
        c = self.choice
        if c is None or self.selected_at is not None:
            return False
        return number == c.at or (c.mode == "nearest" and number > c.at and self._people_before > 0)

    def run(self, frames: Iterable[InputFrame]) -> Iterator[TrackedFrame]:
        """Every frame, in order."""
        for item in frames:
            yield self.step(item)
