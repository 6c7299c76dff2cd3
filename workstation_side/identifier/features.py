"""The four features of every person in a frame, against the target's last tracked state.

f1 color area ratio (eq. 1, see :mod:`.color`), f2 height difference (eq. 6–7), f3 horizontal
angle difference (eq. 8–9), f4 modified IoU (eq. 10). All in [0, 1], NaN where unknown (no
valid depth, no usable ROI, or no reference yet). Geometry comes from :mod:`common.camera`:
the box centre is (u_min + u_max)/2 (eq. 2 corrected), heights need a valid depth.

The loops over a frame's people (depths, overlaps, features) are compiled (:mod:`.feature_kernels`), and
give what the numpy expressions they replaced gave, bit for bit: a frame costs a few calls, not a hundred.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from common.camera import TOP_MM, patch_bounds  # the same patches as box_depth_m's, bit for bit
from common.camera import CameraModel, box_depth_m
from workstation_side.identifier import feature_kernels as kernels

COLOR, HEIGHT, LOCATION, IOU = range(4)
_DEPTH_OPTIONS = box_depth_m.__kwdefaults__  # box_depth_m's own defaults: box_depths gives its answers
if not 0 <= _DEPTH_OPTIONS["min_mm"] <= _DEPTH_OPTIONS["max_mm"] < TOP_MM:  # the kernel's medians are of 16-bit values
    raise ValueError(f"box_depth_m's depth range {_DEPTH_OPTIONS['min_mm']}..{_DEPTH_OPTIONS['max_mm']} mm is not 16-bit")
N_FEATURES = 4
PERSON_WIDTH_M = 0.45  # a person's width with the arms, as a box shows it
PARTIAL_WIDTH = 0.5    # a box narrower than this share of that at its distance shows only part of a person


@dataclass(frozen=True)
class Measurements:
    """What the camera says about each person: forward distance, height, horizontal angle (NaN = unknown)."""

    distance_m: np.ndarray
    height_m: np.ndarray
    angle_h_deg: np.ndarray


@dataclass(frozen=True)
class Reference:
    """The target state features are measured against: last (or predicted) box and angle, and height."""

    box: np.ndarray | None = None
    angle_h_deg: float = float("nan")
    height_m: float = float("nan")
    angle_slack_deg: float = 0.0  # how far the target may have moved unseen: differences within it count as 0


def box_depths(depth_mm: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """:func:`common.camera.box_depth_m` with its defaults (the same grid samples, the same exact medians, so
    the same distances), compiled: one call per frame instead of ~30 numpy calls."""
    b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    out = np.zeros(len(b))
    if not len(b):
        return out
    h, w = depth_mm.shape[:2]
    o = _DEPTH_OPTIONS
    kernels.robust_depths(depth_mm, patch_bounds(b, o["patch"], w, h), b, o["grid"][0], o["grid"][1], o["min_mm"],
                          o["max_mm"], o["cluster_m"] * 1000.0, o["min_valid_fraction"], TOP_MM, out)
    return out


def measure(camera: CameraModel, boxes: np.ndarray, depth_mm: np.ndarray | None, *,
            depth_stride: int = 1) -> Measurements:
    """Distances from the depth image (robust, see ``box_depth_m``), heights and angles of all boxes.

    ``depth_stride`` > 1 reads every n-th depth pixel in both directions (a view, no copy): the
    medians of a torso patch stay the same, for a fraction of the work. A box whose top touches
    the image's top edge has no height: the head is cut off; nor does one much narrower than a person at
    its distance (a sliver at the image's side or beside a door frame): what is left of a person half out
    of view (a shoulder, an arm) need not reach up to the head.
    """
    return _look(camera, boxes, depth_mm, depth_stride, None)[0]


def measure_numpy(camera: CameraModel, boxes: np.ndarray, depth_mm: np.ndarray | None, *,
                  depth_stride: int = 1) -> Measurements:
    """:func:`measure` a few compiled calls at a time, through ``common.camera``'s numpy code: what it gives for any
    camera (a tilted floor, the linear angle model), and the reference it is held to."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if depth_mm is not None and len(b):
        s = max(int(depth_stride), 1)
        z = box_depths(depth_mm[::s, ::s], b / s)
    else:
        z = np.zeros(len(b))
    distance, heights = np.empty(len(b)), np.empty(len(b))
    kernels.finish_measurements(np.ascontiguousarray(b), z, camera.heights_m(b, z),
                                PARTIAL_WIDTH * camera.intrinsics.fx * PERSON_WIDTH_M, distance, heights)
    angles = camera.horizontal_angle_deg((b[:, 0] + b[:, 2]) / 2.0)  # the box centre's column
    return Measurements(distance, heights, angles)


_NO_DEPTH = np.zeros((1, 1), dtype=np.uint16)
_PATCH = np.asarray(_DEPTH_OPTIONS["patch"], dtype=np.float64)
_cameras: "weakref.WeakKeyDictionary[CameraModel, tuple]" = weakref.WeakKeyDictionary()


def _camera_constants(camera: CameraModel) -> np.ndarray | None:
    """(fx, fy, cx, cy, the floor normal's norm) and the floor (a, b, c, d) of a pinhole camera over a floor
    with a = c = 0 (every level camera's), which the compiled heights reproduce bit for bit; None otherwise."""
    entry = _cameras.get(camera)
    if entry is None or entry[0] is not camera.intrinsics or entry[1] is not camera.floor \
            or entry[2] != camera.angle_model:
        k, f = camera.intrinsics, camera.floor
        consts = None
        if camera.angle_model == "pinhole" and f.a == 0.0 and f.c == 0.0:
            norm = float(np.linalg.norm(np.array([f.a, f.b, f.c], dtype=np.float64)))  # as FloorPlane.height_of
            consts = (np.array([k.fx, k.fy, k.cx, k.cy, norm]), np.array([f.a, f.b, f.c, f.d]))
        entry = _cameras[camera] = (camera.intrinsics, camera.floor, camera.angle_model, consts)
    return entry[3]


def _look(camera: CameraModel, boxes: np.ndarray, depth_mm: np.ndarray | None, depth_stride: int,
          threshold: float | None) -> tuple[Measurements, np.ndarray, np.ndarray]:
    """Measurements, and with an occlusion ``threshold`` the overlaps of :func:`look_at` (each box's largest mIoU
    with another; the measurements of people behind a nearer one dropped): one compiled call per frame."""
    b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = len(b)
    consts = _camera_constants(camera)
    if consts is None:  # another camera model: the numpy code
        m = measure_numpy(camera, b, depth_mm, depth_stride=depth_stride)
        if threshold is None:
            return m, np.zeros(0), np.zeros(n, dtype=bool)
        pairs = overlap_matrix(b)
        hidden = occluded_by_nearer(b, threshold, pairs)
        if hidden.any():
            m = Measurements(np.where(hidden, np.nan, m.distance_m), np.where(hidden, np.nan, m.height_m),
                             m.angle_h_deg)
        return m, pairwise_overlap(b, pairs), hidden
    s = max(int(depth_stride), 1)
    depth = _NO_DEPTH if depth_mm is None else depth_mm[::s, ::s]
    bounds = np.empty((n, 4), dtype=np.intp)
    z, distance, height = np.empty(n), np.empty(n), np.empty(n)
    pairs, overlap, hidden = np.empty((n, n)), np.empty(n), np.empty(n, dtype=np.bool_)
    o = _DEPTH_OPTIONS
    args = (o["grid"][0], o["grid"][1], o["min_mm"], o["max_mm"], o["cluster_m"] * 1000.0, o["min_valid_fraction"],
            TOP_MM, consts[0], consts[1], PARTIAL_WIDTH * camera.intrinsics.fx * PERSON_WIDTH_M,
            threshold is not None, 0.0 if threshold is None else float(threshold), z, distance, height, pairs,
            overlap, hidden)
    if not kernels.look_kernel(depth, depth_mm is not None, b, s, bounds, False, _PATCH, *args):
        h, w = depth.shape[:2]  # an edge too near a whole pixel: the bounds as BLAS gives them
        bounds = np.ascontiguousarray(patch_bounds(b / s, o["patch"], w, h))
        kernels.look_kernel(depth, True, b, s, bounds, True, _PATCH, *args)
    angles = camera.horizontal_angle_deg((b[:, 0] + b[:, 2]) / 2.0)  # numpy's arctan2 (it may be SIMD's)
    return Measurements(distance, height, angles), overlap, hidden


def modified_iou(boxes: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """|A_i ∩ B| / min(|A_i|, |B|) of every box against one box (eq. 10); 0 for empty boxes."""
    b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    r = np.asarray(ref, dtype=np.float64).reshape(4).tolist()
    out = np.empty(len(b))
    kernels.modified_iou(b, r[0], r[1], r[2], r[3], out)
    return out


def pairwise_overlap(boxes: np.ndarray, overlaps: np.ndarray | None = None) -> np.ndarray:
    """For each box, the largest modified IoU with any OTHER box of the frame (0 when alone)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(b) < 2:
        return np.zeros(len(b))
    return (overlap_matrix(b) if overlaps is None else overlaps).max(axis=1)


def overlap_matrix(boxes: np.ndarray) -> np.ndarray:
    """Modified IoU of every pair of boxes, 0 on the diagonal."""
    b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
    m = np.empty((len(b), len(b)))
    kernels.overlap_matrix(b, m)
    return m


def occluded_by_nearer(boxes: np.ndarray, threshold: float, overlaps: np.ndarray | None = None) -> np.ndarray:
    """Boxes overlapping (mIoU > threshold) a taller box, i.e. (people being of similar height) a nearer person.

    Their torso patch may show the nearer person's depth, so their distance and height are not theirs.
    The box height, not its bottom, tells who is nearer: near people's feet are often cut off.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(b) < 2:
        return np.zeros(len(b), dtype=bool)
    m = overlap_matrix(b) if overlaps is None else np.ascontiguousarray(overlaps, dtype=np.float64)
    out = np.empty(len(b), dtype=np.bool_)
    kernels.occluded(np.ascontiguousarray(b), m, float(threshold), out)
    return out


def closeness(diff: np.ndarray, bound: float) -> np.ndarray:
    """1 − min(|diff|, bound)/bound (eq. 7 and 9); NaN stays NaN."""
    return 1.0 - np.minimum(np.abs(diff), bound) / bound


_NO_BOX = np.zeros(4)


def feature_matrix(color: np.ndarray, m: Measurements, boxes: np.ndarray, ref: Reference, *,
                   height_bound_m: float, angle_bound_deg: float, use_location: bool = True) -> np.ndarray:
    """(N, 4) features [color, height, location, IoU]; location and IoU NaN when ``use_location`` is off."""
    f = np.empty((len(color), N_FEATURES))
    location = use_location and (ref.box is not None or not np.isnan(ref.angle_h_deg))
    iou = use_location and ref.box is not None
    kernels.feature_rows(np.asarray(color, dtype=np.float64), np.asarray(m.height_m, dtype=np.float64),
                         np.asarray(m.angle_h_deg, dtype=np.float64), np.ascontiguousarray(boxes, dtype=np.float64),
                         float(ref.height_m), height_bound_m, location, float(ref.angle_h_deg),
                         float(ref.angle_slack_deg), angle_bound_deg, iou,
                         np.asarray(ref.box if iou else _NO_BOX, dtype=np.float64).reshape(4), f)
    return f


@dataclass(frozen=True)
class Look:
    """What the camera shows of everyone in a frame, whatever the mode: measurements (a person behind a
    nearer, overlapping one has no distance or height of their own), the largest overlap of each box with
    another, and who was detected in this frame (not a tracker's coasting prediction)."""

    meas: Measurements
    overlap: np.ndarray
    visible: np.ndarray


def look_at(camera: CameraModel, obs, cfg) -> Look:
    """:class:`Look` of an observation (``obs``: identifier Observation; ``cfg``: IdentifierSection)."""
    m, overlap, _ = _look(camera, obs.boxes, obs.depth, cfg.depth_stride, cfg.overlap_ambiguous)
    visible = np.ones(len(overlap), dtype=bool) if obs.visible is None else obs.visible
    return Look(m, overlap, visible)


def look_at_numpy(camera: CameraModel, obs, cfg) -> Look:
    """:func:`look_at` step by step (:func:`measure_numpy`, then the overlaps): the reference it is held to."""
    m = measure_numpy(camera, obs.boxes, obs.depth, depth_stride=cfg.depth_stride)
    pairs = overlap_matrix(obs.boxes)
    hidden = occluded_by_nearer(obs.boxes, cfg.overlap_ambiguous, pairs)
    if hidden.any():  # a nearer person's depth would give them someone else's height
        m = Measurements(np.where(hidden, np.nan, m.distance_m), np.where(hidden, np.nan, m.height_m),
                         m.angle_h_deg)
    visible = np.ones(len(obs.boxes), dtype=bool) if obs.visible is None else obs.visible
    return Look(m, pairwise_overlap(obs.boxes, pairs), visible)


def paper_look(camera: CameraModel, obs, cfg, color, ref: Reference, *,
               use_location: bool) -> tuple[Look, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`look_at`, ``color.features`` (an :class:`~.color.HsvColorModel`) and :func:`feature_matrix` of a frame
    in one compiled call (:func:`.feature_kernels.paper_kernel`): (the look, f1, the ROIs' pixel bins, the
    features). Another camera model than :func:`_camera_constants` knows takes the three calls."""
    b = np.ascontiguousarray(obs.boxes, dtype=np.float64).reshape(-1, 4)
    n = len(b)
    consts = _camera_constants(camera)
    if consts is None or not n:
        look = look_at(camera, obs, cfg)
        f1, bins = color.features(obs.color, b)
        return look, f1, bins, feature_matrix(f1, look.meas, b, ref, height_bound_m=cfg.height_bound_m,
                                              angle_bound_deg=cfg.angle_bound_deg, use_location=use_location)
    if obs.color.dtype != np.uint8:
        raise TypeError(f"the color image must be 8-bit BGR, not {obs.color.dtype}")
    roi, hue_bin, value_bin, sdiv, hdiv, member, learnt, rw, rh, s_min, v_min, min_box_px = color.kernel_inputs()
    ref_angle = ref.angle_h_deg
    location = use_location and (ref.box is not None or ref_angle == ref_angle)  # a known angle (not NaN)
    iou = use_location and ref.box is not None
    s = max(int(cfg.depth_stride), 1)
    depth = _NO_DEPTH if obs.depth is None else obs.depth[::s, ::s]
    o = _DEPTH_OPTIONS
    ip = np.array([obs.depth is not None, s, False, o["grid"][0], o["grid"][1], o["min_mm"], o["max_mm"], TOP_MM, rw,
                   rh, s_min, v_min, learnt, location, iou], dtype=np.int64)
    fp = np.array([o["cluster_m"] * 1000.0, o["min_valid_fraction"], PARTIAL_WIDTH * camera.intrinsics.fx * PERSON_WIDTH_M,
                   cfg.overlap_ambiguous, min_box_px, ref.height_m, cfg.height_bound_m, ref_angle,
                   ref.angle_slack_deg, cfg.angle_bound_deg])
    # The outputs in a few blocks (one allocation each), their rows the arrays handed on.
    bounds = np.empty((n, 4), dtype=np.intp)
    z, distance, height, overlap, f1, angles = np.empty((6, n))
    hidden, ok = np.empty((2, n), dtype=np.bool_)
    pairs, bins, feats = np.empty((n, n)), np.empty((n, rh * rw), dtype=np.int64), np.empty((n, N_FEATURES))
    # CameraModel.horizontal_angle_deg of the box centres' columns: the kernel takes cx − u and turns numpy's arctan2
    # of it (it may be SIMD's) into degrees, as np.degrees does (× 180/π).
    kernels.column_offsets(b, float(consts[0][2]), angles)
    np.arctan2(angles, consts[0][0], out=angles)
    ref_box = np.asarray(ref.box if iou else _NO_BOX, dtype=np.float64).reshape(4)
    args = (consts[0], consts[1], ip, fp, z, distance, height, pairs, overlap, hidden, obs.color, roi, hue_bin,
            value_bin, sdiv, hdiv, member, bins, ok, f1, angles, ref_box, feats)
    if not kernels.paper_kernel(depth, b, bounds, _PATCH, *args):
        h, w = depth.shape[:2]  # an edge too near a whole pixel: the bounds as BLAS gives them
        bounds = np.ascontiguousarray(patch_bounds(b / s, o["patch"], w, h))
        ip[2] = True
        kernels.paper_kernel(depth, b, bounds, _PATCH, *args)
    if obs.visible is None:
        visible = np.empty(n, dtype=np.bool_)
        visible.fill(True)
    else:
        visible = obs.visible
    return Look(Measurements(distance, height, angles), overlap, visible), f1, bins, feats


EDGE_PX = 8.0  # a box this close to the image's left or right edge is cut there


def in_view(camera: CameraModel, boxes: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
    """Boxes showing a person, not a sliver of one: clear of the image's left and right edges, or at least
    :data:`PARTIAL_WIDTH` as wide as a person at their distance. A person half out of view shows too little (a
    sliver's color and height are not the person's) to be judged by their looks."""
    width = camera.intrinsics.width
    clear = (boxes[:, 0] > EDGE_PX) & (boxes[:, 2] < width - EDGE_PX)
    expected = camera.intrinsics.fx * PERSON_WIDTH_M / np.where(distance_m > 0, distance_m, np.inf)
    return clear | (boxes[:, 2] - boxes[:, 0] >= PARTIAL_WIDTH * expected)
