"""Messages, keys and codecs: CDR bytes, key expressions, JPEG and ROS compressedDepth."""

from __future__ import annotations

import struct

import cv2
import numpy as np
import pytest

from common import keys
from common import messages as m
from common.codecs import DEPTH_FORMAT, ImageCodec
from common.errors import CodecError, DecodeError


def test_twist_cdr_bytes_match_the_hand_computed_layout() -> None:
    data = m.encode(m.twist(0.5, -0.25))
    # Encapsulation CDR_LE (00 01) + options (00 00), then six float64, 8-aligned from offset 0.
    expected = b"\x00\x01\x00\x00" + struct.pack("<6d", 0.5, 0.0, 0.0, 0.0, 0.0, -0.25)
    assert data == expected


def test_bool_and_header_layouts() -> None:
    assert m.encode(m.boolean(True)) == b"\x00\x01\x00\x00\x01"
    h = m.msg_class("std_msgs/msg/Header")
    data = m.encode(h(stamp=m.stamp(3_000_000_007), frame_id="cam"))
    # sec int32, nanosec uint32, string = uint32 length incl. NUL + bytes + NUL
    assert data == b"\x00\x01\x00\x00" + struct.pack("<iI", 3, 7) + struct.pack("<I", 4) + b"cam\x00"


def test_every_topic_type_round_trips() -> None:
    store = m.typestore()
    for topic in keys.TOPICS:
        assert topic.type in store.types, topic.type
    pf = m.msg_class("heeler_msgs/msg/PersonFeatures")
    person = pf(track_id=4, u_min=1, v_min=2, u_max=30, v_max=90, distance_m=2.5, height_m=1.75, angle_h_deg=-3.0,
                color=0.9, height=0.8, location=0.95, iou=0.7, score=0.99, is_target=True)
    ts = m.msg_class(m.TARGET_STATE)(header=m.header(123, "cam"), frame=9, state=2, track_id=4, u_min=1, v_min=2,
                                      u_max=30, v_max=90, distance_m=2.5, angle_rad=0.1, confidence=0.9, people=[person],
                                      target_height_m=1.75, frames_lost=3, selection_epoch=1_700_000_000_123_456_789,
                                      predicted=True)
    back = m.decode(m.encode(ts), m.TARGET_STATE)
    assert back.people[0].track_id == 4 and back.people[0].is_target and back.state == back.TRACKING
    assert (back.frames_lost, back.selection_epoch, back.predicted) == (3, 1_700_000_000_123_456_789, True)
    assert abs(back.people[0].height_m - 1.75) < 1e-6


def test_vision_msgs_detection_array_round_trips() -> None:
    t = m.msg_class
    point = t("vision_msgs/msg/Point2D")(x=10.0, y=20.0)
    bbox = t("vision_msgs/msg/BoundingBox2D")(center=t("vision_msgs/msg/Pose2D")(position=point, theta=0.0),
                                              size_x=5.0, size_y=8.0)
    pose = t("geometry_msgs/msg/PoseWithCovariance")(
        pose=t("geometry_msgs/msg/Pose")(position=t("geometry_msgs/msg/Point")(x=0.0, y=0.0, z=0.0),
                                         orientation=t("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0)),
        covariance=np.zeros(36))
    hyp = t("vision_msgs/msg/ObjectHypothesisWithPose")(
        hypothesis=t("vision_msgs/msg/ObjectHypothesis")(class_id="person", score=0.8), pose=pose)
    det = t("vision_msgs/msg/Detection2D")(header=m.header(1), results=[hyp], bbox=bbox, id="7")
    arr = t(m.DETECTION2D_ARRAY)(header=m.header(1), detections=[det])
    back = m.decode(m.encode(arr), m.DETECTION2D_ARRAY)
    assert back.detections[0].id == "7" and back.detections[0].bbox.center.position.y == 20.0
    assert back.detections[0].results[0].hypothesis.class_id == "person"


@pytest.mark.parametrize("payload", [b"", b"\x00", b"garbage-garbage-garbage", b"\x00\x01\x00\x00\x01"])
def test_garbage_cdr_raises_decode_error(payload: bytes) -> None:
    with pytest.raises(DecodeError):
        m.decode(payload, m.ODOMETRY)


def test_keys_follow_zenoh_bridge_ros2dds() -> None:
    assert keys.CMD_VEL.key("robot1") == "robot1/cmd_vel"
    assert keys.COLOR.key("robot1") == "robot1/camera/color/image_raw/compressed"
    assert keys.COLOR.ros_name("fleet/bot2") == "/fleet/bot2/camera/color/image_raw/compressed"
    assert keys.split_key("robot1", "robot1/target/select") == "target/select"
    assert keys.topic_by_name("target/select") is keys.SELECT
    with pytest.raises(ValueError):
        keys.split_key("robot1", "robot2/cmd_vel")


def _scene(h: int = 480, w: int = 640) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    yy, xx = np.mgrid[0:h, 0:w]
    color = np.stack([xx % 256, yy % 256, (xx + yy) % 256], -1).astype(np.uint8)
    color = cv2.GaussianBlur(color, (5, 5), 0)
    depth = (1000 + 3 * xx + yy + rng.integers(0, 5, (h, w))).astype(np.uint16)
    depth[rng.random((h, w)) < 0.02] = 0
    return color, depth


def test_depth_is_bit_exact_and_byte_compatible_with_compressed_depth_transport() -> None:
    codec = ImageCodec(png_level=3, depth_max_m=10.0)
    _, depth = _scene()
    depth[0, 0] = 12000  # beyond depth_max: sent as 0, as the ROS transport does
    msg = codec.depth_message(depth, 5, "cam")
    assert msg.format == DEPTH_FORMAT == "16UC1; compressedDepth png"
    data = bytes(msg.data)
    assert struct.unpack("<iff", data[:12]) == (0, 0.0, 0.0)  # ConfigHeader: INV_DEPTH, unused params
    assert data[12:20] == b"\x89PNG\r\n\x1a\n"
    png = cv2.imdecode(np.frombuffer(data[12:], np.uint8), cv2.IMREAD_UNCHANGED)  # what ROS decodes
    expected = depth.copy()
    expected[0, 0] = 0
    assert png.dtype == np.uint16 and np.array_equal(png, expected)
    assert np.array_equal(ImageCodec.depth_from_message(msg), expected)


def test_depth_decodes_a_payload_built_as_ros_builds_it() -> None:
    _, depth = _scene()
    ok, png = cv2.imencode(".png", depth, [cv2.IMWRITE_PNG_COMPRESSION, 9])  # ROS default png_level
    payload = struct.pack("<iff", 0, 0.0, 0.0) + png.tobytes()
    assert np.array_equal(ImageCodec.decode_depth(payload), depth)


def test_color_round_trip_within_jpeg_tolerance() -> None:
    color, _ = _scene()
    codec = ImageCodec(jpeg_quality=90)
    back = ImageCodec.color_from_message(codec.color_message(color, 1, "cam"))
    psnr = cv2.PSNR(color, back)
    assert back.shape == color.shape and psnr > 35.0


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d[: len(d) // 2], "truncated JPEG"),
    (lambda d: b"\x00" * 100, "neither JPEG nor PNG"),
    (lambda d: b"", "too short"),
    (lambda d: d[:2] + b"\x00" * (len(d) - 4) + d[-2:], "corrupt color image"),
])
def test_corrupt_color_raises_codec_error(mutate, match: str) -> None:
    color, _ = _scene(64, 80)
    data = ImageCodec().encode_color(color)
    with pytest.raises(CodecError, match=match):
        ImageCodec.decode_color(mutate(data))


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d[:8], "no room"),
    (lambda d: struct.pack("<iff", 2, 0, 0) + d[12:], "not INV_DEPTH"),
    (lambda d: d[:12] + b"JUNKJUNKJUNK", "not a PNG"),
    (lambda d: d[: len(d) // 2], "corrupt depth PNG"),
])
def test_corrupt_depth_raises_codec_error(mutate, match: str) -> None:
    _, depth = _scene(64, 80)
    data = ImageCodec().encode_depth(depth)
    with pytest.raises(CodecError, match=match):
        ImageCodec.decode_depth(mutate(data))


def test_mismatched_format_and_size_raise_codec_error() -> None:
    color, depth = _scene(64, 80)
    codec = ImageCodec()
    with pytest.raises(CodecError, match="expected jpeg"):
        ImageCodec.color_from_message(codec.depth_message(depth, 1, "c"))
    with pytest.raises(CodecError, match="expected '16UC1; compressedDepth png'"):
        ImageCodec.depth_from_message(codec.color_message(color, 1, "c"))
    with pytest.raises(CodecError, match="expected 640x480"):
        ImageCodec.color_from_message(codec.color_message(color, 1, "c"), shape=(480, 640))
    eight_bit = m.compressed_image(1, "c", DEPTH_FORMAT, struct.pack("<iff", 0, 0, 0) +
                                   cv2.imencode(".png", (depth // 256).astype(np.uint8))[1].tobytes())
    with pytest.raises(CodecError, match="16-bit"):
        ImageCodec.depth_from_message(eight_bit)
