"""The identifier's per-frame measurements, compiled (numba): box depths, colour bins, overlaps, features.

A frame is a few people: every array is a few hundred numbers, so numpy code spends its time calling numpy
(~100 calls of a few µs each per frame for depths, colour bins, overlaps and features, measured in
bench/identifier.py), not computing. Each loop here does one frame in one call.

Every kernel computes what the numpy code it replaces computed, bit for bit (tests/test_identifier_features_kernels.py):

* :func:`robust_depths` — :func:`common.camera.box_depth_m` over the same grid samples: the medians by an
  exact radix selection on the 16-bit millimetres, not by sorting, so the answer is the same;
* :func:`roi_bins` — ``cv2.resize(..., INTER_NEAREST)`` of each ROI (OpenCV's source column
  ``floor(x · (1 / (dst / src)))``, in the same double arithmetic), then ``cv2.cvtColor(BGR2HSV)``'s integer
  formula (its 12-bit fixed-point division tables; checked on all 2²⁴ colours), then the bins;
* :func:`overlap_matrix`, :func:`modified_iou`, :func:`feature_rows` — the same IEEE operations in the
  same order as the numpy expressions (numba does not reassociate or fuse them without ``fastmath``); NaN
  propagates through min and max as ``np.minimum``/``np.maximum`` propagate it.

Compiled once and cached beside this file (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

HSV_SHIFT = 12  # OpenCV's fixed-point shift in its 8-bit BGR → HSV conversion


@njit(cache=True)
def _max(a: float, b: float) -> float:
    """``np.maximum``: NaN if either is NaN."""
    return a if (a >= b or a != a) else b


@njit(cache=True)
def _min(a: float, b: float) -> float:
    """``np.minimum``: NaN if either is NaN."""
    return a if (a <= b or a != a) else b


# -- depth ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _bucket(counts: np.ndarray, k: int) -> tuple[int, int]:
    """The bucket holding the k-th (0-based) of the counted values, and k's rank within that bucket."""
    b = 0
    while k >= counts[b]:
        k -= counts[b]
        b += 1
    return b, k


@njit(cache=True)
def _fine_counts(a: np.ndarray, n: int, high: int, fine: np.ndarray) -> None:
    """Counts of the low bytes of the values of ``a[:n]`` whose high byte is ``high``."""
    fine[:] = 0
    for j in range(n):
        if a[j] >> 8 == high:
            fine[a[j] & 255] += 1


@njit(cache=True)
def median16(a: np.ndarray, n: int, coarse: np.ndarray, fine: np.ndarray) -> float:
    """Median of the 16-bit values ``a[:n]`` (n ≥ 1): the mean of the two middle values, as
    ``common.camera._run_median`` takes it from its sorted samples. Exact, by a two-pass radix selection
    (counts of the high bytes, then of the low bytes under the middle's): two or three passes over the
    samples however many of them are equal, and few data-dependent branches to mispredict."""
    coarse[:] = 0
    for j in range(n):
        coarse[a[j] >> 8] += 1
    high_lo, k_lo = _bucket(coarse, (n - 1) // 2)
    high_hi, k_hi = _bucket(coarse, n // 2)
    _fine_counts(a, n, high_lo, fine)
    lo = (high_lo << 8) | _bucket(fine, k_lo)[0]
    if high_hi != high_lo:  # the two middle values in different buckets: the upper one is its bucket's first
        _fine_counts(a, n, high_hi, fine)
    hi = (high_hi << 8) | _bucket(fine, k_hi)[0]
    return (lo + hi) / 2.0


@njit(cache=True)
def robust_depths(depth: np.ndarray, bounds: np.ndarray, boxes: np.ndarray, grid_cols: int, grid_rows: int,
                  min_mm: int, max_mm: int, radius_mm: float, min_valid_fraction: float, top_mm: int,
                  out: np.ndarray) -> None:
    """``out[i]``: box i's forward distance (m, 0 = none), as :func:`common.camera.box_depth_m` finds it.

    ``bounds`` (N, 4) are the patches' integer pixel bounds (x0, y0, x1, y1) of the ``boxes``; a box that is not
    finite has no depth. The patch is sampled at columns x0 + ⌊pw·(2j+1) / (2·grid_cols)⌋ (rows alike), each pixel once;
    the samples in [min_mm, max_mm] are valid; the median of the valid ones, then of those within
    ``radius_mm`` of it, is the distance — when at least ``min_valid_fraction`` of the patch's distinct samples
    were valid and the cluster is not empty."""
    h, w = depth.shape
    buf = np.empty(grid_cols * grid_rows, dtype=np.int64)
    near = np.empty(grid_cols * grid_rows, dtype=np.int64)
    coarse = np.empty(256, dtype=np.int64)
    fine = np.empty(256, dtype=np.int64)
    cols = np.empty(grid_cols, dtype=np.int64)
    rows = np.empty(grid_rows, dtype=np.int64)
    for i in range(bounds.shape[0]):
        out[i] = 0.0
        x0, y0, x1, y1 = bounds[i, 0], bounds[i, 1], bounds[i, 2], bounds[i, 3]
        pw, ph = max(x1 - x0, 0), max(y1 - y0, 0)
        distinct = min(pw, grid_cols) * min(ph, grid_rows)
        finite = np.isfinite(boxes[i, 0]) and np.isfinite(boxes[i, 1]) and np.isfinite(boxes[i, 2]) \
            and np.isfinite(boxes[i, 3])
        if not finite or distinct == 0:
            continue
        for j in range(grid_cols):
            cols[j] = x0 + (pw * (2 * j + 1)) // (2 * grid_cols)
        for j in range(grid_rows):
            rows[j] = y0 + (ph * (2 * j + 1)) // (2 * grid_rows)
        n = 0
        # Down the columns: consecutive loads fall on different rows (cache lines, pages), so many are in flight
        # at once. The samples' order is no matter: the medians count them.
        for c in range(grid_cols):
            if c > 0 and cols[c] == cols[c - 1]:
                continue
            cc = min(cols[c], w - 1)
            for r in range(grid_rows):
                if r > 0 and rows[r] == rows[r - 1]:
                    continue
                v = np.int64(depth[min(rows[r], h - 1), cc])
                if min_mm <= v <= max_mm:
                    buf[n] = v
                    n += 1
        if n == 0 or not n >= min_valid_fraction * distinct:
            continue
        first = median16(buf, n, coarse, fine)
        # |v - first| <= r for integer millimetres v: ceil(first - r) <= v <= floor(first + r).
        low = min(max(math.ceil(first - radius_mm), 0), top_mm)
        high = min(max(math.floor(first + radius_mm) + 1, 0), top_mm)
        m = 0
        for j in range(n):
            if low <= buf[j] < high:
                near[m] = buf[j]
                m += 1
        if m == n:  # every valid sample is near the median (a person with nothing behind): the same median
            out[i] = first / 1000.0
        elif m > 0:  # none when the two middle values straddle a gap: no one distance, no depth
            out[i] = median16(near, m, coarse, fine) / 1000.0


# -- colour ----------------------------------------------------------------------------------------------
def hsv_tables() -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's division tables of its 8-bit BGR → HSV (hue range 180): saturation 255/v and hue 30/diff,
    in 12-bit fixed point, rounded half to even as its ``saturate_cast<int>(double)``."""
    i = np.arange(1, 256, dtype=np.float64)
    sdiv = np.zeros(256, dtype=np.int64)
    hdiv = np.zeros(256, dtype=np.int64)
    sdiv[1:] = np.rint((255 << HSV_SHIFT) / i)
    hdiv[1:] = np.rint((180 << HSV_SHIFT) / (6.0 * i))
    return sdiv, hdiv


@njit(cache=True)
def _hue(b: int, g: int, r: int, v: int, diff: int, hdiv: np.ndarray) -> int:
    """OpenCV's hue (0–179) of a pixel with value ``v`` and ``diff`` = v − min."""
    if v == r:
        h = g - b
    elif v == g:
        h = b - r + 2 * diff
    else:
        h = r - g + 4 * diff
    h = (h * hdiv[diff] + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT
    return h + 180 if h < 0 else h


@njit(cache=True)
def _saturation(v: int, diff: int, sdiv: np.ndarray) -> int:
    return (diff * sdiv[v] + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT


@njit(cache=True)
def _hsv(b: int, g: int, r: int, sdiv: np.ndarray, hdiv: np.ndarray) -> tuple[int, int, int]:
    """OpenCV's ``COLOR_BGR2HSV`` of one 8-bit pixel: hue 0–179, saturation and value 0–255."""
    v = max(b, g, r)
    diff = v - min(b, g, r)
    return _hue(b, g, r, v, diff, hdiv), _saturation(v, diff, sdiv), v


@njit(cache=True)
def hsv_of(bgr: np.ndarray, sdiv: np.ndarray, hdiv: np.ndarray, out: np.ndarray) -> None:
    """:func:`_hsv` of every pixel of a (P, 3) uint8 array into ``out`` (P, 3): to check it against OpenCV."""
    for p in range(bgr.shape[0]):
        h, s, v = _hsv(np.int64(bgr[p, 0]), np.int64(bgr[p, 1]), np.int64(bgr[p, 2]), sdiv, hdiv)
        out[p, 0], out[p, 1], out[p, 2] = h, s, v


@njit(cache=True)
def nearest_source(dst: int, src: int, out: np.ndarray) -> None:
    """Source index of each of ``dst`` destination pixels when ``cv2.resize`` maps ``src`` pixels to ``dst``
    with ``INTER_NEAREST``: ⌊x · (1 / (dst / src))⌋, at most src − 1 (OpenCV's resizeNN, in its arithmetic)."""
    inv = 1.0 / (dst / src)
    for x in range(dst):
        out[x] = min(int(math.floor(x * inv)), src - 1)


def bin_tables(hue_bins: int, value_bins: int) -> tuple[np.ndarray, np.ndarray]:
    """The bin of every 8-bit hue (⌊H · hue_bins / 180⌋, at most hue_bins − 1) and of every value
    (hue_bins + ⌊V · value_bins / 256⌋, at most the last): the kernel looks them up instead of dividing."""
    level = np.arange(256, dtype=np.int64)
    return (np.minimum(level * hue_bins // 180, hue_bins - 1),
            hue_bins + np.minimum(level * value_bins // 256, value_bins - 1))


@njit(cache=True)
def _pixel_bin(b: int, g: int, r: int, s_min: int, v_min: int, hue_bin: np.ndarray, value_bin: np.ndarray,
               sdiv: np.ndarray, hdiv: np.ndarray) -> int:
    """A pixel's bin: ``hue_bin[H]`` if chromatic (S ≥ s_min and V ≥ v_min), else ``value_bin[V]`` — :func:`_hsv`'s
    arithmetic without its branches (each case computed, the right one selected), so that the many pixels of a
    frame cost no branch mispredictions: the shirt's edge and the background are no pattern to predict."""
    v = max(b, g, r)
    diff = v - min(b, g, r)
    h_r, h_g, h_b = g - b, b - r + 2 * diff, r - g + 4 * diff
    h = h_r if v == r else (h_g if v == g else h_b)
    h = (h * hdiv[diff] + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT
    h += 180 * (h < 0)
    chromatic = (v >= v_min) & (((diff * sdiv[v] + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT) >= s_min)
    by_hue, by_value = hue_bin[h], value_bin[v]
    return by_hue if chromatic else by_value


@njit(cache=True)
def roi_bins(image: np.ndarray, boxes: np.ndarray, roi: np.ndarray, min_box_px: float, roi_w: int, roi_h: int,
             s_min: int, v_min: int, hue_bin: np.ndarray, value_bin: np.ndarray, sdiv: np.ndarray,
             hdiv: np.ndarray, out: np.ndarray, ok: np.ndarray) -> None:
    """``out[i]`` (roi_h · roi_w,): the colour bin of every pixel of box i's ROI resampled to roi_w × roi_h;
    ``ok[i]``: whether the box and its ROI were large enough (a box not ok is sampled as black, as the numpy
    code's zeroed strip was).

    The ROI is ``roi`` (u0, v0, u1, v1) of the box, its pixel bounds the floor of its low and the ceiling of
    its high edges, within the image. Chromatic pixels (S ≥ s_min and V ≥ v_min) go to ``hue_bin[H]``, the
    others to ``value_bin[V]`` (:func:`bin_tables`)."""
    H, W = image.shape[0], image.shape[1]
    n = boxes.shape[0]
    sx = np.empty(roi_w, dtype=np.int64)
    sy = np.empty(roi_h, dtype=np.int64)
    # Gather every sample of every ROI first, then convert: the gather's loads are independent and few
    # instructions apart, so many cache misses are in flight at once (a frame fresh from the decoder or the
    # detector is seldom all in cache), not the one or two the conversion's long loop body leaves room for.
    pix = np.empty((n, roi_h * roi_w, 3), dtype=np.uint8)
    for i in range(n):
        bw, bh = boxes[i, 2] - boxes[i, 0], boxes[i, 3] - boxes[i, 1]
        lo_x = _max(np.floor(boxes[i, 0] + roi[0] * bw), 0.0)  # np.floor: NaN stays NaN (a bad box is not ok)
        lo_y = _max(np.floor(boxes[i, 1] + roi[1] * bh), 0.0)
        hi_x = _min(np.ceil(boxes[i, 0] + roi[2] * bw), float(W))
        hi_y = _min(np.ceil(boxes[i, 1] + roi[3] * bh), float(H))
        ok[i] = bw >= min_box_px and bh >= min_box_px and hi_x - lo_x >= 2 and hi_y - lo_y >= 2
        if not ok[i]:
            continue
        x0, y0 = int(lo_x), int(lo_y)
        nearest_source(roi_w, int(hi_x) - x0, sx)
        nearest_source(roi_h, int(hi_y) - y0, sy)
        for x in range(roi_w):  # down the columns: consecutive loads fall on different rows (cache lines, pages)
            col = x0 + sx[x]
            for y in range(roi_h):
                row = y0 + sy[y]
                k = y * roi_w + x
                pix[i, k, 0], pix[i, k, 1], pix[i, k, 2] = image[row, col, 0], image[row, col, 1], image[row, col, 2]
    for i in range(n):
        if not ok[i]:
            out[i, :] = value_bin[0]
            continue
        for k in range(roi_h * roi_w):
            out[i, k] = _pixel_bin(np.int64(pix[i, k, 0]), np.int64(pix[i, k, 1]), np.int64(pix[i, k, 2]), s_min,
                                   v_min, hue_bin, value_bin, sdiv, hdiv)


@njit(cache=True)
def member_share(bins: np.ndarray, member: np.ndarray, ok: np.ndarray, out: np.ndarray) -> None:
    """``out[i]``: the share of row i's bins that are ``member`` bins; NaN where not ``ok``."""
    n = bins.shape[1]
    for i in range(bins.shape[0]):
        if not ok[i]:
            out[i] = np.nan
            continue
        count = 0
        for k in range(n):
            count += member[bins[i, k]]
        out[i] = count / n if n else 0.0


@njit(cache=True)
def roi_features(image: np.ndarray, boxes: np.ndarray, roi: np.ndarray, min_box_px: float, roi_w: int, roi_h: int,
                 s_min: int, v_min: int, hue_bin: np.ndarray, value_bin: np.ndarray, sdiv: np.ndarray,
                 hdiv: np.ndarray, member: np.ndarray, learnt: bool, out: np.ndarray, ok: np.ndarray,
                 share: np.ndarray) -> None:
    """:func:`roi_bins`, then f1 (:func:`member_share` of the ``member`` bins; NaN for all before the model has
    ``learnt``) into ``share``: a frame's colour feature in one call."""
    roi_bins(image, boxes, roi, min_box_px, roi_w, roi_h, s_min, v_min, hue_bin, value_bin, sdiv, hdiv, out, ok)
    if learnt:
        member_share(out, member, ok, share)
    else:
        share[:] = np.nan


@njit(cache=True)
def blend_histogram(bins: np.ndarray, hist: np.ndarray, first: bool, rate: float, out: np.ndarray) -> None:
    """``out``: the normalised histogram of ``bins`` (counts / max(their sum, 1)), or with a model already learnt
    (not ``first``) ``(1 − rate)·hist + rate·that`` — ``HsvColorModel.learn_bins``'s numpy expressions (the
    counts are whole numbers: summed in any order, the same)."""
    out[:] = 0.0
    for k in range(bins.shape[0]):
        out[bins[k]] += 1.0
    total = max(float(bins.shape[0]), 1.0)
    keep = 1.0 - rate
    for j in range(out.shape[0]):
        h = out[j] / total
        out[j] = h if first else keep * hist[j] + rate * h


@njit(cache=True)
def spread_members(spread: np.ndarray, hist: np.ndarray, min_mass: float, out: np.ndarray) -> bool:
    """``out``: ``spread @ hist >= min_mass`` (``HsvColorModel.member_bins``) without a BLAS call; False when a row's
    sum lies too near ``min_mass`` to be sure of BLAS's last bit (``out`` is then incomplete: ask numpy).

    BLAS may sum a row's products in any order, with or without fused multiply-adds; every such sum is within
    n·ε·Σ|m·h| of this one (n terms), so the comparison is certain outside twice that."""
    n = hist.shape[0]
    for i in range(spread.shape[0]):
        total = bound = 0.0
        for j in range(n):
            p = spread[i, j] * hist[j]
            total += p
            bound += abs(p)
        tol = 2.0 * (n + 2) * EPS * bound
        if not abs(total - min_mass) > tol:  # NaN: not certain either
            return False
        out[i] = total >= min_mass
    return True


# -- overlaps and features --------------------------------------------------------------------------------
@njit(cache=True)
def _area(b: np.ndarray, i: int) -> float:
    return _max(b[i, 2] - b[i, 0], 0.0) * _max(b[i, 3] - b[i, 1], 0.0)


@njit(cache=True)
def _miou(a0: float, a1: float, a2: float, a3: float, area_a: float,
          b0: float, b1: float, b2: float, b3: float, area_b: float) -> float:
    """|A ∩ B| / min(|A|, |B|) (eq. 10); 0 where the smaller is empty (or not a number)."""
    iw = _max(_min(a2, b2) - _max(a0, b0), 0.0)
    ih = _max(_min(a3, b3) - _max(a1, b1), 0.0)
    smaller = _min(area_a, area_b)
    return iw * ih / smaller if smaller > 0 else 0.0


@njit(cache=True)
def overlap_matrix(b: np.ndarray, out: np.ndarray) -> None:
    """``out[i, j]``: modified IoU of boxes i and j (N, 4); 0 on the diagonal."""
    n = b.shape[0]
    for i in range(n):
        ai = _area(b, i)
        for j in range(n):
            if i == j:
                out[i, j] = 0.0
            else:
                out[i, j] = _miou(b[i, 0], b[i, 1], b[i, 2], b[i, 3], ai, b[j, 0], b[j, 1], b[j, 2], b[j, 3],
                                  _area(b, j))


@njit(cache=True)
def modified_iou(b: np.ndarray, r0: float, r1: float, r2: float, r3: float, out: np.ndarray) -> None:
    """``out[i]``: modified IoU of box i against the box (r0, r1, r2, r3)."""
    ref_area = _max(r2 - r0, 0.0) * _max(r3 - r1, 0.0)
    for i in range(b.shape[0]):
        out[i] = _miou(b[i, 0], b[i, 1], b[i, 2], b[i, 3], _area(b, i), r0, r1, r2, r3, ref_area)


@njit(cache=True)
def occluded(b: np.ndarray, overlaps: np.ndarray, threshold: float, out: np.ndarray) -> None:
    """``out[i]``: whether box i overlaps (mIoU > threshold) a taller box (a nearer person)."""
    n = b.shape[0]
    for i in range(n):
        tall = b[i, 3] - b[i, 1]
        out[i] = False
        for j in range(n):
            if overlaps[i, j] > threshold and b[j, 3] - b[j, 1] > tall:
                out[i] = True
                break


@njit(cache=True)
def finish_measurements(b: np.ndarray, z: np.ndarray, heights: np.ndarray, partial_px_m: float,
                        distance_out: np.ndarray, height_out: np.ndarray) -> None:
    """Distances (NaN without depth) and heights (NaN for a box whose top is at the image's edge, or narrower
    than ``partial_px_m`` / z px: part of a person) from depths ``z`` (0 = none) and raw ``heights``."""
    for i in range(b.shape[0]):
        zi = z[i]
        expected = partial_px_m / (zi if zi > 0 else np.inf)
        partial = b[i, 2] - b[i, 0] < expected
        height_out[i] = heights[i] if (b[i, 1] > 1.0 and not partial) else np.nan
        distance_out[i] = zi if zi > 0 else np.nan


@njit(cache=True)
def feature_rows(color: np.ndarray, height: np.ndarray, angle: np.ndarray, boxes: np.ndarray, ref_height: float,
                 height_bound: float, location: bool, ref_angle: float, angle_slack: float, angle_bound: float,
                 iou: bool, ref_box: np.ndarray, out: np.ndarray) -> None:
    """``out`` (N, 4): color, height closeness, location closeness (NaN unless ``location``), modified IoU
    against ``ref_box`` (NaN unless ``iou``) of every person."""
    ref_area = _max(ref_box[2] - ref_box[0], 0.0) * _max(ref_box[3] - ref_box[1], 0.0)
    for i in range(out.shape[0]):
        out[i, 0] = color[i]
        out[i, 1] = 1.0 - _min(_max(abs(height[i] - ref_height), 0.0), height_bound) / height_bound
        out[i, 2] = np.nan
        if location:
            out[i, 2] = 1.0 - _min(_max(abs(angle[i] - ref_angle) - angle_slack, 0.0), angle_bound) / angle_bound
        out[i, 3] = np.nan
        if iou:
            out[i, 3] = _miou(boxes[i, 0], boxes[i, 1], boxes[i, 2], boxes[i, 3], _area(boxes, i),
                              ref_box[0], ref_box[1], ref_box[2], ref_box[3], ref_area)


# -- a frame's look in one call ---------------------------------------------------------------------------------
EPS = 2.0 ** -52


@njit(cache=True)
def _finite_or_zero(x: float) -> float:
    """``np.nan_to_num(x, nan=0, posinf=0, neginf=0)``."""
    return x if np.isfinite(x) else 0.0


@njit(cache=True)
def _edge(a: float, ma: float, b: float, mb: float) -> tuple[float, bool]:
    """⌊a·ma + b·mb⌋ as ``common.camera.patch_bounds``'s matrix product gives it, and whether that is certain.

    The product's two terms may be summed by BLAS in either order and with or without a fused multiply-add,
    which differ in the last bit: the floor is certain when every such sum has the same one (within a few
    ulps of the exact sum no integer lies), or when a term is exactly 0 (one rounding, however it is done)."""
    p, q = a * ma, b * mb
    s = p + q
    if p == 0.0 or q == 0.0:
        return math.floor(s), True
    tol = 8.0 * EPS * (abs(p) + abs(q))
    lo, hi = math.floor(s - tol), math.floor(s + tol)
    return float(lo), lo == hi


@njit(cache=True)
def patch_bounds_of(boxes: np.ndarray, patch: np.ndarray, w: int, h: int, out: np.ndarray) -> bool:
    """``out`` (N, 4) intp: :func:`common.camera.patch_bounds` of ``boxes`` (the floors of the patch's low
    edges, the ceilings of its high ones, clipped to the w × h image); False when an edge lies too near a whole
    pixel to be sure of BLAS's last bit (``out`` is then incomplete: ask the numpy code)."""
    fx0, fy0, fx1, fy1 = patch[0], patch[1], patch[2], patch[3]
    any_bad = False
    for i in range(boxes.shape[0]):
        for k in range(4):
            if not np.isfinite(boxes[i, k]):
                any_bad = True
    for i in range(boxes.shape[0]):
        b0, b1, b2, b3 = boxes[i, 0], boxes[i, 1], boxes[i, 2], boxes[i, 3]
        if any_bad:  # patch_bounds zeroes every non-finite coordinate (of a frame with any)
            b0, b1, b2, b3 = _finite_or_zero(b0), _finite_or_zero(b1), _finite_or_zero(b2), _finite_or_zero(b3)
        e0, ok0 = _edge(b0, 1 - fx0, b2, fx0)
        e1, ok1 = _edge(b1, 1 - fy0, b3, fy0)
        e2, ok2 = _edge(b0, -(1 - fx1), b2, -fx1)
        e3, ok3 = _edge(b1, -(1 - fy1), b3, -fy1)
        if not (ok0 and ok1 and ok2 and ok3):
            return False
        out[i, 0] = int(min(max(e0, 0.0), float(w)))
        out[i, 1] = int(min(max(e1, 0.0), float(h)))
        out[i, 2] = int(min(max(-e2, 0.0), float(w)))
        out[i, 3] = int(min(max(-e3, 0.0), float(h)))
    return True


@njit(cache=True)
def level_heights(boxes: np.ndarray, z: np.ndarray, fx: float, fy: float, cx: float, cy: float, floor: np.ndarray,
                  norm: float, out: np.ndarray) -> None:
    """:meth:`common.camera.CameraModel.heights_m` of a pinhole camera over a floor with a = c = 0 (``floor`` =
    (a, b, c, d)): the box's top-centre pixel back-projected to depth z, its height above the floor; NaN
    without depth. With a = c = 0 the floor's dot product has one inexact term, so it is the same however BLAS
    sums it (NaN and infinities propagate alike)."""
    a, b, c, d = floor[0], floor[1], floor[2], floor[3]
    sign = 1.0 if b >= 0 else -1.0
    for i in range(boxes.shape[0]):
        zi = z[i]
        u = (boxes[i, 0] + boxes[i, 2]) / 2.0
        x = (u - cx) / fx * zi
        y = (boxes[i, 1] - cy) / fy * zi
        h = -sign * (x * a + y * b + zi * c + d) / norm
        out[i] = h if zi > 0 else np.nan


@njit(cache=True)
def look_kernel(depth: np.ndarray, has_depth: bool, boxes: np.ndarray, stride: int, bounds: np.ndarray,
                bounds_given: bool, patch: np.ndarray, grid_cols: int, grid_rows: int, min_mm: int, max_mm: int,
                radius_mm: float, min_valid_fraction: float, top_mm: int, camera: np.ndarray, floor: np.ndarray,
                partial_px_m: float, occlusion: bool, threshold: float, z: np.ndarray, distance: np.ndarray,
                height: np.ndarray, overlaps: np.ndarray, overlap: np.ndarray, hidden: np.ndarray) -> bool:
    """A frame's measurements in one call: :func:`..features.measure` (distances from the depth image read every
    ``stride``-th pixel, heights over a level floor) and, with ``occlusion``, :func:`..features.look_at`'s
    overlaps: the modified IoU of every pair, each box's largest, and who stands behind a nearer overlapping
    person (no distance or height of their own). ``camera`` = (fx, fy, cx, cy, floor normal's norm).

    False when the patch bounds need the numpy code (:func:`patch_bounds_of`): pass them as ``bounds`` with
    ``bounds_given`` then."""
    n = boxes.shape[0]
    if has_depth and n:
        sb = boxes / stride
        if not bounds_given:
            h, w = depth.shape
            if not patch_bounds_of(sb, patch, w, h, bounds):
                return False
        robust_depths(depth, bounds, sb, grid_cols, grid_rows, min_mm, max_mm, radius_mm, min_valid_fraction,
                      top_mm, z)
    else:
        z[:] = 0.0
    raw = np.empty(n)
    level_heights(boxes, z, camera[0], camera[1], camera[2], camera[3], floor, camera[4], raw)
    finish_measurements(boxes, z, raw, partial_px_m, distance, height)
    if not occlusion:
        return True
    overlap_matrix(boxes, overlaps)
    if n < 2:
        overlap[:] = 0.0
        hidden[:] = False
        return True
    occluded(boxes, overlaps, threshold, hidden)
    for i in range(n):
        m = overlaps[i, 0]
        for j in range(1, n):
            m = _max(m, overlaps[i, j])  # np.max: NaN if any
        overlap[i] = m
        if hidden[i]:
            distance[i] = np.nan
            height[i] = np.nan
    return True


@njit(cache=True)
def column_offsets(boxes: np.ndarray, cx: float, out: np.ndarray) -> None:
    """``out[i]``: cx − u of box i's centre column u = (u_min + u_max) / 2, as numpy computes it: what
    ``CameraModel.horizontal_angle_deg`` takes the arctangent of."""
    for i in range(boxes.shape[0]):
        out[i] = cx - (boxes[i, 0] + boxes[i, 2]) / 2.0


@njit(cache=True)
def paper_kernel(depth: np.ndarray, boxes: np.ndarray, bounds: np.ndarray, patch: np.ndarray, camera: np.ndarray,
                 floor: np.ndarray, ip: np.ndarray, fp: np.ndarray, z: np.ndarray, distance: np.ndarray,
                 height: np.ndarray, overlaps: np.ndarray, overlap: np.ndarray, hidden: np.ndarray, image: np.ndarray,
                 roi: np.ndarray, hue_bin: np.ndarray, value_bin: np.ndarray, sdiv: np.ndarray, hdiv: np.ndarray,
                 member: np.ndarray, bins: np.ndarray, ok: np.ndarray, share: np.ndarray, angles: np.ndarray,
                 ref_box: np.ndarray, feats: np.ndarray) -> bool:
    """The paper mode's frame in one call: :func:`look_kernel` (with occlusion), :func:`roi_features` and
    :func:`feature_rows` of the look's heights and the given ``angles`` — three calls' work for one call's cost
    (a call's arguments cost more than their arithmetic at a frame's size). The scalars are packed:
    ``ip`` = (has depth, stride, bounds given, grid columns, grid rows, min mm, max mm, top mm, ROI width, ROI
    height, S min, V min, colour learnt, location, IoU), ``fp`` = (cluster radius mm, min valid fraction,
    partial px·m, occlusion threshold, min box px, reference height, height bound, reference angle, angle
    slack, angle bound). ``angles`` come in radians (numpy's arctan2 of :func:`column_offsets`) and leave in
    degrees, as ``np.degrees`` gives them (× 180/π). False, having done nothing else but that, when the patch
    bounds need the numpy code (a second call is then given the angles in degrees: ``ip[2]`` set)."""
    if ip[2] == 0:
        for i in range(angles.shape[0]):
            angles[i] = angles[i] * (180.0 / math.pi)
    if not look_kernel(depth, ip[0] != 0, boxes, ip[1], bounds, ip[2] != 0, patch, ip[3], ip[4], ip[5], ip[6],
                       fp[0], fp[1], ip[7], camera, floor, fp[2], True, fp[3], z, distance, height, overlaps,
                       overlap, hidden):
        return False
    roi_features(image, boxes, roi, fp[4], ip[8], ip[9], ip[10], ip[11], hue_bin, value_bin, sdiv, hdiv, member,
                 ip[12] != 0, bins, ok, share)
    feature_rows(share, height, angles, boxes, fp[5], fp[6], ip[13] != 0, fp[7], fp[8], fp[9], ip[14] != 0, ref_box,
                 feats)
    return True
