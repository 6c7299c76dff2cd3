"""Helpers of the recording tests: a message of every type, bags written by hand, readers' views."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype

from common import keys
from common import messages as m
from common.recording.bagwriter import BagWriter
from common.recording.topics import offered_qos

_DTYPES = {"bool": np.bool_, "int8": np.int8, "uint8": np.uint8, "byte": np.uint8, "char": np.uint8,
           "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32, "int64": np.int64,
           "uint64": np.uint64, "float32": np.float32, "float64": np.float64}


def example_message(typename: str, seed: int = 0) -> Any:
    """A message of ``typename`` with every field set (sequences of two), values varying with ``seed``."""
    store = m.typestore()
    _consts, fields = store.fielddefs[typename]
    values = {name: _value(nt, detail, seed + i) for i, (name, (nt, detail)) in enumerate(fields)}
    return store.types[typename](**values)


def _value(nt: Nodetype, detail: Any, seed: int) -> Any:
    if nt == Nodetype.NAME:
        return example_message(detail, seed)
    if nt == Nodetype.BASE:
        return _scalar(detail[0], seed)
    (inner_nt, inner), length = detail
    n = length if nt == Nodetype.ARRAY else 2
    if inner_nt == Nodetype.BASE and inner[0] != "string":
        return np.array([_scalar(inner[0], seed + k) for k in range(n)], dtype=_DTYPES[inner[0]])
    return [_value(inner_nt, inner, seed + k) for k in range(n)]


def _scalar(base: str, seed: int) -> Any:
    if base == "string":
        return f"s{seed}"
    if base == "bool":
        return bool(seed % 2)
    if base.startswith("float"):
        return float(seed) + 0.25
    return seed % 100


def to_plain(value: Any, typename: str) -> Any:
    """A message (rosbags' or mcap_ros2's) as nested dicts/lists of Python scalars, to compare across readers."""
    _consts, fields = m.typestore().fielddefs[typename]
    return {name: _plain_field(getattr(value, name), nt, detail) for name, (nt, detail) in fields}


def _plain_field(value: Any, nt: Nodetype, detail: Any) -> Any:
    if nt == Nodetype.NAME:
        return to_plain(value, detail)
    if nt == Nodetype.BASE:
        value = value.item() if isinstance(value, np.generic) else value
        return "nan" if isinstance(value, float) and math.isnan(value) else value  # NaN != NaN
    (inner_nt, inner), _length = detail
    return [_plain_field(v, inner_nt, inner) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]


def every_topic_message(namespace: str = "robot1", seed: int = 0) -> list[tuple[str, str, bytes]]:
    """(ROS name, type, CDR bytes) of one example message of every topic of the table."""
    return [(t.ros_name(namespace), t.type, m.encode(example_message(t.type, seed))) for t in keys.TOPICS]


def write_bag(path: Path, messages: list[tuple[str, str, int, bytes, int | None, int]], *,
              flush_every: int = 0, **writer_kwargs: Any) -> list[int]:
    """Write ``(ros name, type, log_ns, data, publish_ns, sequence)`` rows; returns the file size after each flush."""
    writer = BagWriter(path, **writer_kwargs)
    writer.open()
    conns: dict[str, Any] = {}
    flushed: list[int] = []
    for i, (name, typename, log_ns, data, publish_ns, sequence) in enumerate(messages):
        if name not in conns:
            topic = next((t for t in keys.TOPICS if t.ros_name("robot1") == name), keys.STATUS)
            conns[name] = writer.add_topic(name, typename, qos=[offered_qos(topic)])
        writer.write_message(conns[name], log_ns, data, publish_ns=publish_ns, sequence=sequence)
        if flush_every and (i + 1) % flush_every == 0:
            writer.flush()
            flushed.append(writer.size)
    writer.close()
    return flushed
