"""The operator's commands from the page, as the messages the robot and perception take.

Each function validates a request body (a dict from JSON) and returns ``(topic, message)``;
a bad request raises :class:`BadCommand` with a sentence for the HTTP 400 reply.
"""

from __future__ import annotations

import math
import time
from typing import Any

from common import keys
from common import messages as m
from common.keys import Topic

# heeler_msgs/SelectTarget.mode, the constants of SelectTarget.msg.
SELECT_MODES = {"pixel": 0, "track": 1, "nearest": 2, "clear": 3}


class BadCommand(ValueError):
    """A request the page (or a script) sent that does not make a command."""


def _int(body: dict[str, Any], name: str, lo: int, hi: int) -> int:
    value = body.get(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadCommand(f"{name} must be a number, got {value!r}")  # JSON NaN and Infinity too
    i = int(round(value))
    if not lo <= i <= hi:
        raise BadCommand(f"{name} = {i} is outside [{lo}, {hi}]")
    return i


def select_target(mode: str, *, u: int = 0, v: int = 0, track_id: int = -1, stamp_ns: int | None = None) -> Any:
    """heeler_msgs/SelectTarget: PIXEL (u, v), TRACK (track_id), NEAREST or CLEAR."""
    return m.msg_class(m.SELECT_TARGET)(header=m.header(stamp_ns if stamp_ns is not None else m.now_ns()),
                                        mode=SELECT_MODES[mode], u=int(u), v=int(v), track_id=int(track_id))


def select_command(body: dict[str, Any]) -> tuple[Topic, Any]:
    """``{"mode": "pixel", "u": .., "v": ..}``, ``{"mode": "track", "track_id": ..}``, nearest or clear."""
    mode = body.get("mode")
    if mode not in SELECT_MODES:
        raise BadCommand(f"mode must be one of {sorted(SELECT_MODES)}, got {mode!r}")
    if mode == "pixel":
        msg = select_target(mode, u=_int(body, "u", 0, 65535), v=_int(body, "v", 0, 65535))
    elif mode == "track":
        msg = select_target(mode, track_id=_int(body, "track_id", 0, 2**31 - 1))
    else:
        msg = select_target(mode)
    return keys.SELECT, msg


def estop_command(body: dict[str, Any]) -> tuple[Topic, Any]:
    """``{"engage": true}`` engages the robot's e-stop latch, ``false`` releases it."""
    engage = body.get("engage")
    if not isinstance(engage, bool):
        raise BadCommand(f"engage must be true or false, got {engage!r}")
    return keys.ESTOP, m.boolean(engage)


def resume_command(body: dict[str, Any]) -> tuple[Topic, Any]:
    """A manual Resume: clears the robot's link-loss stop (docs/network.md), as `heeler drive --resume`."""
    return keys.RESUME, m.resume(m.now_ns(), m.RESUME_MANUAL, time.time_ns())


COMMANDS = {"select": select_command, "estop": estop_command, "resume": resume_command}
