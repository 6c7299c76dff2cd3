"""The four features of every person in a frame, against the target's last tracked state.

f1 color area ratio (eq. 1, see :mod:`.color`), f2 height difference (eq. 6–7), f3 horizontal
angle difference (eq. 8–9), f4 modified IoU (eq. 10). All in [0, 1], NaN where unknown (no
valid depth, no usable ROI, or no reference yet). Geometry comes from :mod:`common.camera`:
the box centre is (u_min + u_max)/2 (eq. 2 corrected), heights need a valid depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.camera import CameraModel, box_centres, box_depth_m

COLOR, HEIGHT, LOCATION, IOU = range(4)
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


def measure(camera: CameraModel, boxes: np.ndarray, depth_mm: np.ndarray | None, *,
            depth_stride: int = 1) -> Measurements:
    """Distances from the depth image (robust, see ``box_depth_m``), heights and angles of all boxes.

    ``depth_stride`` > 1 reads every n-th depth pixel in both directions (a view, no copy): the
    medians of a torso patch stay the same, for a fraction of the work. A box whose top touches
    the image's top edge has no height: the head is cut off; nor does one much narrower than a person at
    its distance (a sliver at the image's side or beside a door frame): what is left of a person half out
    of view (a shoulder, an arm) need not reach up to the head.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if depth_mm is not None and len(b):
        s = max(int(depth_stride), 1)
        z = box_depth_m(depth_mm[::s, ::s], b / s)
    else:
        z = np.zeros(len(b))
    heights = camera.heights_m(b, z)
    partial = (b[:, 2] - b[:, 0]) < PARTIAL_WIDTH * camera.intrinsics.fx * PERSON_WIDTH_M / np.where(z > 0, z, np.inf)
    heights = np.where((b[:, 1] > 1.0) & ~partial, heights, np.nan)
    angles = camera.horizontal_angle_deg(box_centres(b)[:, 0])
    return Measurements(np.where(z > 0, z, np.nan), heights, angles)


def modified_iou(boxes: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """|A_i ∩ B| / min(|A_i|, |B|) of every box against one box (eq. 10); 0 for empty boxes."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    r = np.asarray(ref, dtype=np.float64).reshape(4).tolist()
    iw = np.maximum(np.minimum(b[:, 2], r[2]) - np.maximum(b[:, 0], r[0]), 0.0)
    ih = np.maximum(np.minimum(b[:, 3], r[3]) - np.maximum(b[:, 1], r[1]), 0.0)
    area = np.maximum(b[:, 2] - b[:, 0], 0.0) * np.maximum(b[:, 3] - b[:, 1], 0.0)
    ref_area = max(r[2] - r[0], 0.0) * max(r[3] - r[1], 0.0)  # plain floats
    smaller = np.minimum(area, ref_area)
    return np.where(smaller > 0, iw * ih / np.where(smaller > 0, smaller, 1.0), 0.0)


def pairwise_overlap(boxes: np.ndarray, overlaps: np.ndarray | None = None) -> np.ndarray:
    """For each box, the largest modified IoU with any OTHER box of the frame (0 when alone)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(b) < 2:
        return np.zeros(len(b))
    return (overlap_matrix(b) if overlaps is None else overlaps).max(axis=1)


def overlap_matrix(boxes: np.ndarray) -> np.ndarray:
    """Modified IoU of every pair of boxes, 0 on the diagonal."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    iw = np.maximum(np.minimum(b[:, None, 2], b[None, :, 2]) - np.maximum(b[:, None, 0], b[None, :, 0]), 0.0)
    ih = np.maximum(np.minimum(b[:, None, 3], b[None, :, 3]) - np.maximum(b[:, None, 1], b[None, :, 1]), 0.0)
    area = np.maximum(b[:, 2] - b[:, 0], 0.0) * np.maximum(b[:, 3] - b[:, 1], 0.0)
    smaller = np.minimum(area[:, None], area[None, :])
    m = np.where(smaller > 0, iw * ih / np.where(smaller > 0, smaller, 1.0), 0.0)
    np.fill_diagonal(m, 0.0)
    return m


def occluded_by_nearer(boxes: np.ndarray, threshold: float, overlaps: np.ndarray | None = None) -> np.ndarray:
    """Boxes overlapping (mIoU > threshold) a taller box, i.e. (people being of similar height) a nearer person.

    Their torso patch may show the nearer person's depth, so their distance and height are not theirs.
    The box height, not its bottom, tells who is nearer: near people's feet are often cut off.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(b) < 2:
        return np.zeros(len(b), dtype=bool)
    m = overlap_matrix(b) if overlaps is None else overlaps
    tall = b[:, 3] - b[:, 1]
    nearer = tall[None, :] > tall[:, None]
    return np.any((m > threshold) & nearer, axis=1)


def closeness(diff: np.ndarray, bound: float) -> np.ndarray:
    """1 − min(|diff|, bound)/bound (eq. 7 and 9); NaN stays NaN."""
    return 1.0 - np.minimum(np.abs(diff), bound) / bound


def feature_matrix(color: np.ndarray, m: Measurements, boxes: np.ndarray, ref: Reference, *,
                   height_bound_m: float, angle_bound_deg: float, use_location: bool = True) -> np.ndarray:
    """(N, 4) features [color, height, location, IoU]; location and IoU NaN when ``use_location`` is off."""
    n = len(color)
    f = np.full((n, N_FEATURES), np.nan)
    f[:, COLOR] = color
    f[:, HEIGHT] = closeness(m.height_m - ref.height_m, height_bound_m)
    if use_location and ref.box is not None:
        f[:, LOCATION] = closeness(np.maximum(np.abs(m.angle_h_deg - ref.angle_h_deg) - ref.angle_slack_deg, 0.0),
                                   angle_bound_deg)
        f[:, IOU] = modified_iou(boxes, ref.box)
    elif use_location and not np.isnan(ref.angle_h_deg):
        f[:, LOCATION] = closeness(np.maximum(np.abs(m.angle_h_deg - ref.angle_h_deg) - ref.angle_slack_deg, 0.0),
                                   angle_bound_deg)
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
    m = measure(camera, obs.boxes, obs.depth, depth_stride=cfg.depth_stride)
    pairs = overlap_matrix(obs.boxes)
    hidden = occluded_by_nearer(obs.boxes, cfg.overlap_ambiguous, pairs)
    if hidden.any():  # a nearer person's depth would give them someone else's height
        m = Measurements(np.where(hidden, np.nan, m.distance_m), np.where(hidden, np.nan, m.height_m),
                         m.angle_h_deg)
    visible = np.ones(len(obs.boxes), dtype=bool) if obs.visible is None else obs.visible
    return Look(m, pairwise_overlap(obs.boxes, pairs), visible)


EDGE_PX = 8.0  # a box this close to the image's left or right edge is cut there


def in_view(camera: CameraModel, boxes: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
    """Boxes showing a person, not a sliver of one: clear of the image's left and right edges, or at least
    :data:`PARTIAL_WIDTH` as wide as a person at their distance. A person half out of view shows too little (a
    sliver's color and height are not the person's) to be judged by their looks."""
    width = camera.intrinsics.width
    clear = (boxes[:, 0] > EDGE_PX) & (boxes[:, 2] < width - EDGE_PX)
    expected = camera.intrinsics.fx * PERSON_WIDTH_M / np.where(distance_m > 0, distance_m, np.inf)
    return clear | (boxes[:, 2] - boxes[:, 0] >= PARTIAL_WIDTH * expected)
