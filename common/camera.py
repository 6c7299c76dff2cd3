"""Camera geometry: pixels to angles, a robust distance from depth, a person's height.

Conventions: image u grows right, v grows down; camera frame x right, y down, z forward
(optical frame). The horizontal angle θh is positive to the LEFT of the optical axis and
the vertical angle θv positive ABOVE it, as in the paper's eq. 4. Everything takes numpy
arrays so a whole frame's people are computed at once.

Where heeler departs from the paper (DESIGN §3):

* the box centre is (u_min + u_max)/2 — the paper prints a minus (eq. 2);
* angles come from the intrinsics by ``atan`` (the paper's linear eq. 4 stays selectable);
* the height uses the forward depth z of the person, h = H + z·tan θv, which is exact for
  a level pinhole camera, and generalises to a tilted camera through the floor plane.
  Eq. 5 multiplies by the Euclidean distance, which overestimates off-axis people.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from common.config.camera import CameraSection

DEPTH_GRID = (16, 32)  # depth samples per box patch (columns, rows): 512, as many as a far person's patch has

# The paper's eq. 4 for the Astra at 640 x 480: degrees per pixel and offsets.
_LINEAR_H_SLOPE, _LINEAR_H_OFFSET = -0.09375, 30.0
_LINEAR_V_SLOPE, _LINEAR_V_OFFSET = -0.1031, 24.75


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, vfov_deg: float) -> "Intrinsics":
        """Intrinsics of an ideal camera whose FOV spans the whole image."""
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        fy = (height / 2.0) / math.tan(math.radians(vfov_deg) / 2.0)
        return cls(width, height, fx, fy, (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def from_config(cls, cam: CameraSection) -> "Intrinsics":
        """From the [camera] section: explicit fx/fy/cx/cy where given, the FOV otherwise."""
        base = cls.from_fov(cam.width, cam.height, cam.hfov_deg, cam.vfov_deg)
        return cls(
            cam.width,
            cam.height,
            cam.fx or base.fx,
            cam.fy or base.fy,
            base.cx if cam.cx < 0 else cam.cx,
            base.cy if cam.cy < 0 else cam.cy,
        )

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan((self.width / 2.0) / self.fx))

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan((self.height / 2.0) / self.fy))

    def k_matrix(self) -> list[float]:
        """Row-major 3x3 K as CameraInfo.k wants it."""
        return [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]


@dataclass(frozen=True)
class FloorPlane:
    """Floor as a·x + b·y + c·z + d = 0 in camera coordinates, normal pointing up (towards -y).

    The signed distance of a point above the floor is then -(a·x + b·y + c·z + d) for a normal
    written with b > 0 (y points down), which :meth:`height_of` handles.
    """

    a: float
    b: float
    c: float
    d: float

    @classmethod
    def level(cls, mount_height_m: float) -> "FloorPlane":
        """The floor of a level camera mounted ``mount_height_m`` above it: y = H."""
        return cls(0.0, 1.0, 0.0, -mount_height_m)

    @classmethod
    def tilted(cls, mount_height_m: float, pitch_deg: float, roll_deg: float) -> "FloorPlane":
        """The floor of a camera ``mount_height_m`` above it, pitched down by ``pitch_deg`` and rolled by
        ``roll_deg`` about its optical axis: the up direction in camera coordinates is
        (-cos p sin r, -cos p cos r, -sin p). Level (0, 0) is exactly :meth:`level`."""
        if pitch_deg == 0.0 and roll_deg == 0.0:
            return cls.level(mount_height_m)
        p, r = math.radians(pitch_deg), math.radians(roll_deg)
        return cls(-math.cos(p) * math.sin(r), -math.cos(p) * math.cos(r), -math.sin(p), mount_height_m)

    def height_of(self, points: np.ndarray) -> np.ndarray:
        """Height above the floor (m) of camera-frame points, shape (..., 3)."""
        n = np.array([self.a, self.b, self.c], dtype=np.float64)
        norm = float(np.linalg.norm(n))
        sign = 1.0 if self.b >= 0 else -1.0  # make the normal point down (+y) before negating
        return -sign * (points @ n + self.d) / norm


def box_centres(boxes: np.ndarray) -> np.ndarray:
    """Centres (u, v) of boxes given as rows (u_min, v_min, u_max, v_max); eq. 2 corrected."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.stack([(b[:, 0] + b[:, 2]) / 2.0, (b[:, 1] + b[:, 3]) / 2.0], axis=1)


class CameraModel:
    """Angles, distances and heights for a camera with given intrinsics and mounting."""

    def __init__(
        self,
        intrinsics: Intrinsics,
        *,
        mount_height_m: float = 1.47,
        angle_model: str = "pinhole",
        floor: FloorPlane | None = None,
    ) -> None:
        if angle_model not in ("pinhole", "linear"):
            raise ValueError(f"angle_model must be 'pinhole' or 'linear', not {angle_model!r}")
        self.intrinsics = intrinsics
        self.mount_height_m = mount_height_m
        self.angle_model = angle_model
        self.floor = floor or FloorPlane.level(mount_height_m)

    @classmethod
    def from_config(cls, cam: CameraSection) -> "CameraModel":
        return cls(Intrinsics.from_config(cam), mount_height_m=cam.mount_height_m, angle_model=cam.angle_model,
                   floor=FloorPlane.tilted(cam.mount_height_m, cam.pitch_deg, cam.roll_deg))

    # -- angles ---------------------------------------------------------------------------
    def horizontal_angle_deg(self, u: np.ndarray | float) -> np.ndarray:
        """θh of pixel columns, degrees, positive to the left."""
        u = np.asarray(u, dtype=np.float64)
        if self.angle_model == "linear":
            scale = 640.0 / self.intrinsics.width  # eq. 4 is written for 640 columns
            return _LINEAR_H_SLOPE * (u * scale) + _LINEAR_H_OFFSET
        return np.degrees(np.arctan2(self.intrinsics.cx - u, self.intrinsics.fx))

    def vertical_angle_deg(self, v: np.ndarray | float) -> np.ndarray:
        """θv of pixel rows, degrees, positive above the optical axis."""
        v = np.asarray(v, dtype=np.float64)
        if self.angle_model == "linear":
            scale = 480.0 / self.intrinsics.height
            return _LINEAR_V_SLOPE * (v * scale) + _LINEAR_V_OFFSET
        return np.degrees(np.arctan2(self.intrinsics.cy - v, self.intrinsics.fy))

    # -- 3-D ------------------------------------------------------------------------------
    def backproject(self, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Camera-frame points (x, y, z) of pixels at forward depth z (m); shape (n, 3)."""
        u, v, z = (np.asarray(a, dtype=np.float64) for a in (u, v, z))
        k = self.intrinsics
        return np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z], axis=-1)

    def range_m(self, boxes: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Euclidean distance (eq. 3) from the camera to each box centre at depth z; 0 stays 0."""
        c = box_centres(boxes)
        p = self.backproject(c[:, 0], c[:, 1], z)
        return np.where(np.asarray(z) > 0, np.linalg.norm(p, axis=-1), 0.0)

    def heights_m(self, boxes: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Height above the floor of each box's top-centre point at depth z (eq. 5); NaN without depth.

        Pinhole: the head-top pixel back-projected to depth z, measured against the floor plane.
        Linear: the paper's h = H + d·tan θv with its linear θv, d the Euclidean range.
        """
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        z = np.asarray(z, dtype=np.float64).reshape(-1)
        valid = z > 0
        if self.angle_model == "linear":
            d = self.range_m(b, z)
            h = self.mount_height_m + d * np.tan(np.radians(self.vertical_angle_deg(b[:, 1])))
        else:
            u = (b[:, 0] + b[:, 2]) / 2.0
            h = self.floor.height_of(self.backproject(u, b[:, 1], z))
        return np.where(valid, h, np.nan)


def patch_bounds(boxes: np.ndarray, patch: tuple[float, float, float, float], w: int, h: int) -> np.ndarray:
    """Integer pixel bounds (x0, y0, x1, y1) of each box's patch: floor of the low and ceil of the high
    edges, clipped to the image; (N, 4)."""
    if not np.isfinite(boxes).all():
        boxes = np.nan_to_num(boxes, nan=0.0, posinf=0.0, neginf=0.0)
    fx0, fy0, fx1, fy1 = patch
    # Patch edges as a linear map of the box edges; ceil(x) = -floor(-x).
    mix = np.array([[1 - fx0, 0, -(1 - fx1), 0], [0, 1 - fy0, 0, -(1 - fy1)],
                    [fx0, 0, -fx1, 0], [0, fy0, 0, -fy1]], dtype=np.float64)
    edges = np.floor(boxes @ mix) * _CEIL_SIGN
    return np.minimum(np.maximum(edges, 0.0), np.array([w, h, w, h], dtype=np.float64)).astype(np.intp)


_CEIL_SIGN = np.array([1.0, 1.0, -1.0, -1.0])
TOP_MM = 65535  # the largest uint16: where invalid samples sort


def _run_median(keys: np.ndarray, start: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Median of the millimetres of each sorted run ``keys[start:start + count]``; NaN where count is 0."""
    last = keys.size - 1
    lo = keys[np.minimum(start + np.maximum(count - 1, 0) // 2, last)] & TOP_MM
    hi = keys[np.minimum(start + count // 2, last)] & TOP_MM
    med = (lo + hi) / 2.0
    med[count <= 0] = np.nan
    return med


def box_depth_m(
    depth_mm: np.ndarray,
    boxes: np.ndarray,
    *,
    patch: tuple[float, float, float, float] = (0.35, 0.15, 0.65, 0.55),
    min_valid_fraction: float = 0.1,
    min_mm: int = 150,
    max_mm: int = 12000,
    cluster_m: float = 0.3,
    grid: tuple[int, int] = DEPTH_GRID,
) -> np.ndarray:
    """Robust forward distance (m) of each box from a uint16 depth image in mm; 0 = no valid depth.

    It looks at a central patch of each box (fractions of its width and height: by default the
    torso, away from arms and the background between the legs), drops zeros and out-of-range
    pixels, takes the median, then the median again of the pixels within ``cluster_m`` of it,
    so a background strip behind the person or a few wild pixels do not move the answer.

    All boxes in one pass (issue 18 item 3): each patch is sampled on a fixed ``grid`` (columns,
    rows) of pixels — every pixel of a patch no larger than the grid (each once: its medians are exact),
    an even strided sample of a larger one — gathered into one (boxes, samples) array and sorted once row by row (a radix sort
    of the 16-bit millimetres); keyed by row, the medians and the cluster around the first are then
    found by index and binary search for all boxes at once. A near person's big patch costs no more
    than a far one's, and the frame costs a few numpy calls, not a few per box.
    """
    return _box_depths(depth_mm, boxes, patch=patch, min_valid_fraction=min_valid_fraction, min_mm=min_mm,
                       max_mm=max_mm, cluster_m=cluster_m, grid=grid, own=False)[0]


@dataclass(frozen=True)
class BoxDepths:
    """Two depths of each box (m, 0 = none): of its whole torso patch, and of the part of the patch that no
    other box of the frame covers (``own``: only this person can be seen there)."""

    patch: np.ndarray
    own: np.ndarray


def box_depths_m(depth_mm: np.ndarray, boxes: np.ndarray, *, grid: tuple[int, int] = DEPTH_GRID,
                 min_valid_fraction: float = 0.1) -> BoxDepths:
    """:func:`box_depth_m` of every box, and again from only the patch samples outside every other box.

    Where boxes overlap, the pixels in the overlap belong to whoever is in front, and a covered person's
    patch median is then often their coverer's distance: the ``own`` depth is read where no one else can be.
    It needs ``min_valid_fraction`` of the patch's samples valid there too. Both come from one gather and one
    sort (the own rows are the same samples with the covered ones dropped).
    """
    patch, own = _box_depths(depth_mm, boxes, grid=grid, min_valid_fraction=min_valid_fraction, own=True)
    return BoxDepths(patch, own)


def _box_depths(depth_mm: np.ndarray, boxes: np.ndarray, *, patch: tuple[float, float, float, float] = (0.35, 0.15, 0.65, 0.55),
                min_valid_fraction: float = 0.1, min_mm: int = 150, max_mm: int = 12000, cluster_m: float = 0.3,
                grid: tuple[int, int] = DEPTH_GRID, own: bool) -> tuple[np.ndarray, np.ndarray]:
    """The patch depths, and with ``own`` the depths of the samples outside every other box (else zeros)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = len(b)
    if not n:
        return np.zeros(0), np.zeros(0)
    if max_mm >= TOP_MM:
        raise ValueError(f"max_mm must be below {TOP_MM} (invalid samples sort there)")
    h, w = depth_mm.shape[:2]
    x0, y0, x1, y1 = patch_bounds(b, patch, w, h).T
    pw, ph = np.maximum(x1 - x0, 0), np.maximum(y1 - y0, 0)
    gc, gr = grid
    cols = x0[:, None] + (pw[:, None] * (2 * np.arange(gc) + 1)) // (2 * gc)    # in [x0, x1)
    rows = y0[:, None] + (ph[:, None] * (2 * np.arange(gr) + 1)) // (2 * gr)
    vals = depth_mm[np.minimum(rows, h - 1)[:, :, None], np.minimum(cols, w - 1)[:, None, :]].reshape(n, -1)
    # A patch smaller than the grid repeats pixels: each counts once, so its medians are exact.
    repeat_c = np.zeros(cols.shape, dtype=bool)
    repeat_c[:, 1:] = cols[:, 1:] == cols[:, :-1]
    repeat_r = np.zeros(rows.shape, dtype=bool)
    repeat_r[:, 1:] = rows[:, 1:] == rows[:, :-1]
    repeat = (repeat_r[:, :, None] | repeat_c[:, None, :]).reshape(n, -1)
    distinct = np.minimum(pw, gc) * np.minimum(ph, gr)
    distinct[~np.isfinite(b).all(axis=1)] = 0                                     # bad input: no depth
    invalid = (vals < min_mm) | (vals > max_mm) | repeat
    invalid[distinct == 0] = True
    if own and n > 1:
        others = ~np.eye(n, dtype=bool)
        in_c = ((cols + 0.5)[:, :, None] > b[None, None, :, 0]) & ((cols + 0.5)[:, :, None] < b[None, None, :, 2]) & others[:, None, :]
        in_r = ((rows + 0.5)[:, :, None] > b[None, None, :, 1]) & ((rows + 0.5)[:, :, None] < b[None, None, :, 3])
        covered = np.einsum("nrj,ncj->nrc", in_r.astype(np.uint8), in_c.astype(np.uint8)).reshape(n, -1) > 0
        vals = np.concatenate([vals, vals])
        invalid = np.concatenate([invalid, invalid | covered])
        distinct = np.concatenate([distinct, distinct])
    depths = _robust_medians(vals, invalid, distinct, min_valid_fraction, cluster_m)
    if len(depths) == n:
        return depths, depths.copy() if own else np.zeros(n)
    return depths[:n], depths[n:]


def _robust_medians(vals: np.ndarray, invalid: np.ndarray, distinct: np.ndarray, min_valid_fraction: float,
                    cluster_m: float) -> np.ndarray:
    """Per row of millimetre samples: the median of the valid ones, then of those within ``cluster_m`` of it (m).
    ``vals`` is overwritten (sorted in place)."""
    n = len(vals)
    out = np.zeros(n, dtype=np.float64)
    vals[invalid] = TOP_MM
    vals.sort(axis=1, kind="stable")                                            # valid samples first
    samples = vals.shape[1]
    row_key = np.arange(n, dtype=np.int64) << 16
    keys = (vals + row_key[:, None]).ravel()                                    # sorted: row, then mm
    row_start = np.arange(n) * samples
    n_valid = np.searchsorted(keys, row_key + TOP_MM) - row_start
    first = _run_median(keys, row_start, n_valid)
    has = n_valid > 0
    # |v - first| <= r for integer millimetres v: ceil(first - r) <= v <= floor(first + r).
    radius = cluster_m * 1000.0
    first[~has] = 0.0
    low = np.minimum(np.maximum(np.ceil(first - radius), 0), TOP_MM).astype(np.int64)
    high = np.minimum(np.maximum(np.floor(first + radius) + 1, 0), TOP_MM).astype(np.int64)
    start, stop = np.searchsorted(keys, np.concatenate([row_key + low, row_key + high])).reshape(2, n)
    count = np.maximum(np.minimum(stop, row_start + n_valid) - start, 0)
    # count is 0 when the two middle values straddle a gap: no one distance, no depth.
    second = _run_median(keys, start, count)
    good = has & (n_valid >= min_valid_fraction * distinct) & (count > 0)
    out[good] = second[good] / 1000.0
    return out


def camera_info(intr: Intrinsics, stamp_ns: int, frame_id: str) -> object:
    """sensor_msgs/CameraInfo of an undistorted pinhole camera."""
    from common import messages as m

    t = m.msg_class
    k = np.array(intr.k_matrix(), dtype=np.float64)
    p = np.array([intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0], dtype=np.float64)
    return t(m.CAMERA_INFO)(
        header=m.header(stamp_ns, frame_id), height=intr.height, width=intr.width, distortion_model="plumb_bob",
        d=np.zeros(5, dtype=np.float64), k=k, r=np.eye(3).reshape(-1), p=p, binning_x=0, binning_y=0,
        roi=t("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def intrinsics_from_camera_info(msg: object) -> Intrinsics:
    """The pinhole intrinsics a CameraInfo describes."""
    k = np.asarray(msg.k, dtype=np.float64)  # type: ignore[attr-defined]
    return Intrinsics(int(msg.width), int(msg.height), float(k[0]), float(k[4]), float(k[2]), float(k[5]))  # type: ignore[attr-defined]
