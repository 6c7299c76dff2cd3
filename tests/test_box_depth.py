"""Box depths of a whole frame in one pass: the same medians as box by box, whatever the boxes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.camera import box_depth_m, box_depths_m


def per_box_reference(depth_mm: np.ndarray, boxes: np.ndarray, *, patch=(0.35, 0.15, 0.65, 0.55),
                      own: bool = False) -> np.ndarray:
    """The definition, one box at a time with np.median: median of the valid torso pixels, then the median of
    those within 0.3 m of it; 0 without enough valid pixels or without such a cluster. ``own``: only the
    pixels whose centre lies inside no other box count (the valid fraction still of the whole patch)."""
    h, w = depth_mm.shape
    cu, cv = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    out = np.zeros(len(boxes))
    for i, (u0, v0, u1, v1) in enumerate(boxes.tolist()):
        bw, bh = u1 - u0, v1 - v0
        x0, x1 = min(max(math.floor(u0 + patch[0] * bw), 0), w), min(max(math.ceil(u0 + patch[2] * bw), 0), w)
        y0, y1 = min(max(math.floor(v0 + patch[1] * bh), 0), h), min(max(math.ceil(v0 + patch[3] * bh), 0), h)
        if x1 <= x0 or y1 <= y0:
            continue
        roi = depth_mm[y0:y1, x0:x1]
        keep = (roi >= 150) & (roi <= 12000)
        if own:
            for j, (a0, b0, a1, b1) in enumerate(boxes.tolist()):
                if j != i:
                    keep &= ~((cu[y0:y1, x0:x1] > a0) & (cu[y0:y1, x0:x1] < a1) & (cv[y0:y1, x0:x1] > b0)
                              & (cv[y0:y1, x0:x1] < b1))
        vals = roi[keep].astype(np.float64)
        if vals.size == 0 or vals.size < 0.1 * roi.size:
            continue
        near = vals[np.abs(vals - np.median(vals)) <= 300.0]
        if near.size:
            out[i] = np.median(near) / 1000.0
    return out


def random_scene(rng: np.random.Generator, max_box: float) -> tuple[np.ndarray, np.ndarray]:
    h, w = rng.integers(40, 240, 2)
    depth = rng.integers(0, 13000, (h, w)).astype(np.uint16)
    if rng.random() < 0.5:                            # two surfaces: person and wall behind
        depth = np.where(rng.random((h, w)) < rng.random(), rng.integers(1000, 1200, (h, w)),
                         rng.integers(3000, 3400, (h, w))).astype(np.uint16)
    depth[rng.random((h, w)) < rng.random()] = 0      # holes
    n = int(rng.integers(0, 9))
    centre = rng.uniform(-20, [w + 20, h + 20], (n, 2))
    size = rng.uniform(1, max_box, (n, 2))
    return depth, np.concatenate([centre - size / 2, centre + size / 2], axis=1)


def test_small_patches_give_exactly_the_per_box_medians():
    rng = np.random.default_rng(4)
    for _ in range(400):
        depth, boxes = random_scene(rng, 45.0)          # patches within the default 16 x 32 sample grid
        assert np.array_equal(box_depth_m(depth, boxes), per_box_reference(depth, boxes))


def test_own_depths_are_the_medians_of_the_patch_pixels_no_other_box_covers():
    rng = np.random.default_rng(6)
    for _ in range(300):
        depth, boxes = random_scene(rng, 45.0)
        boxes = boxes[np.isfinite(boxes).all(axis=1)]
        got = box_depths_m(depth, boxes)
        assert np.array_equal(got.patch, per_box_reference(depth, boxes))
        assert np.array_equal(got.own, per_box_reference(depth, boxes, own=True))


def test_a_person_half_hidden_behind_a_nearer_one_gets_their_own_distance():
    depth = np.full((120, 160), 6000, dtype=np.uint16)       # a far wall
    depth[:, 40:80] = 4000                                   # the far person
    depth[:, 58:100] = 1500                                  # a nearer person covering most of their right half
    boxes = np.array([[40.0, 10.0, 80.0, 110.0], [58.0, 5.0, 100.0, 118.0]])
    got = box_depths_m(depth, boxes)
    assert got.patch.tolist() == [1.5, 1.5]                  # the torso patch sees mostly the nearer coat
    assert got.own.tolist() == [4.0, 1.5]                    # outside the nearer box: the far person


def test_a_large_patch_is_sampled_evenly_and_keeps_its_distance():
    rng = np.random.default_rng(5)
    depth = (2500 + rng.normal(0, 15, (480, 640))).astype(np.uint16)
    depth[:, 300:] = 6000                               # a wall behind the right half of the box
    depth[rng.random(depth.shape) < 0.3] = 0
    box = np.array([[150.0, 40.0, 420.0, 470.0]])       # a near person: a 82 x 172 px torso patch
    assert box_depth_m(depth, box)[0] == pytest.approx(per_box_reference(depth, box)[0], abs=0.01)
    exact = box_depth_m(depth, box, grid=(128, 256))    # a grid larger than the patch: every pixel once
    assert exact[0] == per_box_reference(depth, box)[0]


def test_boxes_outside_the_image_or_not_finite_have_no_depth():
    depth = np.full((100, 100), 2000, dtype=np.uint16)
    boxes = np.array([[200.0, 10.0, 260.0, 90.0], [-80.0, 10.0, -20.0, 90.0], [np.nan, 0.0, 50.0, 50.0],
                      [10.0, 10.0, 60.0, 90.0]])
    assert box_depth_m(depth, boxes).tolist() == [0.0, 0.0, 0.0, 2.0]
    assert box_depth_m(depth, np.zeros((0, 4))).shape == (0,)
