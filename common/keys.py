"""Topics and their Zenoh key expressions.

:data:`TOPICS` is the one table of every topic heeler uses — type, delivery class, whether
it is latched and who talks to whom — from which the README's topic table is generated.
A :class:`KeyStyle` turns a topic of a robot into a key expression ([ros] keys):

* :class:`BridgeKeys` (the default) follows zenoh-bridge-ros2dds: the ROS topic name without
  its leading slash, so ``/robot1/cmd_vel`` is the key ``robot1/cmd_vel``;
* :class:`RmwZenohKeys` follows rmw_zenoh_cpp: ``<domain_id>/robot1/cmd_vel/<DDS type>/<type hash>``
  (:mod:`common.ros.names`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from enum import Enum
from typing import Protocol

from common import messages as m
from common.ros import names


class Delivery(Enum):
    """How a topic is delivered; each maps to Zenoh QoS in :mod:`common.transport`."""

    IMAGE = "image"  # best effort, drop under congestion, subscriber keeps only the latest
    CONTROL = "control"  # reliable, congestion control BLOCK, real-time priority, express
    STATE = "state"  # reliable, drop under congestion, interactive priority
    BULK = "bulk"  # diagnostics and the like: background priority, drop under congestion
    LOCAL = "local"  # never leaves the process (decoded frames between local stages)


@dataclass(frozen=True)
class Topic:
    """One topic: name relative to the robot namespace, ROS type, delivery, and its flow."""

    name: str
    type: str
    delivery: Delivery
    flow: str
    latched: bool = False  # the last message is kept for late joiners (ROS: transient local, depth 1)

    def key(self, namespace: str) -> str:
        """The Zenoh key expression of this topic for a robot."""
        return key(namespace, self.name)

    def ros_name(self, namespace: str) -> str:
        """The ROS 2 topic name, e.g. ``/robot1/cmd_vel``."""
        return "/" + key(namespace, self.name)


COLOR = Topic("camera/color/image_raw/compressed", m.COMPRESSED_IMAGE, Delivery.IMAGE, "robot → perception")
DEPTH = Topic("camera/depth/image_raw/compressedDepth", m.COMPRESSED_IMAGE, Delivery.IMAGE, "robot → perception")
CAMERA_INFO = Topic("camera/color/camera_info", m.CAMERA_INFO, Delivery.STATE,
                    "robot → all, with every colour image at its stamp (latched)", latched=True)
DEPTH_CAMERA_INFO = Topic("camera/depth/camera_info", m.CAMERA_INFO, Delivery.STATE,
                          "robot → all, with every depth image at its stamp (latched)", latched=True)
SCAN = Topic("scan", m.LASER_SCAN, Delivery.STATE, "robot → safety, control (search), ui, recorder")
ODOM = Topic("odom", m.ODOMETRY, Delivery.STATE, "robot → control, ui")
TF = Topic("tf", m.TF_MESSAGE, Delivery.STATE, "robot → all: odom → base_link at the odometry rate")
TF_STATIC = Topic("tf_static", m.TF_MESSAGE, Delivery.STATE,
                  "robot → all: base_link → laser, camera_link, optical frames (latched)", latched=True)
DETECTIONS = Topic("detections", m.DETECTION2D_ARRAY, Delivery.STATE, "perception → ui, recorder")
TARGET = Topic("target", m.TARGET_STATE, Delivery.CONTROL, "perception → control, ui")
SELECT = Topic("target/select", m.SELECT_TARGET, Delivery.CONTROL, "ui/CLI → perception")
CMD_VEL = Topic("cmd_vel", m.TWIST, Delivery.CONTROL, "control → safety")
ESTOP = Topic("estop", m.BOOL, Delivery.CONTROL, "ui/joystick → safety")
STATUS = Topic("status", m.DIAGNOSTIC_ARRAY, Delivery.BULK, "every process, 1 Hz")
SIM_TRUTH = Topic("sim/truth", m.SIM_TRUTH, Delivery.STATE, "sim → oracle detector, evaluator")
RESUME = Topic("resume", m.RESUME, Delivery.CONTROL, "perception (re-selected/re-confirmed) → safety")
# Lockstep replay: the consumer's header.stamp is that of the last frame all its stages finished.
REPLAY_ACK = Topic("replay/ack", m.HEADER, Delivery.CONTROL, "lockstep consumer → replayer")

TOPICS: tuple[Topic, ...] = (COLOR, DEPTH, CAMERA_INFO, DEPTH_CAMERA_INFO, SCAN, ODOM, TF, TF_STATIC, DETECTIONS,
                             TARGET, SELECT, CMD_VEL, ESTOP, STATUS, SIM_TRUTH, RESUME, REPLAY_ACK)

# Liveliness tokens (not topics: nothing is published there): <ns>/alive/<role>/<process id>.
ALIVE = "alive"


def key(namespace: str, name: str) -> str:
    """Join a robot namespace and a relative topic name into a key expression."""
    ns = namespace.strip("/")
    return f"{ns}/{name.lstrip('/')}" if ns else name.lstrip("/")


def topic_by_name(name: str) -> Topic:
    """The topic whose relative name is ``name``; KeyError otherwise."""
    for t in TOPICS:
        if t.name == name:
            return t
    raise KeyError(name)


def split_key(namespace: str, key_expr: str) -> str:
    """The relative topic name of a key under ``namespace``; ValueError if it is elsewhere."""
    prefix = namespace.strip("/") + "/"
    if not key_expr.startswith(prefix):
        raise ValueError(f"key {key_expr!r} is not under namespace {namespace!r}")
    return key_expr[len(prefix):]


def alive_key(namespace: str, role: str, instance: str) -> str:
    """Liveliness token key of one process of a robot."""
    return key(namespace, f"{ALIVE}/{role}/{instance}")


class KeyStyle(Protocol):
    """How topics of a robot become key expressions, and back."""

    def ros_key(self, ros_name: str, typename: str) -> str:
        """The key expression of the ROS topic ``ros_name`` (``/robot1/cmd_vel``) of type ``typename``."""
        ...

    def pattern(self, namespace: str, relative: str) -> str:
        """The key expression of every topic whose relative name matches ``relative`` ("**", "camera/**", "scan")."""
        ...

    def topic_name(self, namespace: str, key_expr: str) -> str:
        """The relative topic name of a data key of the robot; ValueError if it is not one."""
        ...


def topic_key(style: KeyStyle, namespace: str, topic: Topic) -> str:
    """The key expression of ``topic`` of the robot ``namespace`` in ``style``."""
    return style.ros_key(topic.ros_name(namespace), topic.type)


class BridgeKeys:
    """zenoh-bridge-ros2dds: the ROS name without its leading slash."""

    def ros_key(self, ros_name: str, typename: str) -> str:
        return ros_name.strip("/")

    def pattern(self, namespace: str, relative: str) -> str:
        return key(namespace, relative)

    def topic_name(self, namespace: str, key_expr: str) -> str:
        return split_key(namespace, key_expr)


@functools.cache
def type_hash(typename: str) -> str:
    """The RIHS01 type hash of ``typename`` (REP-2011), from heeler's typestore."""
    return m.typestore().hash_rihs01(typename)


@dataclass(frozen=True)
class RmwZenohKeys:
    """rmw_zenoh_cpp: ``<domain_id>/<topic>/<DDS type name>/<type hash>``."""

    domain_id: int = 0

    def ros_key(self, ros_name: str, typename: str) -> str:
        return names.topic_key(self.domain_id, ros_name, typename, type_hash(typename))

    def pattern(self, namespace: str, relative: str) -> str:
        base = f"{self.domain_id}/{key(namespace, relative)}"
        return base if base.endswith("**") else base + "/*/*"  # any type, any hash

    def topic_name(self, namespace: str, key_expr: str) -> str:
        prefix = f"{self.domain_id}/"
        parts = key_expr.split("/")
        if not key_expr.startswith(prefix) or len(parts) < 4 or not parts[-1].startswith("RIHS01_"):
            raise ValueError(f"key {key_expr!r} is not an rmw_zenoh topic key of domain {self.domain_id}")
        return split_key(namespace, "/".join(parts[1:-2]))
