"""Rate limits on a commanded value, shared by the robot's safety layer and the follow controller."""

from __future__ import annotations


def approach(current: float, target: float, max_step: float) -> float:
    """Move ``current`` towards ``target`` by at most ``max_step``."""
    if target > current:
        return min(target, current + max_step)
    return max(target, current - max_step)


def ramp(current: float, target: float, up: float, down: float) -> float:
    """Move ``current`` towards ``target``: by at most ``up`` while speeding up, ``down`` while slowing down."""
    speeding_up = abs(target) > abs(current) and (current == 0.0 or (target > 0) == (current > 0))
    return approach(current, target, up if speeding_up else down)
