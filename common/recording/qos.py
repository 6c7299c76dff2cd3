"""QoS profiles as rosbag2 (metadata version 9) writes them, and back.

rosbag2 stores each topic's offered QoS profiles twice: as a YAML list of dicts in
metadata.yaml and as the same YAML text in the MCAP channel's ``offered_qos_profiles``.
Version 9 spells the policies as lower-case names (``keep_last``, ``reliable``); version 8
as numbers. Both are read; version 9 is written.
"""

from __future__ import annotations

from io import StringIO
from typing import Any, Sequence

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from common.errors import BagError


def _time(t: QosTime) -> dict[str, int]:
    return {"sec": int(t.sec), "nsec": int(t.nsec)}


def qos_dicts(profiles: Sequence[Qos]) -> list[dict[str, Any]]:
    """The profiles as metadata.yaml version 9 lists them."""
    return [{"history": q.history.name.lower(), "depth": int(q.depth), "reliability": q.reliability.name.lower(),
             "durability": q.durability.name.lower(), "deadline": _time(q.deadline), "lifespan": _time(q.lifespan),
             "liveliness": q.liveliness.name.lower(), "liveliness_lease_duration": _time(q.liveliness_lease_duration),
             "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)} for q in profiles]


def yaml_text(data: Any) -> str:
    """Block-style YAML of plain data (what rosbag2 writes)."""
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(data, out)
    return out.getvalue()


def qos_text(profiles: Sequence[Qos]) -> str:
    """The profiles as the YAML text of an MCAP channel's ``offered_qos_profiles`` ("" for none)."""
    return yaml_text(qos_dicts(profiles)).strip() if profiles else ""


def _policy(enum: Any, value: Any) -> Any:
    try:
        return enum(value) if isinstance(value, int) else enum[str(value).upper()]
    except (KeyError, ValueError):
        return enum.UNKNOWN


def _qos_time(value: Any) -> QosTime:
    value = value or {}
    return QosTime(int(value.get("sec", 0)), int(value.get("nsec", 0)))


def parse_qos(value: str | list[dict[str, Any]] | None) -> list[Qos]:
    """Profiles from metadata.yaml (a list) or channel metadata (YAML text); BagError when malformed."""
    if not value:
        return []
    try:
        items = YAML(typ="safe").load(value) if isinstance(value, str) else value
        return [Qos(history=_policy(QosHistory, d.get("history")), depth=int(d.get("depth", 0)),
                    reliability=_policy(QosReliability, d.get("reliability")),
                    durability=_policy(QosDurability, d.get("durability")),
                    deadline=_qos_time(d.get("deadline")), lifespan=_qos_time(d.get("lifespan")),
                    liveliness=_policy(QosLiveliness, d.get("liveliness")),
                    liveliness_lease_duration=_qos_time(d.get("liveliness_lease_duration")),
                    avoid_ros_namespace_conventions=bool(d.get("avoid_ros_namespace_conventions", False)))
                for d in items or []]
    except (YAMLError, AttributeError, TypeError, ValueError) as exc:
        raise BagError(f"offered_qos_profiles unreadable: {exc}") from None
