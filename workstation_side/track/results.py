"""``heeler track --jsonl``: one heeler_msgs/TargetState a line, every field of the message as JSON.

Each line is the message as perception published it (``header``, ``state``, ``track_id``, the box,
``distance_m``, ``angle_rad``, ``confidence``, ``people`` with every person's box, features and score, …),
plus ``input_frame`` (1-based, the input's own numbering, as ``--select …@FRAME`` and ``--gt`` use) and
``state_name``. JSON has no NaN: unknown numbers are ``null``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import IO, Any

import numpy as np

from workstation_side.perception.messages import state_name


def as_json(value: Any) -> Any:
    """A ROS message (a rosbags dataclass) as plain JSON values, recursively; NaN and infinity as None.

    Constants (upper-case names, which ROS keeps for them) and rosbags' ``__msgtype__`` are left out."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: as_json(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith("__") and not f.name.isupper()}
    if isinstance(value, np.ndarray):
        return [as_json(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [as_json(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def target_line(number: int, target: Any) -> str:
    """One line of the JSONL file: the TargetState of input frame ``number``."""
    return json.dumps({"input_frame": number, "state_name": state_name(target), **as_json(target)},
                      separators=(",", ":"))


class JsonlOut:
    """The JSONL file, written line by line (a run stopped early keeps the frames it did)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[str] = self.path.open("w")
        self.lines = 0

    def write(self, number: int, target: Any) -> None:
        self._file.write(target_line(number, target) + "\n")
        self.lines += 1

    def close(self) -> None:
        self._file.close()
