"""Boxes to floor positions (depth, foot point, head top) with covariances, and poses at a frame's stamp."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.camera import CameraModel, Intrinsics
from common.floor import DEPTH, FOOT, FOOT_HEAD, HEAD, NONE, FloorGeometry, FloorNoise, OdometryBuffer, Pose2D

CAM = CameraModel(Intrinsics.from_fov(640, 480, 60.0, 49.5), mount_height_m=1.47)
NOISE = FloorNoise()


def person_box(ahead_m: float, left_m: float, height_m: float = 1.75, width_m: float = 0.45,
               cam: CameraModel = CAM) -> tuple[list[float], float]:
    """The box of an upright person whose axis is at (ahead, left) of a level camera, and its torso depth."""
    k = cam.intrinsics
    z = ahead_m - NOISE.body_radius_m                      # the camera sees their front
    u = k.cx - k.fx * left_m / z
    half = k.fx * width_m / 2.0 / z
    top = k.cy - k.fy * (height_m - cam.mount_height_m) / z
    bottom = k.cy + k.fy * cam.mount_height_m / z
    return [u - half, top, u + half, bottom], z


def test_depth_foot_and_head_cues_find_the_person_where_they_stand():
    geo = FloorGeometry(CAM)
    near, z_near = person_box(3.0, 0.5)     # feet below the image: depth or head top only
    far, _ = person_box(7.0, -1.0)          # whole person in view: foot point and head top
    m = geo.measure(np.array([near, far]), np.array([z_near, 0.0]), np.array([np.nan, 1.75]))
    assert m.source.tolist() == [DEPTH, FOOT_HEAD]
    assert m.xy[0] == pytest.approx([3.0, 0.5], abs=0.05)
    assert m.xy[1] == pytest.approx([7.0, -1.0], abs=0.08)
    assert m.height_m == pytest.approx([1.75, 1.75], abs=0.03)
    without_depth = geo.measure(np.array([near]), None, np.array([1.75]))      # the learnt height: head top
    assert without_depth.source.tolist() == [HEAD]
    assert without_depth.xy[0] == pytest.approx([3.0, 0.5], abs=0.1)


def test_covariances_say_how_good_each_cue_is():
    geo = FloorGeometry(CAM)
    boxes, depths = zip(*(person_box(d, 0.0) for d in (2.0, 6.0)))
    sd = np.sqrt(np.linalg.eigvalsh(geo.measure(np.array(boxes), np.array(depths)).cov))
    assert sd[1].max() > sd[0].max()                       # depth noise grows with distance (k·z²)
    foot_sd = [np.sqrt(np.linalg.eigvalsh(geo.measure(np.array([person_box(d, 0.0)[0]])).cov[0])).max()
               for d in (5.0, 10.0)]
    assert foot_sd[1] > 1.5 * foot_sd[0]    # image cues range worse farther off (an edge error of a share of the box)
    # A camera near head height ranges badly from the head top: a nominal height is worth little.
    head_only = geo.measure(np.array([person_box(3.0, 0.0, height_m=1.55)[0]]))
    assert head_only.source.tolist() == [HEAD] and np.sqrt(np.linalg.eigvalsh(head_only.cov[0])).max() > 0.5


def test_an_edge_cut_by_the_image_or_hidden_by_a_nearer_person_is_not_used():
    geo = FloorGeometry(CAM)
    far, _ = person_box(6.0, 0.0)
    near, _ = person_box(2.5, 0.1)
    m = geo.measure(np.array([far, near]))
    assert m.source[0] in (HEAD, NONE)       # its feet are behind the nearer person: no foot point
    assert m.source[1] == HEAD               # the near one's feet are below the image
    alone = geo.measure(np.array([far]))
    assert alone.source[0] == FOOT_HEAD


def test_only_someone_known_to_stand_in_front_hides_an_overlapping_box():
    geo = FloorGeometry(CAM)
    left, _ = person_box(5.0, 0.2)
    right, _ = person_box(5.0, -0.1)                 # side by side, overlapping: feet on one image row
    near, _ = person_box(3.0, 0.0)                   # nearer, overlapping: feet lower in the image
    side = geo.measure(np.array([left, right]))
    assert not side.hides.any()                      # which is in front is unknown: neither masks the other
    m = geo.measure(np.array([left, near]))
    assert m.hides.tolist() == [[False, True], [False, False]]


def test_a_depth_read_on_a_nearer_persons_coat_gives_way_to_confident_image_cues():
    # A camera above head height sees the far person's head over the near one's: a precise head-top cue.
    high = CameraModel(Intrinsics.from_fov(640, 480, 60.0, 49.5), mount_height_m=2.6)
    geo = FloorGeometry(high)
    far, z_far = person_box(8.0, 0.0, cam=high)
    near, z_near = person_box(5.0, 0.1, cam=high)
    boxes = np.array([far, near])
    heights = np.array([1.75, 1.75])
    # The far person's torso patch shows the near one: their depth is the near one's.
    m = geo.measure(boxes, np.array([z_near, z_near]), heights)
    assert m.source.tolist() == [HEAD, DEPTH]
    assert m.xy[0] == pytest.approx([8.0, 0.0], abs=0.4)
    # Their own depth is kept. A depth that no box covers but that the image cues put metres away is someone
    # else's too (an occluder the detector missed): the image cues stand, and the depth is no second reading.
    assert geo.measure(boxes, np.array([z_far, z_near]), heights).source.tolist() == [DEPTH, DEPTH]
    alone = geo.measure(boxes[:1], np.array([z_near]), heights[:1])
    assert alone.source.tolist() == [FOOT_HEAD] and alone.xy[0] == pytest.approx([8.0, 0.0], abs=0.4)
    assert np.isnan(alone.alt_xy[0]).all()


def test_a_depth_farther_than_the_image_cues_stands_when_the_camera_is_lower_than_configured():
    # The camera is 30 cm lower than the model says (1.17 m, configured 1.47 m) and the people are tall: head
    # tops look higher in the view, so the head-top cue puts them at well under half their distance. Nobody can stand behind a
    # person and in front of the camera at once, so a depth farther than the image cues is the person's own.
    true_cam = CameraModel(Intrinsics.from_fov(640, 480, 60.0, 49.5), mount_height_m=1.17)
    geo = FloorGeometry(CAM)
    where = [(1.9, 0.8), (2.3, -0.6), (2.7, 0.0), (2.5, 0.5)]
    boxes, depths = zip(*(person_box(a, b, height_m=1.85, cam=true_cam) for a, b in where))
    m = geo.measure(np.array(boxes), np.array(depths))
    assert m.source.tolist() == [DEPTH] * 4
    assert m.xy == pytest.approx(np.array(where), abs=0.1)
    image_only = geo.measure(np.array(boxes))           # the cue the depth disagrees with, by metres
    assert (np.linalg.norm(image_only.xy, axis=1)[1:] < 0.5 * np.linalg.norm(where, axis=1)[1:]).all()


def test_projection_inverts_the_ray_to_the_floor():
    geo = FloorGeometry(CAM, mount_xy=(0.2, -0.1))
    uv = geo.project(np.array([[4.0, 1.0], [2.5, -0.7]]))
    back = geo.ray_at_height(uv[:, 0], uv[:, 1], np.zeros(2))
    assert back == pytest.approx(np.array([[4.0, 1.0], [2.5, -0.7]]), abs=1e-9)


def test_poses_put_base_positions_and_covariances_into_the_odometry_frame():
    pose = Pose2D(1.0, 2.0, math.pi / 2)
    cov = np.array([[[0.04, 0.0], [0.0, 0.01]]])
    xy, rotated = pose.to_world(np.array([[3.0, 0.0]]), cov)
    assert xy[0] == pytest.approx([1.0, 5.0])
    assert rotated[0] == pytest.approx(np.array([[0.01, 0.0], [0.0, 0.04]]))
    assert pose.to_local(xy)[0] == pytest.approx([3.0, 0.0])


def test_odometry_is_interpolated_at_the_frame_stamp_along_the_shorter_turn():
    buf = OdometryBuffer(max_hold_s=0.1)
    assert buf.pose_at(5) is None
    assert buf.add(1_000_000_000, 0.0, 0.0, math.radians(170))
    assert buf.add(1_100_000_000, 1.0, 0.0, math.radians(-170))   # turned 20°, through ±180°
    mid = buf.pose_at(1_050_000_000)
    assert mid.x == pytest.approx(0.5) and abs(abs(mid.yaw) - math.pi) < 1e-9
    assert buf.pose_at(900_000_000).x == 0.0                       # before the first: the first
    assert buf.pose_at(1_150_000_000).x == 1.0 and buf.stale == 0  # after the last: held
    buf.pose_at(1_300_000_000)
    assert buf.stale == 1
    assert not buf.add(1_200_000_000, float("nan"), 0.0, 0.0)      # bad input: dropped and counted
    assert not buf.add(1_050_000_000, 2.0, 0.0, 0.0)               # older than the newest
    assert buf.rejected == 2 and len(buf) == 2


def test_odometry_messages_are_read_by_their_header_stamp():
    from common import messages as m

    buf = OdometryBuffer()
    buf.add_message(m.odometry(2_000_000_000, "odom", "base_link", 1.0, -1.0, 0.5, 0.0, 0.0))
    pose = buf.pose_at(2_000_000_000)
    assert (pose.x, pose.y) == (1.0, -1.0) and pose.yaw == pytest.approx(0.5)
