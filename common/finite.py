"""Which floats of a wire message must be numbers: a payload that breaks this is bad input.

A NaN or an infinity that a consumer takes for a speed, a pose or a box turns into motion (Python's
``max(-m, min(m, nan))`` is ``+m``) or poisons a filter for good. So :func:`message_problem` is
checked right after a payload decodes, and a message that fails it is counted and dropped like one
that does not decode. Fields whose meaning includes "unknown" (a TargetState's ``distance_m`` is NaN
when there is no depth) may be NaN but never ±inf. LaserScan ranges follow REP 117 (±inf and NaN
are readings) and are not checked; its geometry (angles, range limits) must be finite.
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import Any, Callable

from common import messages as m

_VECTORS = tuple(f"{v}.{c}" for v in ("linear", "angular") for c in "xyz")
_TWIST = _VECTORS
_ODOMETRY = (tuple(f"pose.pose.position.{c}" for c in "xyz") + tuple(f"pose.pose.orientation.{c}" for c in "xyzw")
             + tuple(f"twist.twist.{p}" for p in _VECTORS))
_BOX = ("u_min", "v_min", "u_max", "v_max")
_TARGET_UNKNOWN_OK = ("distance_m", "angle_rad", "confidence", "target_height_m")
_PERSON_UNKNOWN_OK = ("distance_m", "height_m", "angle_h_deg", "color", "height", "location", "iou", "score")
_DETECTION = ("bbox.center.position.x", "bbox.center.position.y", "bbox.center.theta", "bbox.size_x", "bbox.size_y")
_SIM_TRUTH = ("robot_x", "robot_y", "robot_yaw")
SELECT_MODES = (0, 1, 2, 3)  # heeler_msgs/SelectTarget PIXEL, TRACK, NEAREST, CLEAR


def _first_bad(msg: Any, fields: tuple[str, ...], *, nan_ok: bool = False, where: str = "") -> str | None:
    for name in fields:
        value = float(attrgetter(name)(msg))
        if not math.isfinite(value) and not (nan_ok and math.isnan(value)):
            allowed = "finite or NaN (unknown)" if nan_ok else "finite"
            return f"{where}{name} = {value} (must be {allowed})"
    return None


def _twist(msg: Any) -> str | None:
    return _first_bad(msg, _TWIST)


def _odometry(msg: Any) -> str | None:
    return _first_bad(msg, _ODOMETRY)


def _target(msg: Any) -> str | None:
    bad = _first_bad(msg, _BOX) or _first_bad(msg, _TARGET_UNKNOWN_OK, nan_ok=True)
    for i, p in enumerate(msg.people):
        bad = bad or _first_bad(p, _BOX, where=f"people[{i}].") or \
            _first_bad(p, _PERSON_UNKNOWN_OK, nan_ok=True, where=f"people[{i}].")
    return bad


def _select(msg: Any) -> str | None:
    if int(msg.mode) not in SELECT_MODES:
        return f"mode = {int(msg.mode)} (must be one of {', '.join(map(str, SELECT_MODES))})"
    return None


def _detections(msg: Any) -> str | None:
    for i, d in enumerate(msg.detections):
        bad = _first_bad(d, _DETECTION, where=f"detections[{i}].")
        if bad:
            return bad
    return None


def _sim_truth(msg: Any) -> str | None:
    bad = _first_bad(msg, _SIM_TRUTH)
    for i, p in enumerate(msg.people):
        bad = bad or _first_bad(p, _BOX, where=f"people[{i}].")
    return bad


def scan_problem(scan: Any) -> str | None:
    """Why a LaserScan's geometry cannot be used (angles or range limits not finite, range_min < 0), or None.

    ``range_max`` may be +inf (no upper limit); the ranges themselves are REP 117 readings and not checked."""
    for name in ("angle_min", "angle_increment", "range_min"):
        value = float(getattr(scan, name))
        if not math.isfinite(value):
            return f"LaserScan {name} = {value} is not finite"
    range_min, range_max = float(scan.range_min), float(scan.range_max)
    if range_min < 0.0:
        return f"LaserScan range_min = {range_min} is negative"
    if not range_max >= range_min:  # NaN too
        return f"LaserScan range_max = {range_max} is not a number at least range_min = {range_min}"
    return None


_CHECKS: dict[str, Callable[[Any], str | None]] = {
    m.TWIST: _twist, m.ODOMETRY: _odometry, m.TARGET_STATE: _target, m.SELECT_TARGET: _select,
    m.DETECTION2D_ARRAY: _detections, m.SIM_TRUTH: _sim_truth, m.LASER_SCAN: scan_problem,
}


def message_problem(msg: Any, typename: str) -> str | None:
    """Why a decoded message of ``typename`` must not be used (a field that must be a number is not), or None."""
    check = _CHECKS.get(typename)
    return None if check is None else check(msg)
