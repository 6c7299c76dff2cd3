"""The compiled per-frame measurements give what the numpy code they replaced gave, bit for bit.

The references below are that numpy code (the features and colour bins as of main before issue 18 item 3),
and ``common.camera.box_depth_m`` for the depths. Random frames mix what a frame holds and what bad input
looks like: boxes on integer and half pixels (where an edge lands exactly on a pixel boundary), boxes partly
or wholly outside the image, tiny and empty ones, NaN and infinite coordinates, flat depth patches, holes
and out-of-range depth.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from common.camera import CameraModel, Intrinsics, box_depth_m
from workstation_side.identifier import feature_kernels as kernels
from workstation_side.identifier.color import HsvColorModel
from workstation_side.identifier.features import (Measurements, Reference, box_depths, feature_matrix, measure,
                                                  modified_iou, occluded_by_nearer, overlap_matrix, pairwise_overlap)

CAMERA = CameraModel(Intrinsics.from_fov(640, 480, 60.0, 49.5), mount_height_m=1.47)
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")  # NaN and infinite boxes, on purpose


# -- the numpy code the kernels replaced ---------------------------------------------------------------------
def reference_bins(model: HsvColorModel, image_bgr: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rw, rh = model.roi_size
    H, W = image_bgr.shape[:2]
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if not len(b):
        return np.zeros((0, rh * rw), dtype=np.int64), np.zeros(0, dtype=bool)
    with np.errstate(invalid="ignore"):
        rois = model.roi_boxes(b)
        lo = np.maximum(np.floor(rois[:, :2]), 0.0)
        hi = np.minimum(np.ceil(rois[:, 2:]), [W, H])
        ok = ((b[:, 2] - b[:, 0]) >= model.min_box_px) & ((b[:, 3] - b[:, 1]) >= model.min_box_px) \
            & (hi[:, 0] - lo[:, 0] >= 2) & (hi[:, 1] - lo[:, 1] >= 2)
    strip = np.zeros((rh, rw * len(b), 3), dtype=np.uint8)
    for i in np.flatnonzero(ok):
        x0, y0 = lo[i].astype(int)
        x1, y1 = hi[i].astype(int)
        strip[:, i * rw:(i + 1) * rw] = cv2.resize(image_bgr[y0:y1, x0:x1], (rw, rh), interpolation=cv2.INTER_NEAREST)
    hsv = cv2.cvtColor(strip, cv2.COLOR_BGR2HSV).reshape(rh, len(b), rw, 3).transpose(1, 0, 2, 3)
    hsv = hsv.reshape(len(b), rh * rw, 3).astype(np.int32)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    chromatic = (s >= model.s_min) & (v >= model.v_min)
    hue_bin = np.minimum(h * model.hue_bins // 180, model.hue_bins - 1)
    value_bin = model.hue_bins + np.minimum(v * model.value_bins // 256, model.value_bins - 1)
    return np.where(chromatic, hue_bin, value_bin), ok


def reference_overlaps(b: np.ndarray) -> np.ndarray:
    iw = np.maximum(np.minimum(b[:, None, 2], b[None, :, 2]) - np.maximum(b[:, None, 0], b[None, :, 0]), 0.0)
    ih = np.maximum(np.minimum(b[:, None, 3], b[None, :, 3]) - np.maximum(b[:, None, 1], b[None, :, 1]), 0.0)
    area = np.maximum(b[:, 2] - b[:, 0], 0.0) * np.maximum(b[:, 3] - b[:, 1], 0.0)
    smaller = np.minimum(area[:, None], area[None, :])
    m = np.where(smaller > 0, iw * ih / np.where(smaller > 0, smaller, 1.0), 0.0)
    np.fill_diagonal(m, 0.0)
    return m


def reference_iou(b: np.ndarray, ref: np.ndarray) -> np.ndarray:
    r = ref.tolist()
    iw = np.maximum(np.minimum(b[:, 2], r[2]) - np.maximum(b[:, 0], r[0]), 0.0)
    ih = np.maximum(np.minimum(b[:, 3], r[3]) - np.maximum(b[:, 1], r[1]), 0.0)
    area = np.maximum(b[:, 2] - b[:, 0], 0.0) * np.maximum(b[:, 3] - b[:, 1], 0.0)
    ref_area = max(r[2] - r[0], 0.0) * max(r[3] - r[1], 0.0)
    smaller = np.minimum(area, ref_area)
    return np.where(smaller > 0, iw * ih / np.where(smaller > 0, smaller, 1.0), 0.0)


def reference_closeness(diff: np.ndarray, bound: float) -> np.ndarray:
    return 1.0 - np.minimum(np.abs(diff), bound) / bound


def reference_features(color, m: Measurements, boxes, ref: Reference, height_bound_m, angle_bound_deg, use_location):
    f = np.full((len(color), 4), np.nan)
    f[:, 0] = color
    f[:, 1] = reference_closeness(m.height_m - ref.height_m, height_bound_m)
    if use_location and (ref.box is not None or not np.isnan(ref.angle_h_deg)):
        f[:, 2] = reference_closeness(np.maximum(np.abs(m.angle_h_deg - ref.angle_h_deg) - ref.angle_slack_deg, 0.0),
                                      angle_bound_deg)
    if use_location and ref.box is not None:
        f[:, 3] = reference_iou(boxes, ref.box)
    return f


def reference_measure(camera: CameraModel, b: np.ndarray, depth_mm: np.ndarray | None, stride: int) -> Measurements:
    z = box_depth_m(depth_mm[::stride, ::stride], b / stride) if depth_mm is not None else np.zeros(len(b))
    heights = camera.heights_m(b, z)
    with np.errstate(invalid="ignore"):
        partial = (b[:, 2] - b[:, 0]) < 0.5 * camera.intrinsics.fx * 0.45 / np.where(z > 0, z, np.inf)
        heights = np.where((b[:, 1] > 1.0) & ~partial, heights, np.nan)
    return Measurements(np.where(z > 0, z, np.nan), heights, camera.horizontal_angle_deg((b[:, 0] + b[:, 2]) / 2.0))


# -- random frames ----------------------------------------------------------------------------------------------
def random_boxes(rng: np.random.Generator, n: int, w: int = 640, h: int = 480) -> np.ndarray:
    """People-like boxes, on integer, half and arbitrary pixels; some cut by or outside the image, some tiny."""
    u0 = rng.uniform(-60, w, n)
    v0 = rng.uniform(-30, h * 0.6, n)
    bw = rng.choice([rng.uniform(0, 8), rng.uniform(8, 60), rng.uniform(60, 300)], n)
    bh = bw * rng.uniform(1.5, 3.5, n)
    b = np.stack([u0, v0, u0 + bw, v0 + bh], axis=1)
    kind = rng.integers(0, 3)
    if kind == 1:
        b = np.round(b)
    elif kind == 2:
        b = np.round(b * 2) / 2
    return b


def random_depth(rng: np.random.Generator, w: int = 640, h: int = 480) -> np.ndarray:
    """Flat people at a few distances over a noisy background, with holes and out-of-range pixels."""
    depth = rng.integers(500, 9000, (h, w)).astype(np.uint16)
    for _ in range(rng.integers(1, 6)):
        x, y = rng.integers(0, w - 20), rng.integers(0, h - 40)
        depth[y:y + rng.integers(20, 300), x:x + rng.integers(10, 200)] = rng.integers(300, 12500)
    holes = rng.random((h, w)) < rng.choice([0.0, 0.3, 0.95])
    depth[holes] = 0
    depth[rng.random((h, w)) < 0.02] = 65535
    return depth


def bad_boxes(rng: np.random.Generator) -> np.ndarray:
    b = random_boxes(rng, 4)
    b[0, rng.integers(0, 4)] = np.nan
    b[1, rng.integers(0, 4)] = np.inf
    b[2, rng.integers(0, 4)] = -np.inf
    b[3] = [100.0, 100.0, 100.0, 300.0]  # empty
    return b


# -- tests -------------------------------------------------------------------------------------------------------
def test_hsv_is_opencvs_for_every_8_bit_colour():
    sdiv, hdiv = kernels.hsv_tables()
    step = 1 << 20
    for start in range(0, 1 << 24, step):
        c = np.arange(start, start + step, dtype=np.uint32)
        bgr = np.stack([c & 255, (c >> 8) & 255, c >> 16], axis=1).astype(np.uint8)
        ours = np.empty_like(bgr)
        kernels.hsv_of(bgr, sdiv, hdiv, ours)
        theirs = cv2.cvtColor(bgr.reshape(1024, 1024, 3), cv2.COLOR_BGR2HSV).reshape(-1, 3)
        assert np.array_equal(ours, theirs), f"colours from {start} differ"


def test_nearest_sampling_is_cv2_resize_inter_nearest():
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, (480, 640), dtype=np.uint8)
    cols, rows = np.empty(16, dtype=np.int64), np.empty(24, dtype=np.int64)
    for size in range(1, 641):
        w, h = size, max(1, (size * 7) % 480)
        kernels.nearest_source(16, w, cols)
        kernels.nearest_source(24, h, rows)
        want = cv2.resize(image[:h, :w], (16, 24), interpolation=cv2.INTER_NEAREST)
        assert np.array_equal(image[rows[:, None], cols[None, :]], want), (w, h)


@pytest.mark.parametrize("seed", range(6))
def test_colour_bins_and_area_ratio_are_the_numpy_codes(seed):
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    image[100:400, 50:300] = rng.integers(0, 256, 3)  # a flat shirt
    model = HsvColorModel()
    for boxes in (random_boxes(rng, 12), bad_boxes(rng), np.zeros((0, 4))):
        bins, ok = model.bins(image, boxes)
        want_bins, want_ok = reference_bins(model, image, boxes)
        assert np.array_equal(ok, want_ok) and np.array_equal(bins, want_bins)
    boxes = random_boxes(rng, 8)
    bins, ok = model.bins(image, boxes)
    model.learn_bins(bins[np.flatnonzero(ok)[0]])
    want = np.where(ok, model.member_bins()[bins].mean(axis=1), np.nan)
    assert np.array_equal(model.area_ratio(bins, ok), want, equal_nan=True)
    assert np.isnan(model.area_ratio(bins, ok)[~ok]).all()
    for b in (boxes, bad_boxes(rng), np.zeros((0, 4))):  # bins and f1 in one call: the two calls' answers
        f1, got_bins = model.features(image, b)
        bins, ok = model.bins(image, b)
        assert np.array_equal(got_bins, bins) and np.array_equal(f1, model.area_ratio(bins, ok), equal_nan=True)
    f1, _ = HsvColorModel().features(image, boxes)
    assert np.isnan(f1).all()  # nothing learnt yet


def test_colour_bins_read_a_view_of_the_image():
    rng = np.random.default_rng(7)
    big = rng.integers(0, 256, (600, 800, 3), dtype=np.uint8)
    view = big[50:530, 100:740]                      # not contiguous
    boxes = random_boxes(rng, 6)
    model = HsvColorModel()
    assert np.array_equal(model.bins(view, boxes)[0], reference_bins(model, np.ascontiguousarray(view), boxes)[0])
    with pytest.raises(TypeError, match="8-bit"):
        model.bins(view.astype(np.float32), boxes)


@pytest.mark.parametrize("seed", range(8))
def test_box_depths_are_box_depth_m(seed):
    rng = np.random.default_rng(100 + seed)
    depth = random_depth(rng)
    for boxes in (random_boxes(rng, 10), bad_boxes(rng), np.zeros((0, 4))):
        for stride in (1, 2, 3):
            view, b = depth[::stride, ::stride], boxes / stride
            assert np.array_equal(box_depths(view, b), box_depth_m(view, b)), stride


def test_box_depths_of_flat_patches_and_a_gap():
    depth = np.zeros((480, 640), dtype=np.uint16)
    depth[:, :320] = 2000
    depth[:, 320:] = 6000                            # the box straddles a 4 m gap: no one distance
    boxes = np.array([[100.0, 50.0, 200.0, 400.0], [250.0, 50.0, 390.0, 400.0], [500.0, 10.0, 600.0, 300.0]])
    got = box_depths(depth, boxes)
    assert np.array_equal(got, box_depth_m(depth, boxes))
    assert got.tolist() == [2.0, 0.0, 6.0]


@pytest.mark.parametrize("seed", range(6))
def test_overlaps_occlusion_and_features_are_the_numpy_codes(seed):
    rng = np.random.default_rng(200 + seed)
    for boxes in (random_boxes(rng, 7), bad_boxes(rng), random_boxes(rng, 1)):
        m = overlap_matrix(boxes)
        assert np.array_equal(m, reference_overlaps(boxes), equal_nan=True)
        ref_box = random_boxes(rng, 1)[0]
        assert np.array_equal(modified_iou(boxes, ref_box), reference_iou(boxes, ref_box), equal_nan=True)
        if len(boxes) > 1:
            tall = boxes[:, 3] - boxes[:, 1]
            want = np.any((m > 0.3) & (tall[None, :] > tall[:, None]), axis=1)
            assert np.array_equal(occluded_by_nearer(boxes, 0.3, m), want)
            assert np.array_equal(pairwise_overlap(boxes), m.max(axis=1))
        meas = Measurements(rng.uniform(1, 6, len(boxes)), np.where(rng.random(len(boxes)) < 0.3, np.nan,
                                                                    rng.uniform(1.4, 2.0, len(boxes))),
                            rng.uniform(-40, 40, len(boxes)))
        color = np.where(rng.random(len(boxes)) < 0.2, np.nan, rng.random(len(boxes)))
        for ref in (Reference(ref_box, 3.0, 1.75), Reference(None, -5.0, 1.7, angle_slack_deg=4.0),
                    Reference(None), Reference(ref_box, float("nan"), float("nan"), 2.0)):
            for use_location in (True, False):
                got = feature_matrix(color, meas, boxes, ref, height_bound_m=0.2, angle_bound_deg=30.0,
                                     use_location=use_location)
                want = reference_features(color, meas, boxes, ref, 0.2, 30.0, use_location)
                assert np.array_equal(got, want, equal_nan=True)


def _same_measurements(got: Measurements, want: Measurements) -> None:
    for a, b in zip((got.distance_m, got.height_m, got.angle_h_deg),
                    (want.distance_m, want.height_m, want.angle_h_deg)):
        assert np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("seed", range(4))
def test_measure_is_the_numpy_code(seed):
    rng = np.random.default_rng(300 + seed)
    depth = random_depth(rng)
    for boxes in (random_boxes(rng, 9), bad_boxes(rng)):
        for d, stride in ((depth, 1), (depth, 2), (None, 2)):
            _same_measurements(measure(CAMERA, boxes, d, depth_stride=stride),
                               reference_measure(CAMERA, boxes, d, stride))


def test_median16_is_numpys_median():
    rng = np.random.default_rng(11)
    coarse, fine = np.empty(256, dtype=np.int64), np.empty(256, dtype=np.int64)
    cases = [np.array([255, 256]), np.array([255, 256, 300, 10]), np.array([7]), np.full(512, 4000)]
    cases += [rng.integers(lo, lo + span, n) for n in (1, 2, 3, 64, 511, 512) for lo, span in ((150, 12000), (1000, 300))]
    for a in cases:
        buf = a.astype(np.int64).copy()
        assert kernels.median16(buf, len(buf), coarse, fine) == np.median(a), a


def test_occluded_only_above_the_threshold():
    boxes = np.array([[0.0, 0.0, 10.0, 10.0], [7.0, 0.0, 17.0, 20.0]])   # 30 px² of the smaller's 100: 0.3
    m = overlap_matrix(boxes)
    assert m[0, 1] == 0.3
    assert occluded_by_nearer(boxes, 0.3, m).tolist() == [False, False]
    assert occluded_by_nearer(boxes, 0.29, m).tolist() == [True, False]     # the shorter box is behind


# -- the frame's look in one compiled call (look_kernel) against the step-by-step code -------------------------
def _same_look(got, want) -> None:
    _same_measurements(got.meas, want.meas)
    for a, b in ((got.overlap, want.overlap), (got.visible, want.visible)):
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("seed", range(6))
def test_look_at_in_one_call_is_the_step_by_step_code(seed):
    from types import SimpleNamespace

    from workstation_side.identifier.features import look_at, look_at_numpy
    rng = np.random.default_rng(400 + seed)
    depth = random_depth(rng)
    for boxes in (random_boxes(rng, 9), bad_boxes(rng), random_boxes(rng, 1), np.zeros((0, 4)),
                  np.round(random_boxes(rng, 12))):  # whole pixels: edges near a whole pixel ask the numpy code
        for d in (depth, None):
            for stride in (1, 2, 3):
                cfg = SimpleNamespace(depth_stride=stride, overlap_ambiguous=0.3)
                obs = SimpleNamespace(boxes=boxes, depth=d, visible=None)
                _same_look(look_at(CAMERA, obs, cfg), look_at_numpy(CAMERA, obs, cfg))
                _same_measurements(measure(CAMERA, boxes, d, depth_stride=stride),
                                   reference_measure(CAMERA, boxes, d, stride))


def test_patch_bounds_in_the_kernel_are_blas_or_ask_for_it():
    """Edges near a whole pixel are refused (the numpy code gives them); every other is patch_bounds' own."""
    from common.camera import patch_bounds
    rng = np.random.default_rng(7)
    patch = np.array([0.35, 0.15, 0.65, 0.55])
    for kind in range(3):
        refused = 0
        for _ in range(300):
            boxes = rng.uniform(-50, 700, (8, 4))
            boxes[:, 2:] += np.abs(boxes[:, :2])
            boxes = np.round(boxes) if kind == 1 else (np.round(boxes * 2) / 2 if kind == 2 else boxes)
            out = np.empty((8, 4), dtype=np.intp)
            if kernels.patch_bounds_of(np.ascontiguousarray(boxes), patch, 320, 240, out):
                assert np.array_equal(out, patch_bounds(boxes, tuple(patch), 320, 240))
            else:
                refused += 1
        assert refused < 300 if kind else refused == 0, kind  # only boxes on whole or half pixels are ever refused


def test_heights_of_a_tilted_floor_and_the_linear_model_are_the_numpy_codes():
    from types import SimpleNamespace

    from common.camera import FloorPlane
    from workstation_side.identifier.features import look_at, look_at_numpy
    rng = np.random.default_rng(8)
    depth = random_depth(rng)
    boxes = random_boxes(rng, 9)
    cfg = SimpleNamespace(depth_stride=2, overlap_ambiguous=0.3)
    obs = SimpleNamespace(boxes=boxes, depth=depth, visible=None)
    for cam in (CameraModel(CAMERA.intrinsics, floor=FloorPlane(0.05, 0.99, 0.1, -1.4)),
                CameraModel(CAMERA.intrinsics, angle_model="linear"),
                CameraModel(CAMERA.intrinsics, floor=FloorPlane(0.0, 0.7, 0.0, -1.0))):
        _same_look(look_at(cam, obs, cfg), look_at_numpy(cam, obs, cfg))


def test_learning_bins_in_one_call_is_the_numpy_blend():
    rng = np.random.default_rng(9)
    model, want = HsvColorModel(rate=0.07), None
    for _ in range(30):
        bins = rng.integers(0, model.n_bins, rng.choice([0, 1, 384]))
        counts = np.bincount(bins, minlength=model.n_bins).astype(np.float64)
        h = counts / max(counts.sum(), 1.0)
        want = h if want is None else (1.0 - model.rate) * want + model.rate * h
        model.learn_bins(bins)
        assert np.array_equal(model.hist, want)


@pytest.mark.parametrize("seed", range(4))
def test_the_paper_modes_frame_in_one_call_is_the_three_calls(seed):
    from types import SimpleNamespace

    from workstation_side.identifier.features import look_at_numpy, paper_look
    rng = np.random.default_rng(500 + seed)
    depth = random_depth(rng)
    image = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    image[100:400, 50:300] = rng.integers(0, 256, 3)
    learnt = HsvColorModel()
    learnt.learn(image, np.array([60.0, 90.0, 290.0, 420.0]))
    cfg = SimpleNamespace(depth_stride=2, overlap_ambiguous=0.3, height_bound_m=0.2, angle_bound_deg=30.0)
    ref_box = random_boxes(rng, 1)[0]
    refs = (Reference(ref_box, 3.0, 1.75), Reference(None, -5.0, 1.7, angle_slack_deg=4.0), Reference(None))
    for boxes in (random_boxes(rng, 7), bad_boxes(rng), np.round(random_boxes(rng, 9)), np.zeros((0, 4))):
        for d in (depth, None):
            for color in (learnt, HsvColorModel()):
                for ref, use_location in zip(refs, (True, True, False)):
                    obs = SimpleNamespace(boxes=boxes, depth=d, visible=None, color=image)
                    look, f1, bins, feats = paper_look(CAMERA, obs, cfg, color, ref, use_location=use_location)
                    want_look = look_at_numpy(CAMERA, obs, cfg)
                    want_f1, want_bins = color.features(image, boxes)
                    _same_look(look, want_look)
                    assert np.array_equal(f1, want_f1, equal_nan=True) and np.array_equal(bins, want_bins)
                    want = feature_matrix(want_f1, want_look.meas, boxes, ref, height_bound_m=0.2,
                                          angle_bound_deg=30.0, use_location=use_location)
                    assert np.array_equal(feats, want, equal_nan=True)


def test_member_bins_are_the_spread_histograms_matrix_product():
    """The compiled member bins are numpy's ``spread @ hist >= min_mass``, also for sums within an ulp of the bar
    (those are left to numpy: BLAS may sum a row in another order)."""
    rng = np.random.default_rng(5)
    model = HsvColorModel()
    spread = model._spread()
    near = 0
    for trial in range(300):
        hist = rng.dirichlet(np.full(model.n_bins, 0.3))
        if trial % 3 == 0:  # scale so that one bin's spread sum lands on the bar, within a few ulps
            i = rng.integers(model.n_bins)
            hist *= model.min_mass / (spread[i] @ hist)
        model.hist, model._member = hist, None
        got = model.member_bins()
        assert np.array_equal(got, spread @ hist >= model.min_mass)
        near += not kernels.spread_members(spread, hist, model.min_mass, np.empty(model.n_bins, dtype=np.bool_))
    assert near > 0  # the fallback was exercised
