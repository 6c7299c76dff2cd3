"""The identifier's state machine: one small class per state; ``update()`` returns the next state.

waiting  → (operator selects) → training → tracking ⇄ lost → ... ; ``clear()`` → waiting.
A state sees the identifier only through :class:`Context`: the target's memory, the mode's rules, and
three actions (this person is the target; the target is now this person; the target is not confirmed in
this frame). Waiting, Training and Lost are the same in every mode (Lost asks the mode's ``rules.find``);
each mode brings its Tracking.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from common.config.identifier import IdentifierSection
    from workstation_side.identifier.frame import Frame
    from workstation_side.identifier.memory import TargetMemory


class Context(Protocol):
    """What a state may use of the identifier."""

    @property
    def cfg(self) -> "IdentifierSection": ...

    @property
    def memory(self) -> "TargetMemory": ...

    @property
    def rules(self) -> Any: ...  # the mode's decision functions

    @property
    def frame_scale(self) -> float: ...  # nominal (30 fps) frames per real frame

    def confirm(self, frame: "Frame", i: int, *, trusted: bool) -> None: ...

    def switch_to(self, frame: "Frame", i: int) -> None: ...

    def missed(self, frame: "Frame") -> None: ...  # counted once per frame, however often it is said

    def tracking(self) -> "State": ...

    def lost(self) -> "State": ...


class State:
    name = "?"

    def update(self, ctx: Context, frame: "Frame") -> "State":
        raise NotImplementedError


class Waiting(State):
    """No target selected: nothing is decided or learnt."""

    name = "waiting"

    def update(self, ctx: Context, frame: "Frame") -> State:
        return self


class Training(State):
    """Just after selection: the operator's track is the target, every frame is learnt from."""

    name = "training"

    def __init__(self, frames: int) -> None:
        self.remaining = frames

    def update(self, ctx: Context, frame: "Frame") -> State:
        i = frame.index_of(ctx.memory.track_id)
        if i is None or not frame.visible[i]:
            return ctx.lost().update(ctx, frame)
        ctx.confirm(frame, i, trusted=True)
        self.remaining -= 1
        return self if self.remaining > 0 else ctx.tracking()


class Lost(State):
    """The target is not in view (hidden, out of view, or its track gone): find it again, or name nobody.

    Every frame without a confirmed target counts, its own track in view or not: what the mode predicts of
    the hidden target (where it may be by now) must move on while that track is doubted."""

    name = "lost"

    def update(self, ctx: Context, frame: "Frame") -> State:
        ctx.missed(frame)
        k = ctx.rules.find(frame, ctx.memory)
        if k is None:
            return self
        ctx.switch_to(frame, k)
        return ctx.tracking()
