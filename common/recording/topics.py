"""Which keys a recording holds, under which ROS name and type, with which ROS 2 QoS.

A key under the robot's namespace is recorded when its type is known: from the topic
table (:data:`common.keys.TOPICS`) or from ``[recording] types`` (``name=pkg/msg/Type``).
Any other key is skipped, since bytes whose type is unknown cannot be given a schema.
Keys are those of ``[ros] keys`` (a :class:`common.keys.KeyStyle`); the bag holds ROS names.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Iterable

import zenoh
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from common import keys
from common import messages as m
from common.errors import ConfigError
from common.keys import BridgeKeys, Delivery, KeyStyle, Topic

# Topics whose last message is kept for late joiners (ROS: transient local).
LATCHED: tuple[Topic, ...] = tuple(t for t in keys.TOPICS if t.latched)
# Latched topics published once, not with a stream: a recorder that starts later asks for them.
FETCHED: tuple[Topic, ...] = (keys.TF_STATIC,)

_ZERO = QosTime(0, 0)


def offered_qos(topic: Topic) -> Qos:
    """The ROS 2 QoS a rosbag2 player should offer for ``topic`` (mirrors its Zenoh delivery)."""
    best_effort = topic.delivery is Delivery.IMAGE
    latched = topic.latched
    return Qos(history=QosHistory.KEEP_LAST, depth=1 if best_effort or latched else 10,
               reliability=QosReliability.BEST_EFFORT if best_effort else QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               deadline=_ZERO, lifespan=_ZERO, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=_ZERO, avoid_ros_namespace_conventions=False)


def parse_types(entries: Iterable[str], *, source: str = "recording.types") -> dict[str, str]:
    """``["name=pkg/msg/Type", ...]`` as {relative name: type}; ConfigError for a malformed or unknown one."""
    known = m.typestore().fielddefs
    out: dict[str, str] = {}
    for entry in entries:
        name, sep, typename = entry.partition("=")
        name, typename = name.strip().strip("/"), typename.strip()
        if not sep or not name or not typename:
            raise ConfigError(source, entry, 'expected "name=pkg/msg/Type"')
        if typename not in known:
            raise ConfigError(source, entry, f"unknown message type {typename!r}")
        out[name] = typename
    return out


def key_patterns(style: KeyStyle, namespace: str, patterns: Iterable[str]) -> list[str]:
    """Key expressions of ``patterns`` (relative to the namespace; a leading "/" makes one absolute)."""
    return [style.pattern("" if p.startswith("/") else namespace, p.lstrip("/")) for p in patterns]


def overlapping(patterns: list[str]) -> tuple[str, str] | None:
    """Two key expressions that intersect, or None (overlapping subscriptions would record twice)."""
    exprs = [zenoh.KeyExpr(p) for p in patterns]
    for i, a in enumerate(exprs):
        for b in exprs[i + 1:]:
            if a.intersects(b):
                return str(a), str(b)
    return None


class KeyFilter:
    """Whether a key matches any of some key expressions (and none of others)."""

    def __init__(self, include: Iterable[str], exclude: Iterable[str] = ()) -> None:
        self._include = [zenoh.KeyExpr(p) for p in include]
        self._exclude = [zenoh.KeyExpr(p) for p in exclude]

    def __call__(self, key_expr: str) -> bool:
        k = zenoh.KeyExpr(key_expr)
        return any(p.includes(k) for p in self._include) and not any(p.includes(k) for p in self._exclude)


@dataclass(frozen=True)
class RecordedTopic:
    """A key as it is stored: its ROS name, its type and the heeler topic it is (delivery, QoS)."""

    key: str
    topic: Topic
    namespace: str

    @property
    def ros_name(self) -> str:
        return self.topic.ros_name(self.namespace)

    @property
    def type(self) -> str:
        return self.topic.type


class TopicResolver:
    """Maps keys of a robot's namespace (or several: ``also``) to :class:`RecordedTopic`; None for a key
    whose type is unknown. Replay resolves ROS names of the first namespace."""

    def __init__(self, namespace: str, extra_types: dict[str, str] | None = None, *,
                 style: KeyStyle = BridgeKeys(), also: tuple[str, ...] = ()) -> None:
        self.namespace = namespace
        self.namespaces = (namespace, *[n for n in also if n != namespace])
        self.style = style
        self._by_name = {t.name: t for t in keys.TOPICS if t.delivery is not Delivery.LOCAL}
        for name, typename in (extra_types or {}).items():
            self._by_name.setdefault(name, Topic(name, typename, Delivery.STATE, "recorded ([recording] types)"))
        self._cache: dict[str, RecordedTopic | None] = {}

    def resolve(self, key_expr: str) -> RecordedTopic | None:
        if key_expr not in self._cache:
            self._cache[key_expr] = self._resolve(key_expr)
        return self._cache[key_expr]

    def _resolve(self, key_expr: str) -> RecordedTopic | None:
        for namespace in self.namespaces:
            try:
                name = self.style.topic_name(namespace, key_expr)
            except ValueError:
                continue
            topic = self._by_name.get(name)
            return RecordedTopic(key_expr, topic, namespace) if topic is not None else None
        return None

    def for_replay(self, ros_name: str, typename: str) -> Topic:
        """The topic to publish a recorded ROS name as (its own delivery, or STATE for unknown ones)."""
        try:
            topic = self._by_name.get(keys.split_key(self.namespace, ros_name.lstrip("/")))
        except ValueError:
            topic = None
        if topic is not None and topic.type == typename:
            return topic
        return Topic(ros_name.lstrip("/"), typename, Delivery.STATE, "replayed")


def lockstep_topic(topic: Topic) -> Topic:
    """``topic`` delivered reliably, blocking and at one priority, so a replay keeps every message in order."""
    return dataclasses.replace(topic, delivery=Delivery.CONTROL)
