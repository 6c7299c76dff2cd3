"""The identifier's verdict as heeler_msgs/TargetState: the target, and every person with their features."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from common import messages as m
from workstation_side.identifier import Verdict

STATES = {"waiting": 0, "training": 1, "tracking": 2, "lost": 3}
STATE_NAMES = {v: k for k, v in STATES.items()}


def _f(x: float) -> float:
    return float(x) if x is not None else math.nan


def target_state(verdict: Verdict, boxes: np.ndarray, *, stamp_ns: int, frame: int, frame_id: str = "",
                 target_height_m: float = math.nan, selection_epoch: int = 0,
                 predicted: tuple[int, np.ndarray, float] | None = None) -> Any:
    """TargetState of one frame; ``boxes`` are the observation's (the verdict's arrays follow its order).

    ``predicted`` (track id, box, horizontal angle in degrees): the lost target's coasting track."""
    t = m.msg_class
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    people = []
    for k in range(len(verdict.track_ids)):
        f = verdict.features[k]
        people.append(t("heeler_msgs/msg/PersonFeatures")(
            track_id=int(verdict.track_ids[k]), u_min=float(b[k, 0]), v_min=float(b[k, 1]), u_max=float(b[k, 2]),
            v_max=float(b[k, 3]), distance_m=_f(verdict.distance_m[k]), height_m=_f(verdict.height_m[k]),
            angle_h_deg=_f(verdict.angle_h_deg[k]), color=_f(f[0]), height=_f(f[1]), location=_f(f[2]), iou=_f(f[3]),
            score=_f(verdict.scores[k]), is_target=bool(verdict.is_target[k])))
    i = verdict.target_index
    track_id = int(verdict.target_track_id) if verdict.target_track_id is not None else -1
    box = b[i] if i is not None else np.zeros(4)
    angle = math.radians(float(verdict.angle_h_deg[i])) if i is not None else math.nan
    if i is None and predicted is not None:
        track_id, box, angle = int(predicted[0]), np.asarray(predicted[1], dtype=np.float64), math.radians(predicted[2])
    return t(m.TARGET_STATE)(
        header=m.header(stamp_ns, frame_id), frame=int(frame) & 0xFFFFFFFF, state=STATES[verdict.state],
        track_id=track_id, u_min=float(box[0]), v_min=float(box[1]), u_max=float(box[2]), v_max=float(box[3]),
        distance_m=_f(verdict.distance_m[i]) if i is not None else math.nan, angle_rad=angle,
        confidence=float(verdict.confidence), people=people, target_height_m=float(target_height_m),
        frames_lost=int(verdict.frames_lost), selection_epoch=int(selection_epoch),
        predicted=i is None and predicted is not None)


def state_name(msg: Any) -> str:
    """"waiting", "training", "tracking" or "lost" of a TargetState."""
    return STATE_NAMES.get(int(msg.state), "?")


def has_target(msg: Any) -> bool:
    """Whether a TargetState names a target in its frame."""
    return int(msg.track_id) >= 0 and int(msg.state) in (STATES["training"], STATES["tracking"])
