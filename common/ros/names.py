"""rmw_zenoh_cpp's names: data key expressions, graph liveliness tokens, QoS strings, GIDs.

As rmw_zenoh_cpp (ROS 2 Jazzy from 0.2.4, Kilted 0.6) writes them in
``rmw_zenoh_cpp/src/detail/liveliness_utils.cpp``:

* data: ``<domain_id>/<topic without leading/trailing slash>/<DDS type name>/<RIHS01 hash>``,
  e.g. ``0/robot1/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…``;
* graph: ``@ros2_lv/<domain_id>/<session zid>/<node id>/<entity id>/<NN|MP|MS|SS|SC>/<enclave>/
  <namespace>/<node name>[/<topic>/<DDS type name>/<type hash>/<qos>]`` with every ``/`` inside a
  part replaced by ``%`` (so ``/`` and the empty namespace both become ``%``);
* qos: ``reliability:durability:history,depth:deadline s,ns:lifespan s,ns:liveliness,lease s,ns``,
  each field left empty when it is rmw_zenoh's default (reliable, volatile, keep last 42,
  infinite durations, automatic liveliness);
* an entity's GID is XXH3-128 of its liveliness key (low 64 bits, then high 64, little endian).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import xxhash

ADMIN_SPACE = "@ros2_lv"
_SLASH = "%"
DEFAULT_DEPTH = 42  # rmw_zenoh's depth when a profile asks for 0; its default in the QoS string
GID_SIZE = 16  # RMW_GID_STORAGE_SIZE since ROS 2 Iron


class EntityKind(Enum):
    """The entity code of a liveliness token."""

    NODE = "NN"
    PUBLISHER = "MP"
    SUBSCRIPTION = "MS"
    SERVICE = "SS"
    CLIENT = "SC"


class RosNameError(ValueError):
    """A name or key that is not rmw_zenoh's."""


def mangle(name: str) -> str:
    """One liveliness key part: every ``/`` becomes ``%``."""
    return name.replace("/", _SLASH)


def demangle(part: str) -> str:
    return part.replace(_SLASH, "/")


def dds_type_name(typename: str) -> str:
    """``geometry_msgs/msg/Twist`` as the DDS-style name rmw_zenoh puts in keys: ``geometry_msgs::msg::dds_::Twist_``."""
    pkg, kind, name = _split_type(typename)
    return f"{pkg}::{kind}::dds_::{name}_"


def ros_type_name(dds_name: str) -> str:
    """The inverse of :func:`dds_type_name`."""
    parts = dds_name.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_"):
        raise RosNameError(f"{dds_name!r} is not a DDS type name like pkg::msg::dds_::Type_")
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"


def _split_type(typename: str) -> tuple[str, str, str]:
    parts = typename.split("/")
    if len(parts) != 3 or not all(parts):
        raise RosNameError(f"{typename!r} is not a ROS type name like pkg/msg/Type")
    return parts[0], parts[1], parts[2]


def topic_key(domain_id: int, topic: str, typename: str, type_hash: str) -> str:
    """The data key expression of a ROS topic (``/robot1/cmd_vel``) of type ``typename``."""
    return f"{int(domain_id)}/{topic.strip('/')}/{dds_type_name(typename)}/{type_hash}"


@dataclass(frozen=True)
class Qos:
    """The QoS a graph token advertises (only what heeler varies; the rest are rmw_zenoh's defaults)."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = 10

    def keyexpr(self) -> str:
        """The QoS part of a liveliness token."""
        reliability = "" if self.reliable else "2"  # RMW_QOS_POLICY_RELIABILITY_BEST_EFFORT
        durability = "1" if self.transient_local else ""  # RMW_QOS_POLICY_DURABILITY_TRANSIENT_LOCAL
        depth = "" if self.depth == DEFAULT_DEPTH else str(self.depth)
        return f"{reliability}:{durability}:,{depth}:,:,:,,"

    @classmethod
    def parse(cls, text: str) -> "Qos":
        parts = text.split(":")
        if len(parts) != 6 or len(parts[2].split(",")) != 2:
            raise RosNameError(f"{text!r} is not an rmw_zenoh QoS string")
        depth = parts[2].split(",")[1]
        return cls(reliable=parts[0] in ("", "1"), transient_local=parts[1] == "1",
                   depth=int(depth) if depth else DEFAULT_DEPTH)


@dataclass(frozen=True)
class TopicInfo:
    """The topic part of a publisher's or subscription's token."""

    name: str  # the ROS name, /robot1/cmd_vel
    type: str  # the ROS type name, geometry_msgs/msg/Twist
    type_hash: str
    qos: Qos


@dataclass(frozen=True)
class Entity:
    """A node, publisher or subscription as the ROS graph sees it."""

    domain_id: int
    zid: str
    node_id: int
    entity_id: int
    kind: EntityKind
    namespace: str  # the node's namespace, "/robot1" ("/" for none)
    node_name: str
    enclave: str = "/"
    topic: TopicInfo | None = None

    def key(self) -> str:
        """Its liveliness token key."""
        parts = [ADMIN_SPACE, str(self.domain_id), self.zid, str(self.node_id), str(self.entity_id), self.kind.value,
                 mangle(self.enclave), mangle(self.namespace), mangle(self.node_name)]
        if self.topic is not None:
            t = self.topic
            parts += [mangle(t.name), mangle(dds_type_name(t.type)), mangle(t.type_hash), t.qos.keyexpr()]
        return "/".join(parts)

    def gid(self) -> bytes:
        """The GID rmw_zenoh derives from the token key (and sends in every message's attachment)."""
        digest = xxhash.xxh3_128_intdigest(self.key().encode())
        return (digest & (2**64 - 1)).to_bytes(8, "little") + (digest >> 64).to_bytes(8, "little")

    @classmethod
    def parse(cls, key: str) -> "Entity":
        """The entity of a liveliness token key; RosNameError when it is not one."""
        parts = key.split("/")
        if len(parts) < 9 or parts[0] != ADMIN_SPACE or not all(parts):
            raise RosNameError(f"{key!r} is not an rmw_zenoh liveliness token")
        try:
            kind = EntityKind(parts[5])
            domain, node_id, entity_id = int(parts[1]), int(parts[3]), int(parts[4])
        except ValueError as exc:
            raise RosNameError(f"{key!r}: {exc}") from None
        topic = None
        if kind is not EntityKind.NODE:
            if len(parts) != 13:
                raise RosNameError(f"{key!r}: a {kind.name.lower()} token has 13 parts, not {len(parts)}")
            topic = TopicInfo(demangle(parts[9]), ros_type_name(demangle(parts[10])), demangle(parts[11]),
                              Qos.parse(parts[12]))
        return cls(domain, parts[2], node_id, entity_id, kind, demangle(parts[7]), demangle(parts[8]),
                   demangle(parts[6]), topic)

    @property
    def node_fqn(self) -> str:
        """The node's fully qualified name, as ``ros2 node list`` prints it."""
        return f"{self.namespace.rstrip('/')}/{self.node_name}"
