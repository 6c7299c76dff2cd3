"""The four features with hand-computed values, and the HSV color model on black, white and blue ROIs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.camera import CameraModel, Intrinsics
from common.config.identifier import IdentifierSection
from workstation_side.identifier.color import HsvColorModel
from workstation_side.identifier.features import (Reference, closeness, feature_matrix, measure, modified_iou,
                                                  occluded_by_nearer, pairwise_overlap)
from bench.synthetic_people import BLACK, BLUE, GREY, WHITE

CAMERA = CameraModel(Intrinsics.from_fov(640, 480, 60.0, 49.5), mount_height_m=1.47)


def test_modified_iou_hand_cases():
    ref = np.array([0.0, 0.0, 10.0, 10.0])
    boxes = np.array([[5, 5, 25, 25],      # overlap 5 × 5 = 25, smaller area 100 → 0.25
                      [2, 2, 6, 6],        # inside: 16 / 16 → 1 (eq. 10's min denominator)
                      [20, 20, 30, 30],    # disjoint → 0
                      [0, 5, 10, 15]])     # half of it: 50 / 100
    np.testing.assert_allclose(modified_iou(boxes, ref), [0.25, 1.0, 0.0, 0.5])
    # box 0 meets box 1 in 1 px² (of 16) and box 2 in 25 px² (of 100)
    np.testing.assert_allclose(pairwise_overlap(boxes[:3]), [0.25, 1 / 16, 0.25])


def test_height_from_the_formula_and_its_feature():
    k = CAMERA.intrinsics
    z, h = 3.0, 1.75
    v_top = k.cy + k.fy * (1.47 - h) / z           # the head-top row of a 1.75 m person 3 m ahead
    u0, u1 = k.cx - 40, k.cx + 40
    box = np.array([[u0, v_top, u1, k.cy + k.fy * 1.47 / z]])
    depth = np.zeros((480, 640), dtype=np.uint16)
    depth[int(v_top):, int(u0):int(u1) + 1] = 3000
    m = measure(CAMERA, box, depth)
    assert m.distance_m[0] == pytest.approx(3.0)
    assert m.height_m[0] == pytest.approx(1.75, abs=1e-9)   # h = H + z·tan θv with tan θv = (cy − v)/fy
    assert m.angle_h_deg[0] == pytest.approx(0.0, abs=1e-9)
    f = feature_matrix(np.array([0.8]), m, box, Reference(box[0], 0.0, 1.85), height_bound_m=0.2,
                       angle_bound_deg=30.0)
    np.testing.assert_allclose(f, [[0.8, 1 - 0.10 / 0.20, 1.0, 1.0]])   # eq. 7: 10 cm of 20 → 0.5


def test_no_depth_and_cut_off_heads_have_no_height():
    boxes = np.array([[100.0, 0.0, 200.0, 400.0], [300.0, 50.0, 380.0, 400.0]])
    depth = np.full((480, 640), 2500, dtype=np.uint16)
    m = measure(CAMERA, boxes, depth)
    assert math.isnan(m.height_m[0]) and not math.isnan(m.height_m[1])
    m = measure(CAMERA, boxes, None)
    assert np.isnan(m.height_m).all() and np.isnan(m.distance_m).all()
    assert np.isfinite(m.angle_h_deg).all()
    f = feature_matrix(np.array([0.5, 0.5]), m, boxes, Reference(boxes[1], 0.0, 1.8), height_bound_m=0.2,
                       angle_bound_deg=30.0)
    assert np.isnan(f[:, 1]).all() and np.isfinite(f[:, [0, 2, 3]]).all()


def test_location_closeness_and_slack():
    np.testing.assert_allclose(closeness(np.array([0.0, 15.0, -15.0, 45.0]), 30.0), [1.0, 0.5, 0.5, 0.0])
    m = measure(CAMERA, np.array([[0.0, 100.0, 40.0, 400.0]]), None)       # about 27° to the left
    lost = Reference(None, m.angle_h_deg[0] - 20.0, float("nan"), angle_slack_deg=10.0)
    f = feature_matrix(np.array([1.0]), m, np.array([[0.0, 100.0, 40.0, 400.0]]), lost, height_bound_m=0.2,
                       angle_bound_deg=30.0)
    assert f[0, 2] == pytest.approx(1 - 10 / 30) and math.isnan(f[0, 3])   # 20° off, 10° of it allowed


def shirt_image(*colors: tuple[int, int, int], noise: int = 6, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """One 100 × 200 px person per color, side by side, the whole box in that color (plus noise)."""
    rng = np.random.default_rng(seed)
    img = np.zeros((240, 120 * len(colors), 3), dtype=np.uint8)
    boxes = []
    for i, c in enumerate(colors):
        img[20:220, 120 * i + 10:120 * i + 110] = c
        boxes.append([120 * i + 10, 20, 120 * i + 110, 220])
    img = np.clip(img.astype(int) + rng.integers(-noise, noise + 1, img.shape[:2] + (1,)), 0, 255).astype(np.uint8)
    return img, np.array(boxes, dtype=float)


@pytest.mark.parametrize("target", [BLACK, WHITE, BLUE])
def test_color_model_tells_black_white_blue_and_grey_apart(target):
    img, boxes = shirt_image(BLACK, WHITE, BLUE, GREY)
    model = HsvColorModel()
    model.learn(img, boxes[[BLACK, WHITE, BLUE].index(target)])
    f1, _ = model.features(img, boxes)
    expected = np.array([c == target for c in (BLACK, WHITE, BLUE, GREY)], dtype=float)
    np.testing.assert_allclose(f1, expected)


def test_color_area_ratio_of_a_half_blue_half_white_shirt():
    img, boxes = shirt_image(BLUE, BLUE, noise=0)
    x0, y0, x1, y1 = boxes[1].astype(int)
    img[y0:y1, (x0 + x1) // 2:x1] = WHITE        # right half of the second person white
    model = HsvColorModel(roi=(0.0, 0.0, 1.0, 1.0), roi_size=(16, 24))
    model.learn(img, boxes[0])
    f1, _ = model.features(img, boxes)
    np.testing.assert_allclose(f1, [1.0, 0.5])   # 8 of 16 sample columns are blue


def test_skin_in_the_target_roi_does_not_make_red_or_orange_shirts_the_target_colour():
    """Hands and neck are a few per cent of an upper-body ROI, skin-hued like red and orange cloth: the
    configured model must keep them out of the target's colour (at 4 % they were in it)."""
    skin, orange, red = (120, 160, 220), (30, 120, 240), (40, 40, 200)  # BGR: OpenCV hue ≈ 13, 14, 0
    img, boxes = shirt_image(BLUE, BLUE, orange, red, noise=0)
    for x0, y0, x1, y1 in boxes.astype(int):  # a skin-coloured patch (a hand) on every shirt: an eighth of the ROI
        rows, cols = range(int(y0 + 0.18 * (y1 - y0)), int(y0 + 0.5 * (y1 - y0))), (x0 + x1) // 2
        img[rows.start:rows.start + len(rows) // 2, cols:cols + (x1 - x0) // 10] = skin
    model = HsvColorModel.from_config(IdentifierSection())
    model.learn(img, boxes[0])
    f1, _ = model.features(img, boxes)
    assert f1[1] > 0.85 and f1[2] < 0.2 and f1[3] < 0.2, f1


def test_color_model_adapts_online_and_refuses_tiny_boxes():
    img, boxes = shirt_image(BLUE, (200, 200, 20))     # blue (OpenCV hue 111) and cyan (hue 90)
    model = HsvColorModel(rate=0.5)
    model.learn(img, boxes[0])
    assert model.features(img, boxes)[0][1] < 0.5
    for _ in range(3):
        model.learn(img, boxes[1])
    assert model.features(img, boxes)[0][1] == pytest.approx(1.0)
    assert not model.learn(img, np.array([10.0, 20.0, 14.0, 60.0]))
    assert math.isnan(model.features(img, np.array([[10.0, 20.0, 14.0, 60.0]]))[0][0])


def test_a_person_behind_a_nearer_one_has_no_trusted_depth():
    boxes = np.array([[100.0, 150.0, 180.0, 400.0],    # far person (250 px tall)
                      [140.0, 60.0, 260.0, 480.0],     # nearer, taller box, covering half of it
                      [400.0, 150.0, 480.0, 400.0]])   # alone
    assert occluded_by_nearer(boxes, 0.3).tolist() == [True, False, False]
    assert occluded_by_nearer(boxes, 0.6).tolist() == [False, False, False]   # overlap is 40/80 = 0.5
