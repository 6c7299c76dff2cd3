"""What the page is sent: heeler's messages as small JSON-ready dicts, and JPEG views.

Pure functions, one per message type. JSON has no NaN or infinity (the browser's
``JSON.parse`` refuses them), so unknown numbers become ``None``.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from common import messages as m
from common.errors import CodecError
from workstation_side.detection.messages import detections_from_message

# heeler_msgs/TargetState.state, in the order of its constants.
TARGET_STATES = ("WAITING", "TRAINING", "TRACKING", "LOST")


def finite(x: float, digits: int = 3) -> float | None:
    """``x`` rounded, or None when it is NaN or infinite."""
    x = float(x)
    return round(x, digits) if math.isfinite(x) else None


def ns_to_ms(ns: int) -> float:
    """Nanoseconds since the epoch as float ms, exact to the µs (a float64 holds µs of today exactly)."""
    return ns // 1000 / 1000.0


def stamp_ms(header: Any) -> float:
    """A message header's stamp in ms since the epoch (the page's clock for latency)."""
    return ns_to_ms(m.stamp_ns(header.stamp))


def _box(u_min: float, v_min: float, u_max: float, v_max: float) -> list[float] | None:
    box = [float(u_min), float(v_min), float(u_max), float(v_max)]
    if not all(math.isfinite(b) for b in box) or box[2] <= box[0] or box[3] <= box[1]:
        return None
    return [round(b, 1) for b in box]


def target_view(msg: Any) -> dict[str, Any]:
    """heeler_msgs/TargetState: the identifier's state, the target and every person's features."""
    people = [{
        "track_id": int(p.track_id), "box": _box(p.u_min, p.v_min, p.u_max, p.v_max),
        "distance_m": finite(p.distance_m), "height_m": finite(p.height_m), "angle_h_deg": finite(p.angle_h_deg, 1),
        "color": finite(p.color), "height": finite(p.height), "location": finite(p.location), "iou": finite(p.iou),
        "score": finite(p.score), "is_target": bool(p.is_target),
    } for p in msg.people]
    state = int(msg.state)
    return {"stamp_ms": stamp_ms(msg.header), "frame": int(msg.frame),
            "state": TARGET_STATES[state] if 0 <= state < len(TARGET_STATES) else f"state {state}",
            "track_id": int(msg.track_id), "box": _box(msg.u_min, msg.v_min, msg.u_max, msg.v_max),
            "distance_m": finite(msg.distance_m), "angle_deg": finite(math.degrees(msg.angle_rad), 1),
            "confidence": finite(msg.confidence), "people": people}


def detections_view(msg: Any) -> dict[str, Any]:
    """vision_msgs/Detection2DArray: boxes, scores and track ids (None where no track took a box)."""
    dets, ids = detections_from_message(msg)
    return {"stamp_ms": stamp_ms(msg.header),
            "boxes": [{"box": _box(*b), "score": finite(s), "track_id": int(i) if i.lstrip("-").isdigit() else None}
                      for b, s, i in zip(dets.boxes, dets.scores, ids)]}


def status_view(msg: Any, received_ms: float) -> dict[str, dict[str, Any]]:
    """diagnostic_msgs/DiagnosticArray: one entry per status name, stamped with when it arrived here."""
    return {s.name: {"level": int(s.level), "message": s.message, "values": m.status_values(s),
                     "received_ms": received_ms} for s in msg.status}


def scan_view(msg: Any) -> dict[str, Any]:
    """sensor_msgs/LaserScan: the beams for a top view (None: no return)."""
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    ok = np.isfinite(ranges) & (ranges >= msg.range_min) & (ranges <= msg.range_max)
    rounded = np.round(ranges, 3)
    return {"stamp_ms": stamp_ms(msg.header), "frame_id": msg.header.frame_id, "angle_min": float(msg.angle_min),
            "angle_increment": float(msg.angle_increment), "range_max": finite(msg.range_max),
            "ranges": [float(r) if good else None for r, good in zip(rounded, ok)]}


def odom_view(msg: Any) -> dict[str, Any]:
    """nav_msgs/Odometry: planar pose and speeds."""
    p = msg.pose.pose
    t = msg.twist.twist
    return {"stamp_ms": stamp_ms(msg.header), "x": finite(p.position.x), "y": finite(p.position.y),
            "yaw_deg": finite(math.degrees(m.yaw_of(p.orientation)), 1), "vx": finite(t.linear.x),
            "wz": finite(t.angular.z)}


def encode_jpeg(bgr: np.ndarray, *, quality: int, scale: float = 1.0) -> bytes:
    """JPEG bytes of a BGR image, resized by ``scale`` first (area filter)."""
    if scale != 1.0:
        bgr = cv2.resize(bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise CodecError("JPEG encoding failed")
    return buf.tobytes()
