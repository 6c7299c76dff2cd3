"""[ros] keys = "rmw_zenoh": heeler as a ROS 2 graph on rmw_zenoh_cpp (Jazzy >= 0.2.4, Kilted) sees it.

The formats are rmw_zenoh_cpp's (github.com/ros2/rmw_zenoh, rmw_zenoh_cpp/src/detail/):
liveliness_utils.cpp (token keys, QoS strings, the GID as XXH3-128 of the token key),
attachment_helpers.cpp (int64 sequence number, int64 source timestamp, uint8[16] GID, zenoh-ext
serialised), type_support_common.cpp (pkg::msg::dds_::Type_). The graph observer below is a
plain Zenoh session that decodes what it sees with those formats written out here, not with
heeler's own parser, and the ROS types with rosbags' typestore.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import pytest
import xxhash
import zenoh
import zenoh.ext

from common import keys
from common import messages as m
from common.config import load_config
from common.ros.attachment import Attachment
from common.ros.names import Entity, EntityKind, Qos, TopicInfo, dds_type_name, ros_type_name, topic_key
from robot_side.process import RobotProcess
from tests.conftest import endpoint_overrides, free_port, wait_until

# ROS 2's own type hashes: rosidl's type description output (share/<pkg>/msg/<Type>.json, type_hashes[0]
# .hash_string) in the ROS 2 Jazzy interface packages as built by rosidl and shipped on PyPI as the wheels
# ros-geometry-msgs 5.3.6, ros-sensor-msgs 5.3.6, ros-nav-msgs 5.3.6, ros-std-msgs 5.3.6 and
# ros-diagnostic-msgs 5.3.6 (github.com/ycheng517/ros-python-wheels). The Twist value is also the one
# rmw_zenoh users quote in key expressions, e.g. "0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…".
ROS2_JAZZY_TYPE_HASHES = {
    "geometry_msgs/msg/Twist": "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    "sensor_msgs/msg/CompressedImage": "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
    "sensor_msgs/msg/LaserScan": "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    "sensor_msgs/msg/CameraInfo": "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
    "nav_msgs/msg/Odometry": "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    "std_msgs/msg/Bool": "RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9",
    "std_msgs/msg/Header": "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    "diagnostic_msgs/msg/DiagnosticArray": "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
    "geometry_msgs/msg/TransformStamped": "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206",
}


@pytest.mark.parametrize("typename", sorted(ROS2_JAZZY_TYPE_HASHES))
def test_type_hashes_equal_the_values_ros2_publishes(typename: str) -> None:
    assert keys.type_hash(typename) == ROS2_JAZZY_TYPE_HASHES[typename]


def test_names_keys_and_qos_strings_are_rmw_zenohs() -> None:
    assert dds_type_name("geometry_msgs/msg/Twist") == "geometry_msgs::msg::dds_::Twist_"
    assert ros_type_name("sensor_msgs::msg::dds_::LaserScan_") == "sensor_msgs/msg/LaserScan"
    assert topic_key(0, "/robot1/cmd_vel", "geometry_msgs/msg/Twist", "RIHS01_ab") == \
        "0/robot1/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_ab"
    assert keys.RmwZenohKeys(7).ros_key("/scan", m.LASER_SCAN) == \
        "7/scan/sensor_msgs::msg::dds_::LaserScan_/" + ROS2_JAZZY_TYPE_HASHES[m.LASER_SCAN]
    # Fields equal to rmw_zenoh's defaults (reliable, volatile, keep last 42, infinite, automatic) are empty.
    assert Qos(reliable=True, transient_local=False, depth=10).keyexpr() == "::,10:,:,:,,"
    assert Qos(reliable=False, transient_local=False, depth=1).keyexpr() == "2::,1:,:,:,,"
    assert Qos(reliable=True, transient_local=True, depth=1).keyexpr() == ":1:,1:,:,:,,"
    assert Qos(depth=42).keyexpr() == "::,:,:,:,,"
    node = Entity(0, "aabb", 3, 3, EntityKind.NODE, "/", "teleop")
    assert node.key() == "@ros2_lv/0/aabb/3/3/NN/%/%/teleop"
    sub = Entity(0, "aabb", 3, 9, EntityKind.SUBSCRIPTION, "/robot1", "heeler_robot",
                 topic=TopicInfo("/robot1/cmd_vel", m.TWIST, "RIHS01_ab", Qos()))
    assert sub.key() == ("@ros2_lv/0/aabb/3/9/MS/%/%robot1/heeler_robot/%robot1%cmd_vel/"
                         "geometry_msgs::msg::dds_::Twist_/RIHS01_ab/::,10:,:,:,,")
    assert Entity.parse(sub.key()) == sub and Entity.parse(node.key()) == node
    low_high = xxhash.xxh3_128_intdigest(sub.key().encode())
    assert sub.gid() == (low_high & (2**64 - 1)).to_bytes(8, "little") + (low_high >> 64).to_bytes(8, "little")


def test_the_attachment_is_int64_int64_and_a_16_byte_sequence() -> None:
    gid = bytes(range(16))
    data = Attachment(5, -2, gid).encode()
    assert data == (5).to_bytes(8, "little") + (-2).to_bytes(8, "little", signed=True) + b"\x10" + gid
    assert Attachment.decode(data) == Attachment(5, -2, gid)


def _rmw_attachment(seq: int, gid: bytes) -> bytes:
    """What rmw_zenoh_cpp attaches (the teleop's side, written out with zenoh-ext directly)."""
    return zenoh.ext.z_serialize((zenoh.ext.Int64(seq), zenoh.ext.Int64(time.time_ns()), gid)).to_bytes()


class GraphObserver:
    """A ROS 2 machine's view, from a plain Zenoh session: the graph's tokens, topic data."""

    def __init__(self, port: int) -> None:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{port}"]')
        self.session = zenoh.open(conf)

    def tokens(self) -> list[list[str]]:
        """Every liveliness token of domain 0, split into its parts (what `ros2 node/topic list` read)."""
        replies = self.session.liveliness().get("@ros2_lv/0/**", timeout=2.0)
        return [str(r.ok.key_expr).split("/") for r in replies if r.ok is not None]

    def close(self) -> None:
        self.session.close()


def _endpoints(tokens: list[list[str]], kind: str) -> dict[str, tuple[str, str, str, str]]:
    """{ROS topic: (ROS type, type hash, qos, token key)} of the tokens of one kind (MP or MS)."""
    out = {}
    for p in tokens:
        if p[5] == kind and len(p) == 13:
            topic, dds, type_hash, qos = p[9].replace("%", "/"), p[10], p[11], p[12]
            pkg, sub, _dds, name = dds.split("::")
            out[topic] = (f"{pkg}/{sub}/{name[:-1]}", type_hash, qos, "/".join(p))
    return out


@pytest.fixture(scope="module")
def rmw_robot():
    port = free_port()
    over = [o for o in endpoint_overrides(port) if o != "--set"]
    cfg = load_config(None, overrides=over + ['ros.keys="rmw_zenoh"', "camera.fps=10"])
    robot = RobotProcess(cfg).start()
    observer = GraphObserver(port)
    try:
        yield robot, observer
    finally:
        observer.close()
        robot.stop()


def test_a_graph_observer_lists_heelers_node_publishers_and_subscriptions(rmw_robot) -> None:
    robot, observer = rmw_robot
    tokens: list[list[str]] = []
    wanted_pubs = {keys.ODOM, keys.TF, keys.TF_STATIC, keys.SCAN, keys.COLOR, keys.DEPTH, keys.CAMERA_INFO,
                   keys.DEPTH_CAMERA_INFO, keys.STATUS}

    def seen() -> bool:
        tokens[:] = observer.tokens()
        pubs = _endpoints(tokens, "MP")
        return all(t.ros_name("robot1") in pubs for t in wanted_pubs if t is not keys.SCAN or robot.devices.lidar)

    assert wait_until(seen, timeout_s=20.0), sorted("/".join(p) for p in tokens)
    nodes = {(p[7].replace("%", "/"), p[8]) for p in tokens if p[5] == "NN"}
    assert ("/robot1", "heeler_robot") in nodes  # `ros2 node list`: /robot1/heeler_robot
    zid = str(robot.wire.session.info.zid())
    ours = [p for p in tokens if p[2] == zid]
    assert {p[8] for p in ours} == {"heeler_robot"} and all(p[7] == "%robot1" for p in ours)
    pubs, subs = _endpoints(ours, "MP"), _endpoints(ours, "MS")
    # `ros2 topic list -t`: names and types, with ROS 2's own type hashes.
    assert pubs["/robot1/odom"][:2] == (m.ODOMETRY, ROS2_JAZZY_TYPE_HASHES[m.ODOMETRY])
    assert pubs["/robot1/camera/color/image_raw/compressed"][:3] == \
        (m.COMPRESSED_IMAGE, ROS2_JAZZY_TYPE_HASHES[m.COMPRESSED_IMAGE], "2::,1:,:,:,,")  # best effort
    assert pubs["/robot1/tf_static"][0] == m.TF_MESSAGE and pubs["/robot1/tf_static"][2] == ":1:,1:,:,:,,"
    assert subs["/robot1/cmd_vel"][:2] == (m.TWIST, ROS2_JAZZY_TYPE_HASHES[m.TWIST])
    assert subs["/robot1/estop"][0] == m.BOOL


def test_the_observer_decodes_a_message_from_the_advertised_key_with_its_attachment(rmw_robot) -> None:
    robot, observer = rmw_robot
    assert wait_until(lambda: "/robot1/odom" in _endpoints(observer.tokens(), "MP"), timeout_s=20.0)
    typename, type_hash, _qos, token = _endpoints(observer.tokens(), "MP")["/robot1/odom"]
    key = f"0/robot1/odom/{dds_type_name(typename)}/{type_hash}"  # the data key the token advertises
    got: list[tuple[bytes, bytes]] = []
    sub = observer.session.declare_subscriber(
        key, lambda s: got.append((s.payload.to_bytes(), s.attachment.to_bytes() if s.attachment else b"")))
    try:
        assert wait_until(lambda: len(got) >= 3, timeout_s=20.0), "no odometry on the advertised key"
    finally:
        sub.undeclare()
    payload, attachment = got[-1]
    odom = m.typestore().deserialize_cdr(payload, typename)  # rosbags' CDR, the ROS type
    assert odom.header.frame_id == "robot1/odom" and odom.child_frame_id == "robot1/base_link"
    seq, stamp, gid = zenoh.ext.z_deserialize(tuple[zenoh.ext.Int64, zenoh.ext.Int64, bytes], zenoh.ZBytes(attachment))
    digest = xxhash.xxh3_128_intdigest(token.encode())  # rmw_zenoh: the GID is XXH3-128 of the token key
    assert gid == (digest & (2**64 - 1)).to_bytes(8, "little") + (digest >> 64).to_bytes(8, "little")
    assert abs(stamp - time.time_ns()) < 60e9 and seq >= 3
    seqs = [zenoh.ext.z_deserialize(tuple[zenoh.ext.Int64, zenoh.ext.Int64, bytes], zenoh.ZBytes(a))[0]
            for _p, a in got]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)  # one publisher's increasing sequence


def test_a_late_transient_local_subscriber_gets_tf_static(rmw_robot) -> None:
    robot, observer = rmw_robot
    assert wait_until(lambda: "/robot1/tf_static" in _endpoints(observer.tokens(), "MP"), timeout_s=20.0)
    typename, type_hash, _qos, _token = _endpoints(observer.tokens(), "MP")["/robot1/tf_static"]
    got: list[bytes] = []
    # As rmw_zenoh_cpp subscribes with TRANSIENT_LOCAL (tf2's static listener): history of late publishers.
    sub = zenoh.ext.declare_advanced_subscriber(
        observer.session, f"0/robot1/tf_static/{dds_type_name(typename)}/{type_hash}",
        lambda s: got.append(s.payload.to_bytes()), history=zenoh.ext.HistoryConfig(detect_late_publishers=True))
    try:
        assert wait_until(lambda: got, timeout_s=20.0), "tf_static was not kept for a late subscriber"
    finally:
        sub.undeclare()
    frames = {t.child_frame_id for t in m.typestore().deserialize_cdr(got[0], typename).transforms}
    assert robot.devices.lidar is None  # [lidar] kind = "none": no laser frame
    assert frames == {"robot1/camera_link", "robot1/camera_color_optical_frame", "robot1/camera_depth_optical_frame"}


def test_a_ros2_teleop_drives_the_robot_through_the_same_safety_layer(rmw_robot) -> None:
    robot, observer = rmw_robot
    assert wait_until(lambda: "/robot1/cmd_vel" in _endpoints(observer.tokens(), "MS"), timeout_s=20.0)
    subs = _endpoints(observer.tokens(), "MS")
    twist_type, twist_hash, _q, _t = subs["/robot1/cmd_vel"]
    bool_type, bool_hash, _q, _t = subs["/robot1/estop"]
    store = m.typestore()
    vec = store.types["geometry_msgs/msg/Vector3"]
    forward = store.serialize_cdr(store.types[twist_type](linear=vec(x=0.4, y=0.0, z=0.0),
                                                          angular=vec(x=0.0, y=0.0, z=0.0)), twist_type)
    gid = bytes(range(16))
    cmd = observer.session.declare_publisher(f"0/robot1/cmd_vel/{dds_type_name(twist_type)}/{twist_hash}")
    estop = observer.session.declare_publisher(f"0/robot1/estop/{dds_type_name(bool_type)}/{bool_hash}")
    stop = threading.Event()
    seq = [0]

    def teleop() -> None:  # `ros2 run teleop_twist_keyboard`, key held: 0.4 m/s at 20 Hz
        while not stop.is_set():
            seq[0] += 1
            cmd.put(bytes(forward), attachment=_rmw_attachment(seq[0], gid))
            stop.wait(0.05)

    driver = threading.Thread(target=teleop, daemon=True)
    driver.start()
    try:
        assert wait_until(lambda: robot.base_loop.state.vx > 0.3, timeout_s=20.0), robot.base_loop.decision
        engaged: Any = store.serialize_cdr(store.types[bool_type](data=True), bool_type)
        estop.put(bytes(engaged), attachment=_rmw_attachment(1, gid))
        assert wait_until(lambda: robot.base_loop.decision.stopped, timeout_s=10.0)
        assert robot.base_loop.decision.stop_reason.startswith("e-stop engaged by topic")
        assert wait_until(lambda: robot.base_loop.state.vx == 0.0, timeout_s=10.0)
        assert robot.cmd_vel_received > 0 and not robot.wire.bad_input.counts
    finally:
        stop.set()
        driver.join()
        released = store.serialize_cdr(store.types[bool_type](data=False), bool_type)
        estop.put(bytes(released), attachment=_rmw_attachment(2, gid))
        cmd.undeclare()
        estop.undeclare()
