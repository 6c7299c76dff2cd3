"""ROS 2 message types on heeler's wire, and their CDR encoding.

One rosbags typestore holds the standard ROS 2 (Jazzy) types, vision_msgs 4.x and
heeler_msgs, the last two registered from the ``.msg`` files under ``common/msgs``.
Payloads are CDR little-endian with the 4-byte encapsulation header, exactly what
``zenoh-bridge-ros2dds`` carries, so a ROS 2 system can read them.
"""

from __future__ import annotations

import functools
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from common.errors import DecodeError

MSG_DIR = Path(__file__).parent / "msgs"

# Type names used on the wire.
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
BOOL = "std_msgs/msg/Bool"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
DETECTION2D_ARRAY = "vision_msgs/msg/Detection2DArray"
TARGET_STATE = "heeler_msgs/msg/TargetState"
SELECT_TARGET = "heeler_msgs/msg/SelectTarget"
SIM_TRUTH = "heeler_msgs/msg/SimTruth"
RESUME = "heeler_msgs/msg/Resume"
HEADER = "std_msgs/msg/Header"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"


@functools.cache
def typestore() -> Any:
    """The process-wide typestore with every type heeler sends."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(_custom_types())
    return store


def _custom_types() -> dict[str, Any]:
    types: dict[str, Any] = {}
    for path in sorted(MSG_DIR.glob("*/msg/*.msg")):
        name = f"{path.parent.parent.name}/msg/{path.stem}"
        types.update(get_types_from_msg(path.read_text(), name))
    return types


def msg_text(typename: str) -> str:
    """The .msg text of a heeler-defined type (for recorders that embed schemas)."""
    pkg, _, name = typename.split("/")
    return (MSG_DIR / pkg / "msg" / f"{name}.msg").read_text()


def msg_class(typename: str) -> type:
    """The message class of ``typename``, e.g. ``msg_class(TWIST)(linear=..., angular=...)``."""
    return typestore().types[typename]


@functools.cache
def float32_fields(typename: str) -> tuple[str, ...]:
    """The scalar float32 fields of ``typename`` itself (not of the messages it holds)."""
    return tuple(name for name, (node, spec) in typestore().fielddefs[typename][1]
                 if node is Nodetype.BASE and spec[0] == "float32")


@functools.cache
def cdr_exact(typename: str) -> bool:
    """Whether CDR gives a message of this type back value for value: no float32 anywhere in it (a Python
    float in a float32 field comes back rounded; float64, integers, strings and arrays of their own dtype
    come back unchanged)."""
    def exact(node: Nodetype, spec: Any) -> bool:
        if node is Nodetype.BASE:
            return spec[0] != "float32"
        if node is Nodetype.NAME:
            return cdr_exact(spec)
        return exact(*spec[0])  # ARRAY, SEQUENCE: their element

    return all(exact(node, spec) for _name, (node, spec) in typestore().fielddefs[typename][1])


def encode(msg: Any) -> bytes:
    """CDR bytes (little-endian, with encapsulation header) of a typestore message."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def decode(data: bytes | bytearray | memoryview, typename: str) -> Any:
    """The message of type ``typename`` in CDR ``data``; DecodeError if it is not one."""
    try:
        return typestore().deserialize_cdr(bytes(data), typename)
    except Exception as exc:  # rosbags raises several types for malformed input
        raise DecodeError(f"{typename}: {type(exc).__name__}: {exc}") from None


# -- constructors for the messages heeler builds often -------------------------------------

def now_ns() -> int:
    """Wall-clock time in nanoseconds, the stamp heeler uses."""
    return time.time_ns()


def stamp(ns: int) -> Any:
    """builtin_interfaces/Time from nanoseconds."""
    return msg_class("builtin_interfaces/msg/Time")(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def stamp_ns(time_msg: Any) -> int:
    """Nanoseconds of a builtin_interfaces/Time."""
    return int(time_msg.sec) * 1_000_000_000 + int(time_msg.nanosec)


def header(ns: int, frame_id: str = "") -> Any:
    """std_msgs/Header stamped at ``ns``."""
    return msg_class("std_msgs/msg/Header")(stamp=stamp(ns), frame_id=frame_id)


def twist(vx: float, wz: float) -> Any:
    """geometry_msgs/Twist with forward speed ``vx`` (m/s) and turn rate ``wz`` (rad/s)."""
    vec = msg_class("geometry_msgs/msg/Vector3")
    return msg_class(TWIST)(linear=vec(x=float(vx), y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=float(wz)))


# heeler_msgs/Resume reasons (the constants of Resume.msg).
RESUME_SELECTED, RESUME_RECONFIRMED, RESUME_MANUAL = 0, 1, 2


def resume(ns: int, reason: int, epoch: int, track_id: int = -1) -> Any:
    """heeler_msgs/Resume: follow again after a link loss (reason SELECTED, RECONFIRMED or MANUAL)."""
    return msg_class(RESUME)(header=header(ns), reason=int(reason), epoch=int(epoch), track_id=int(track_id))


def boolean(value: bool) -> Any:
    return msg_class(BOOL)(data=bool(value))


def compressed_image(ns: int, frame_id: str, fmt: str, data: bytes | np.ndarray) -> Any:
    """sensor_msgs/CompressedImage around already-compressed bytes."""
    arr = np.frombuffer(data, dtype=np.uint8) if isinstance(data, (bytes, bytearray, memoryview)) else data
    return msg_class(COMPRESSED_IMAGE)(header=header(ns, frame_id), format=fmt, data=arr)


def quaternion(x: float = 0.0, y: float = 0.0, z: float = 0.0, w: float = 1.0) -> Any:
    return msg_class("geometry_msgs/msg/Quaternion")(x=float(x), y=float(y), z=float(z), w=float(w))


def yaw_quaternion(yaw: float) -> Any:
    """The rotation by ``yaw`` (rad) about z."""
    return quaternion(z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def odometry(ns: int, frame_id: str, child_frame_id: str, x: float, y: float, yaw: float,
             vx: float, wz: float, *, pose_covariance: np.ndarray | None = None,
             twist_covariance: np.ndarray | None = None) -> Any:
    """nav_msgs/Odometry of a planar base; covariances row-major 6x6 (x, y, z, roll, pitch, yaw), zero = unknown."""
    t = msg_class
    pose = t("geometry_msgs/msg/Pose")(position=t("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0),
                                       orientation=yaw_quaternion(yaw))
    zeros = np.zeros(36, dtype=np.float64)
    return t(ODOMETRY)(
        header=header(ns, frame_id),
        child_frame_id=child_frame_id,
        pose=t("geometry_msgs/msg/PoseWithCovariance")(
            pose=pose, covariance=zeros if pose_covariance is None else np.asarray(pose_covariance, np.float64).ravel()),
        twist=t("geometry_msgs/msg/TwistWithCovariance")(
            twist=twist(vx, wz),
            covariance=zeros.copy() if twist_covariance is None else np.asarray(twist_covariance, np.float64).ravel()),
    )


def transform(ns: int, parent: str, child: str, xyz: tuple[float, float, float], rotation: Any) -> Any:
    """geometry_msgs/TransformStamped of ``child`` in ``parent`` at ``ns``."""
    t = msg_class
    return t("geometry_msgs/msg/TransformStamped")(
        header=header(ns, parent), child_frame_id=child,
        transform=t("geometry_msgs/msg/Transform")(
            translation=t("geometry_msgs/msg/Vector3")(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
            rotation=rotation))


def tf_message(transforms: list[Any]) -> Any:
    """tf2_msgs/TFMessage of some transforms."""
    return msg_class(TF_MESSAGE)(transforms=list(transforms))


def laser_scan(ns: int, frame_id: str, *, angle_min: float, angle_increment: float, ranges: np.ndarray,
               intensities: np.ndarray | None = None, scan_time: float = 0.0, range_min: float = 0.0,
               range_max: float = float("inf")) -> Any:
    """sensor_msgs/LaserScan of ``len(ranges)`` beams from ``angle_min`` (rad, counter-clockwise).

    Built as the wire carries it: every field of LaserScan is float32, so each scalar holds a float32 value
    and CDR gives the message back unchanged (a reader in the same process sees what a far one decodes)."""
    r = np.asarray(ranges, dtype=np.float32)
    n = len(r)
    inten = np.zeros(n, dtype=np.float32) if intensities is None else np.asarray(intensities, dtype=np.float32)

    def f32(x: float) -> float:
        return float(np.float32(x))

    return msg_class(LASER_SCAN)(
        header=header(ns, frame_id), angle_min=f32(angle_min),
        angle_max=f32(angle_min + angle_increment * max(n - 1, 0)), angle_increment=f32(angle_increment),
        time_increment=f32(scan_time / n) if n else 0.0, scan_time=f32(scan_time),
        range_min=f32(range_min), range_max=f32(range_max), ranges=r, intensities=inten)


def yaw_of(orientation: Any) -> float:
    """Yaw (rad) of a geometry_msgs/Quaternion."""
    q = orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def diagnostic_array(ns: int, statuses: list[Any]) -> Any:
    return msg_class(DIAGNOSTIC_ARRAY)(header=header(ns), status=statuses)


def diagnostic_status(name: str, level: int, message: str, values: dict[str, Any], hardware_id: str = "") -> Any:
    """diagnostic_msgs/DiagnosticStatus; level 0 OK, 1 WARN, 2 ERROR, 3 STALE."""
    kv = msg_class("diagnostic_msgs/msg/KeyValue")
    return msg_class("diagnostic_msgs/msg/DiagnosticStatus")(
        level=int(level),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[kv(key=str(k), value=_fmt(v)) for k, v in values.items()],
    )


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def status_values(status: Any) -> dict[str, str]:
    """The key/values of a DiagnosticStatus as a dict."""
    return {kv.key: kv.value for kv in status.values}
