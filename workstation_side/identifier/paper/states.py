"""The paper mode's Tracking (its Waiting, Training and Lost are the shared ones)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from workstation_side.identifier.states import Context, State

if TYPE_CHECKING:
    from workstation_side.identifier.frame import Frame


class Tracking(State):
    """The target's track is followed; a wrong pick is reverted on windowed height evidence; a track whose
    distance jumps farther than a person moves in a frame, or that wears another shirt, is no longer the
    target's."""

    name = "tracking"

    def __init__(self) -> None:
        self.doubt = 0  # consecutive frames the classifier did not believe the followed track
        self.other_shirt = 0.0  # nominal frames the followed track, clear of others, wore another color

    def update(self, ctx: Context, frame: "Frame") -> State:
        rules, memory, scale = ctx.rules, ctx.memory, ctx.frame_scale
        i = frame.index_of(memory.track_id)
        if i is not None and not rules.reachable(memory, float(frame.meas.distance_m[i]), scale):
            i = None  # the track jumped in depth: the tracker moved its id onto someone else (a crosser in front)
        if i is not None:
            self.other_shirt = rules.wears_another_color(frame, i, scale, self.other_shirt)
            if ctx.cfg.color_veto > 0 and self.other_shirt >= ctx.cfg.color_veto_frames:
                # The tracker moved its id onto someone in another shirt (a crosser at the same depth): not taken
                # back at once as the target's own track coming back, its streak (the target's) starts again.
                rules.handed_over(frame, memory, i)
                i = None
        if i is None:
            rules.newcomers_unproven(frame, memory, scale)
            return ctx.lost().update(ctx, frame)
        better = rules.correction_candidate(frame, memory, i)
        if better is None and frame.scores[i] < ctx.cfg.accept_score:
            better = rules.takeover_candidate(frame, memory, i)
            self.doubt = 0 if better is not None else self.doubt + 1
            if better is None and self.doubt >= ctx.cfg.reid_frames:
                ctx.missed(frame)
                rules.newcomers_unproven(frame, memory, scale)
                return ctx.lost()
        else:
            self.doubt = 0
        if better is not None:
            ctx.switch_to(frame, better)
            return self
        ctx.confirm(frame, i, trusted=False)
        return self

