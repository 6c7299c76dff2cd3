"""The identity mode's Tracking (its Waiting, Training and Lost are the shared ones)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from workstation_side.identifier.states import Context, State

if TYPE_CHECKING:
    from workstation_side.identifier.frame import Frame


class Tracking(State):
    """The target's track is detected: it is the target (continuity), unless its looks refute it (the tracker
    gave it to someone else)."""

    name = "tracking"

    def update(self, ctx: Context, frame: "Frame") -> State:
        rules, memory = ctx.rules, ctx.memory
        i = rules.followed(frame, memory)
        if i is not None and rules.refuted(frame, memory, i):
            rules.refute(frame, memory, i)
            i = None
        if i is None:
            return ctx.lost().update(ctx, frame)
        ctx.confirm(frame, i, trusted=False)
        return self

