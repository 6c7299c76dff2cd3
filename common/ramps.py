"""Rate limits and clamps on a commanded value, shared by the robot's safety layer, the bases and the
follow controller.

Finite or nothing: a non-finite value means "no valid command", so it is read as 0 (stop), never
passed on. Python's ``min``/``max`` keep their first argument when a comparison with NaN is False, so
``max(-m, min(m, nan))`` is ``+m`` (full speed); every function here is written so that cannot happen.
"""

from __future__ import annotations

import math


def finite_or_zero(value: float) -> float:
    """``value`` when it is a finite number, else 0.0 (NaN and ±inf are no command)."""
    return value if math.isfinite(value) else 0.0


def clamp(value: float, limit: float) -> float:
    """``value`` limited to [-limit, limit]; a non-finite value is 0.0 (not ±limit)."""
    if not math.isfinite(value):
        return 0.0
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value


def approach(current: float, target: float, max_step: float) -> float:
    """Move ``current`` towards ``target`` by at most ``max_step``.

    A non-finite target or current counts as 0 (go to a stop); a NaN or negative step moves nothing.
    """
    current, target = finite_or_zero(current), finite_or_zero(target)
    if not max_step >= 0.0:  # NaN or negative: no step
        return current
    if target > current:
        return min(target, current + max_step)
    return max(target, current - max_step)


def ramp(current: float, target: float, up: float, down: float) -> float:
    """Move ``current`` towards ``target``: by at most ``up`` while speeding up, ``down`` while slowing down.

    A non-finite target counts as 0, so it is always slowing down.
    """
    current, target = finite_or_zero(current), finite_or_zero(target)
    speeding_up = abs(target) > abs(current) and (current == 0.0 or (target > 0) == (current > 0))
    return approach(current, target, up if speeding_up else down)
