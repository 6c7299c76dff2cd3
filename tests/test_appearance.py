"""The appearance descriptor: colour gating shared with the identifier, hidden regions masked, one distance."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from common.config import load_config
from workstation_side.appearance import AppearanceDistance, AppearanceExtractor, Descriptors, HsvBinning
from workstation_side.appearance.sampling import resized_pixels
from workstation_side.identifier.color import HsvColorModel

CFG = load_config(None)
IMAGES = np.random.default_rng(0).integers(0, 256, (2, 120, 160, 3), dtype=np.uint8)


def test_regions_are_sampled_exactly_as_cv2_resizes_each_crop():
    rng = np.random.default_rng(1)
    image = IMAGES[0]
    for _ in range(200):
        n = int(rng.integers(1, 6))
        centre = rng.uniform(-20, [180, 140], (n, 2))
        size = rng.uniform(1, 120, (n, 2))
        rois = np.concatenate([centre - size / 2, centre + size / 2], axis=1)
        px, ok = resized_pixels(image, rois, (16, 24))
        for i, (x0, y0, x1, y1) in enumerate(rois.tolist()):
            lo = np.maximum(np.floor([x0, y0]), 0).astype(int)
            hi = np.minimum(np.ceil([x1, y1]), [160, 120]).astype(int)
            if not ok[i]:
                assert (hi - lo).min() < 2
                continue
            crop = image[lo[1]:hi[1], lo[0]:hi[0]]
            assert np.array_equal(px[i].reshape(24, 16, 3), cv2.resize(crop, (16, 24), interpolation=cv2.INTER_NEAREST))


def test_the_gating_is_the_identifier_colour_models():
    model = HsvColorModel.from_config(CFG.identifier)
    binning = HsvBinning.of(CFG.identifier)
    boxes = np.array([[10.0, 5.0, 70.0, 115.0], [60.0, 20.0, 150.0, 100.0]])
    bins, ok = model.bins(IMAGES[1], boxes)
    px, ok2 = resized_pixels(IMAGES[1], model.roi_boxes(boxes), model.roi_size)
    assert ok.all() and ok2.all()
    assert np.array_equal(binning.of_bgr(px), bins)
    # Black, white and grey have no hue: brightness bins; a saturated colour is binned by hue.
    swatches = np.array([[[0, 0, 0], [255, 255, 255], [128, 128, 128], [200, 40, 30], [30, 40, 200]]], dtype=np.uint8)
    b = binning.of_bgr(swatches)[0]
    assert (b[:3] >= binning.hue_bins).all() and (b[3:] < binning.hue_bins).all() and b[3] != b[4]


def person(image: np.ndarray, box: tuple[int, int, int, int], hair, shirt, trousers) -> None:
    u0, v0, u1, v1 = box
    h = v1 - v0
    image[v0:v0 + int(0.14 * h), u0:u1] = hair
    image[v0 + int(0.14 * h):v0 + int(0.52 * h), u0:u1] = shirt
    image[v0 + int(0.52 * h):v1, u0:u1] = trousers


RED, BLUE, GREEN, DARK, JEANS = (30, 30, 200), (200, 60, 30), (40, 170, 40), (25, 25, 25), (120, 70, 40)


def test_the_distance_tells_people_apart_and_ignores_what_a_nearer_person_hides():
    ex, dist = AppearanceExtractor.from_config(CFG), AppearanceDistance(CFG.appearance)
    img = np.full((480, 640, 3), 128, dtype=np.uint8)
    person(img, (40, 60, 120, 300), DARK, RED, JEANS)      # A
    person(img, (440, 40, 540, 340), DARK, GREEN, JEANS)   # B: another shirt
    person(img, (200, 70, 280, 310), DARK, BLUE, JEANS)    # C, half hidden by D
    person(img, (240, 50, 340, 400), DARK, RED, DARK)      # D, nearer (taller box), in front of C
    boxes = np.array([[40, 60, 120, 300], [440, 40, 540, 340], [200, 70, 280, 310], [240, 50, 340, 400]], float)
    d = ex.describe(img, boxes)
    alone = np.full((480, 640, 3), 128, dtype=np.uint8)
    person(alone, (200, 70, 280, 310), DARK, BLUE, JEANS)
    c_alone = ex.describe(alone, boxes[2:3])
    assert 0.4 < d.coverage[2, 1] < 0.6                    # half of C's torso samples are behind D
    assert dist(d[2], c_alone[0]) < 0.05                   # ... and are left out, not averaged in
    blind = ex.describe(img, boxes, nearness=-(boxes[:, 3] - boxes[:, 1]))   # wrong order: D behind C
    assert dist(blind[2], c_alone[0]) > 0.2
    m = dist.matrix(d, d)
    assert m[0, 1] > 0.5                                   # another shirt is another person
    assert m[0, 3] > 0.3                                   # same shirt, other trousers
    assert np.allclose(np.diag(m), 0.0)


def test_hidden_regions_are_invalid_and_the_distance_uses_the_rest_or_nothing():
    ex, dist = AppearanceExtractor.from_config(CFG), AppearanceDistance(CFG.appearance)
    img = np.full((480, 640, 3), 128, dtype=np.uint8)
    person(img, (100, 200, 180, 700), DARK, RED, JEANS)    # legs below the image
    d = ex.describe(img, np.array([[100.0, 200.0, 180.0, 700.0]]), heights_m=np.array([1.8]))
    assert d.valid[0].tolist() == [True, True, False]
    whole = np.full((480, 640, 3), 128, dtype=np.uint8)
    person(whole, (300, 60, 360, 400), DARK, RED, JEANS)
    full = ex.describe(whole, np.array([[300.0, 60.0, 360.0, 400.0]]))
    assert dist(d[0], full[0]) == pytest.approx(0.0, abs=0.02)   # compared on head and torso only
    none = Descriptors(d.hist, np.zeros_like(d.valid), np.full(1, np.nan), d.coverage)
    assert np.isnan(dist(none[0], full[0]))
    taller = d[0].with_height(1.8 + CFG.appearance.height_scale_m)
    assert dist(taller, d[0]) > 0.3                        # a height as different as the scale counts


def test_a_running_descriptor_blends_only_the_regions_it_saw():
    ex = AppearanceExtractor.from_config(CFG)
    img = np.full((480, 640, 3), 128, dtype=np.uint8)
    person(img, (100, 100, 180, 400), DARK, RED, JEANS)
    seen = ex.describe(img, np.array([[100.0, 100.0, 180.0, 400.0]]))[0]
    legs_hidden = ex.describe(img, np.array([[100.0, 100.0, 180.0, 400.0], [60.0, 250.0, 240.0, 470.0]]),
                              nearness=np.array([0.0, 1.0]))[0]   # someone nearer covers the legs
    assert not legs_hidden.valid[2]
    other = seen.blend(legs_hidden, 0.5)
    assert np.allclose(other.hist[2], seen.hist[2]) and other.valid.all()


def test_running_descriptors_blend_in_one_pass_as_each_alone():
    rng = np.random.default_rng(3)
    parts, bins, n = 3, 8, 6
    hist = rng.random((2, n, parts, bins))
    valid = rng.random((2, n, parts)) < 0.6
    valid[0, 0] = False                                  # a running one that has seen nothing yet
    olds = Descriptors(hist[0], valid[0], rng.random(n) + 1.0, valid[0].astype(float))
    news = Descriptors(hist[1], valid[1], rng.random(n) + 1.0, valid[1].astype(float))
    batched = olds.blend(news, 0.3)
    for k in range(n):
        alone = olds[k].blend(news[k], 0.3)
        assert np.array_equal(batched[k].hist, alone.hist) and np.array_equal(batched[k].valid, alone.valid)
        assert batched[k].height_m == alone.height_m == olds.height_m[k]


def person_in_black(light: float) -> np.ndarray:
    """A person in a black jacket, dark grey trousers and black hair, with a face and a blue bag strap, on a mid
    grey wall, under ``light`` times the nominal light (BGR)."""
    image = np.full((120, 160, 3), 128, dtype=np.float64)
    image[5:20, 60:100] = (30, 30, 30)        # hair
    image[12:20, 70:90] = (120, 150, 200)     # face
    image[20:65, 55:105] = (45, 45, 45)       # jacket
    image[20:65, 75:80] = (200, 80, 20)       # a blue strap
    image[65:115, 60:100] = (85, 85, 85)      # trousers
    return np.clip(image * light, 0, 255).astype(np.uint8)


def test_relative_brightness_keeps_dark_clothes_in_their_bins_under_another_light():
    """The same person under 0.6 and 1.3 of the light: binned by brightness over their own brightest tenth, each
    region's histogram stays what it was (Bhattacharyya coefficient ≥ 0.95); binned by brightness alone, the
    black jacket and grey trousers move bins (TUD-Stadtmitte frame 50's 7 people at 0.6 of its light: median
    coefficient 0.99 against 0.79, docs/identifier.md). A dark grey and a black cloth stay apart."""
    box = np.array([[55.0, 5.0, 105.0, 115.0]])
    binning = HsvBinning.of(CFG.identifier, hue_bins=CFG.appearance.hue_bins, value_bins=CFG.appearance.value_bins)

    def coefficients(relative: bool) -> np.ndarray:
        ex = AppearanceExtractor(CFG.appearance, binning, relative_brightness=relative)
        ref = ex.describe(person_in_black(1.0), box).hist[0]
        return np.array([np.sqrt(ref * ex.describe(person_in_black(k), box).hist[0]).sum(axis=1) for k in (0.6, 1.3)])

    assert (coefficients(True) >= 0.95).all(), coefficients(True).round(2)
    assert (coefficients(False)[:, 1:] < 0.5).any(), coefficients(False).round(2)
    ex = AppearanceExtractor(CFG.appearance, binning, relative_brightness=True)
    d = ex.describe(person_in_black(0.6), box).hist[0]
    assert np.sqrt(d[1] * d[2]).sum() < 0.5   # the jacket's bins are not the trousers'
