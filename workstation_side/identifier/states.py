"""The identifier's state machine: one small class per state; ``update()`` returns the next state.

waiting  → (operator selects) → training → tracking ⇄ lost → ... ; ``clear()`` → waiting.
A state decides who the target is in a frame by calling the identifier's decision helpers
(``confirm``, ``switch_to``, ...) and says which state comes next.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from workstation_side.identifier.features import COLOR

if TYPE_CHECKING:
    from workstation_side.identifier.identifier import Frame, TargetIdentifier


class State:
    name = "?"

    def update(self, ident: "TargetIdentifier", frame: "Frame") -> "State":
        raise NotImplementedError


class Waiting(State):
    """No target selected: nothing is decided or learnt."""

    name = "waiting"

    def update(self, ident: "TargetIdentifier", frame: "Frame") -> State:
        return self


class Training(State):
    """Just after selection: the operator's track is the target, every frame is learnt from."""

    name = "training"

    def __init__(self, frames: int) -> None:
        self.remaining = frames

    def update(self, ident: "TargetIdentifier", frame: "Frame") -> State:
        i = frame.index_of(ident.memory.track_id)
        if i is None:
            return Lost().update(ident, frame)
        ident.confirm(frame, i, trusted=True)
        self.remaining -= 1
        return self if self.remaining > 0 else Tracking()


class Tracking(State):
    """The target's track is followed; a wrong pick is reverted on windowed height evidence; a track whose
    distance jumps farther than a person moves in a frame is no longer the target's."""

    name = "tracking"

    def __init__(self) -> None:
        self.doubt = 0  # consecutive frames the classifier did not believe the followed track
        self.other_shirt = 0.0  # nominal frames the followed track, clear of others, wore another color

    def update(self, ident: "TargetIdentifier", frame: "Frame") -> State:
        i = frame.index_of(ident.memory.track_id)
        if i is not None and not ident.reachable(float(frame.meas.distance_m[i]), ident.clock.scale):
            i = None  # the track jumped in depth: the tracker moved its id onto someone else (a crosser in front)
        if i is not None and self._wears_another_color(ident, frame, i):
            # The tracker moved its id onto someone in another shirt (a crosser at the same depth): not taken
            # back at once as the target's own track coming back, its streak (the target's) starts again.
            ident.handed_over(frame, i)
            i = None
        if i is None:
            ident.newcomers_unproven(frame)
            return Lost().update(ident, frame)
        better = ident.correction_candidate(frame, i)
        if better is None and frame.scores[i] < ident.cfg.accept_score:
            better = ident.takeover_candidate(frame, i)
            self.doubt = 0 if better is not None else self.doubt + 1
            if better is None and self.doubt >= ident.cfg.reid_frames:
                ident.memory.missed(ident.clock.scale)
                ident.newcomers_unproven(frame)
                return Lost()
        else:
            self.doubt = 0
        if better is not None:
            ident.switch_to(frame, better)
            return self
        ident.confirm(frame, i, trusted=False)
        return self

    def _wears_another_color(self, ident: "TargetIdentifier", frame: "Frame", i: int) -> bool:
        """The followed track's color has not matched the target's, with no other box over it (whose
        shirt would be in its ROI), for ``color_veto_frames``."""
        cfg = ident.cfg
        f1 = float(frame.features[i, COLOR])
        if cfg.color_veto <= 0 or not np.isfinite(f1) or frame.overlap[i] > cfg.overlap_ambiguous:
            return False  # no color to tell, or someone else's shirt may be in the ROI: no evidence either way
        self.other_shirt = self.other_shirt + ident.clock.scale if f1 < cfg.color_veto else 0.0
        return self.other_shirt >= cfg.color_veto_frames


class Lost(State):
    """The target is not in view: re-identify it from the learnt model and its predicted state."""

    name = "lost"

    def update(self, ident: "TargetIdentifier", frame: "Frame") -> State:
        # Every frame without a confirmed target counts, its own track in view or not: the reference
        # (angle slack, IoU box) must move on while the classifier doubts that track, or a stale box
        # and angle would keep it from ever being taken back.
        if frame.frame_no != ident.last_missed_frame:
            ident.memory.missed(ident.clock.scale)
            ident.last_missed_frame = frame.frame_no
        k = ident.reidentify(frame)
        if k is None:
            return self
        ident.switch_to(frame, k)
        return Tracking()
