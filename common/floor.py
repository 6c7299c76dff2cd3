"""Where people stand: a box's ground-plane position with a covariance, in the base and odometry frames.

A tracker that keeps people through occlusions and the robot's turns needs them where they are, on the
floor, not where their boxes are in the image. Each box becomes a point on the floor of the robot's base
frame (x forward, y left, metres, origin on the floor below the base's origin) from one of three cues, each
with a covariance that says how good it is:

* **depth** — the box's robust depth through the camera model; structured-light noise grows with z², and a
  person's visible surface lies in front of their axis by about a body radius;
* **foot point** — without depth, the ray through the bottom-centre of the box meets the floor, when the
  box's bottom is neither cut by the image nor inside a nearer person's box (then it is where the view of
  the person ends, not their feet);
* **head top** — the ray through the top-centre meets the plane of the person's height (their learnt one,
  else a nominal one), when the top is neither cut nor hidden. Poorly conditioned when the camera is near head height:
  the covariance says so, and the two image cues are fused by their information when both exist.

A depth read where a nearer person's box covers the torso may be the nearer person's: it is taken to be when
it equals theirs (within ``same_depth_m``), or disagrees with the image cues beyond their joint uncertainty;
the image cues are used instead (or none, and the tracker goes by the image).

The floor is the camera model's :class:`~common.camera.FloorPlane`, so a tilted camera (TUD-Stadtmitte's,
from its calibration) works like the robot's level one. :class:`OdometryBuffer` gives the base's pose in
the odometry frame at a frame's stamp, interpolated between odometry messages; :meth:`Pose2D.to_world` puts
positions and covariances there.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from common.camera import CameraModel

NONE, DEPTH, FOOT, HEAD, FOOT_HEAD = range(5)  # which cue a floor position came from
SOURCE_NAMES = ("none", "depth", "foot", "head", "foot+head")


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: the base frame's origin and heading in the odometry frame."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s], [s, c]])

    def to_world(self, xy: np.ndarray, cov: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Base-frame points (N, 2) and covariances (N, 2, 2) into the odometry frame."""
        r = self.rotation()
        out = np.asarray(xy, dtype=np.float64).reshape(-1, 2) @ r.T + (self.x, self.y)
        return out, None if cov is None else r @ np.asarray(cov, dtype=np.float64) @ r.T

    def to_local(self, xy: np.ndarray) -> np.ndarray:
        """Odometry-frame points (N, 2) into the base frame."""
        r = self.rotation()
        return (np.asarray(xy, dtype=np.float64).reshape(-1, 2) - (self.x, self.y)) @ r


class OdometryBuffer:
    """The last few seconds of odometry, so a camera frame gets the pose at its own stamp.

    Odometry comes faster than frames but not at the same instants: the pose at a frame's stamp is
    interpolated between the two messages around it (the heading along the shorter arc), held beyond the
    newest for up to ``max_hold_s`` (then still held, and counted as stale: a base whose odometry stopped
    is not moving), and unknown before the first. Non-finite poses and messages older than the newest are
    bad input: counted and dropped.
    """

    def __init__(self, *, horizon_s: float = 5.0, max_hold_s: float = 0.5) -> None:
        self.horizon_ns = int(horizon_s * 1e9)
        self.max_hold_ns = int(max_hold_s * 1e9)
        self._stamps: list[int] = []
        self._poses: list[tuple[float, float, float]] = []
        self.rejected = 0
        self.stale = 0

    def __len__(self) -> int:
        return len(self._stamps)

    def add(self, stamp_ns: int, x: float, y: float, yaw: float) -> bool:
        """Keep one pose; False (and counted) when it is not finite or older than the newest kept."""
        if not all(math.isfinite(v) for v in (x, y, yaw)) or (self._stamps and stamp_ns < self._stamps[-1]):
            self.rejected += 1
            return False
        if self._stamps and stamp_ns == self._stamps[-1]:
            self._poses[-1] = (x, y, yaw)
            return True
        self._stamps.append(int(stamp_ns))
        self._poses.append((float(x), float(y), float(yaw)))
        cut = bisect.bisect_left(self._stamps, stamp_ns - self.horizon_ns)
        if cut > 0:
            del self._stamps[:cut], self._poses[:cut]
        return True

    def add_message(self, msg: object) -> bool:
        """Keep a nav_msgs/Odometry's planar pose at its header stamp."""
        st = msg.header.stamp  # type: ignore[attr-defined]
        p = msg.pose.pose  # type: ignore[attr-defined]
        q = p.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        return self.add(int(st.sec) * 1_000_000_000 + int(st.nanosec), float(p.position.x), float(p.position.y), yaw)

    def pose_at(self, stamp_ns: int) -> Pose2D | None:
        """The base's pose at ``stamp_ns``; None before any odometry."""
        if not self._stamps:
            return None
        i = bisect.bisect_left(self._stamps, stamp_ns)
        if i >= len(self._stamps):
            if stamp_ns - self._stamps[-1] > self.max_hold_ns:
                self.stale += 1
            return Pose2D(*self._poses[-1])
        if i == 0 or self._stamps[i] == stamp_ns:
            return Pose2D(*self._poses[i])
        t0, t1 = self._stamps[i - 1], self._stamps[i]
        a = (stamp_ns - t0) / (t1 - t0)
        (x0, y0, h0), (x1, y1, h1) = self._poses[i - 1], self._poses[i]
        turn = math.atan2(math.sin(h1 - h0), math.cos(h1 - h0))
        return Pose2D(x0 + a * (x1 - x0), y0 + a * (y1 - y0), math.atan2(math.sin(h0 + a * turn), math.cos(h0 + a * turn)))


@dataclass(frozen=True)
class FloorNoise:
    """How good each cue is (see ``[tracker]`` in the config)."""

    depth_k: float = 0.0015           # 1/m: depth σ = k·z² (structured light)
    body_m: float = 0.08              # spread of a person's visible surface around their axis, σ
    body_radius_m: float = 0.12       # the axis lies this far behind the visible surface
    edge_px: float = 0.04             # σ of a box's top or bottom edge, share of the box height
    centre_px: float = 0.08           # σ of a box's centre column, share of the box width
    nominal_height_m: float = 1.70    # a person of unknown height
    nominal_height_sigma_m: float = 0.09
    learnt_height_sigma_m: float = 0.04
    cut_margin_px: float = 2.0        # an edge this close to the image's border is cut
    consistency_chi2: float = 13.8    # a depth nearer than the image cues by more than this (99.9 %, 2 dof) is someone else's
    same_depth_m: float = 0.3         # a covered box's depth this close to its coverer's is the coverer's
    separation_m: float = 0.4         # two people's axes are at least this far apart side by side (shoulders)
    max_width_m: float = 0.9          # no one person is wider (arms and bag included): a depth making a box wider is not theirs


@dataclass(frozen=True)
class FloorMeasurements:
    """Ground-plane positions of a frame's boxes in the base frame; NaN rows where no cue applies.

    ``alt_xy``/``alt_cov`` are a second reading where the first may be of someone else: the image cues where a
    depth might be an occluder's. A tracker may use whichever
    fits the track. ``doubtful``: the depth may be an occluder's (two overlapping boxes read one depth, and
    which is in front is unknown); without image cues, the second reading is then "nowhere known".
    ``hides[i, j]``: box j's person hides box i's where their boxes overlap: j is known to stand in front. Where
    which is in front is unknown (two people side by side, feet on one image row, no depth), neither hides the
    other: masking both ways left two such people's descriptors with a region or two each, whose distances
    then said "alike" on too little (on TUD-Stadtmitte two side-by-side people swapped tracks so, twice).
    """

    xy: np.ndarray        # (N, 2) m
    cov: np.ndarray       # (N, 2, 2) m²
    source: np.ndarray    # (N,) NONE, DEPTH, FOOT, HEAD or FOOT_HEAD
    height_m: np.ndarray  # (N,) the head top's height above the floor where it is seen, else NaN
    alt_xy: np.ndarray | None = None    # (N, 2) m, NaN rows without a second reading
    alt_cov: np.ndarray | None = None   # (N, 2, 2) m²
    hides: np.ndarray | None = None     # (N, N) bool
    doubtful: np.ndarray | None = None  # (N,) bool

    def __post_init__(self) -> None:
        n = len(self.source)
        if self.doubtful is None:
            object.__setattr__(self, "doubtful", np.zeros(n, dtype=bool))
        if self.alt_xy is None:
            object.__setattr__(self, "alt_xy", np.full((n, 2), np.nan))
            object.__setattr__(self, "alt_cov", np.full((n, 2, 2), np.nan))
        if self.hides is None:
            object.__setattr__(self, "hides", np.zeros((n, n), dtype=bool))

    @property
    def valid(self) -> np.ndarray:
        return self.source != NONE

    def take(self, rows: np.ndarray) -> "FloorMeasurements":
        rows = np.asarray(rows, dtype=np.intp).reshape(-1)
        assert self.alt_xy is not None and self.alt_cov is not None and self.hides is not None
        assert self.doubtful is not None
        return FloorMeasurements(self.xy[rows], self.cov[rows], self.source[rows], self.height_m[rows],
                                 self.alt_xy[rows], self.alt_cov[rows], self.hides[np.ix_(rows, rows)],
                                 self.doubtful[rows])


class FloorGeometry:
    """Boxes (and their depths) to floor positions for one camera mounted on the base."""

    def __init__(self, camera: CameraModel, *, mount_xy: tuple[float, float] = (0.0, 0.0),
                 noise: FloorNoise = FloorNoise()) -> None:
        self.camera, self.noise = camera, noise
        self.mount = np.asarray(mount_xy, dtype=np.float64)
        f = camera.floor
        n = np.array([f.a, f.b, f.c], dtype=np.float64)
        norm = float(np.linalg.norm(n))
        sign = 1.0 if f.b >= 0 else -1.0
        self.up = -sign * n / norm                      # unit floor normal, pointing up, camera coords
        self.offset = -sign * f.d / norm                # height of a point p = up·p + offset
        fwd = np.array([0.0, 0.0, 1.0]) - self.up[2] * self.up
        self.forward = fwd / np.linalg.norm(fwd)
        self.left = np.cross(self.up, self.forward)
        self.foot = -self.offset * self.up              # the floor below the camera

    # -- camera points to the base frame ----------------------------------------------------
    def to_base(self, points: np.ndarray) -> np.ndarray:
        """Camera-frame points (..., 3) dropped onto the floor, as base-frame (x, y) (..., 2)."""
        p = np.asarray(points, dtype=np.float64)
        on_floor = p - (p @ self.up + self.offset)[..., None] * self.up
        rel = on_floor - self.foot
        return np.stack([rel @ self.forward, rel @ self.left], axis=-1) + self.mount

    def ray_at_height(self, u: np.ndarray, v: np.ndarray, height_m: np.ndarray) -> np.ndarray:
        """Base-frame (x, y) where pixel rays reach ``height_m`` above the floor; NaN behind the camera."""
        k = self.camera.intrinsics
        d = np.stack([(np.asarray(u, dtype=np.float64) - k.cx) / k.fx, (np.asarray(v, dtype=np.float64) - k.cy) / k.fy,
                      np.ones(np.shape(u))], axis=-1)
        rise = d @ self.up
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (np.asarray(height_m, dtype=np.float64) - self.offset) / rise
        t = np.where(t > 0, t, np.nan)
        return self.to_base(d * t[..., None])

    def project(self, xy_base: np.ndarray, height_m: float | np.ndarray = 0.0) -> np.ndarray:
        """Pixels (u, v) (N, 2) of base-frame floor points raised by ``height_m``; NaN behind the camera."""
        xy = np.asarray(xy_base, dtype=np.float64).reshape(-1, 2) - self.mount
        p = self.foot + xy[:, :1] * self.forward + xy[:, 1:] * self.left \
            + np.asarray(height_m, dtype=np.float64).reshape(-1, 1) * self.up
        k = self.camera.intrinsics
        z = np.where(p[:, 2] > 1e-6, p[:, 2], np.nan)
        return np.stack([k.cx + k.fx * p[:, 0] / z, k.cy + k.fy * p[:, 1] / z], axis=1)

    # -- the cues ----------------------------------------------------------------------------
    def measure(self, boxes: np.ndarray, depth_m: np.ndarray | None = None,
                heights_m: np.ndarray | None = None, *, own_depth_m: np.ndarray | None = None) -> FloorMeasurements:
        """Floor positions of ``boxes`` (N, 4) from their depths (N,) (0 or NaN = none) and, for the head-top
        cue, the people's heights (N,) (NaN = unknown: the nominal height).

        ``own_depth_m`` (N,): each box's depth read outside every other box (:func:`common.camera.box_depths_m`;
        0 = none there). Without it, a box's depth counts as its own where no other box covers its torso patch."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        n, nz = len(b), self.noise
        k = self.camera.intrinsics
        z = np.zeros(n) if depth_m is None else np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0)
        hgt = np.full(n, np.nan) if heights_m is None else np.asarray(heights_m, dtype=np.float64).reshape(n)
        known = np.isfinite(hgt)
        h_sigma = np.where(known, nz.learnt_height_sigma_m, nz.nominal_height_sigma_m)
        hgt = np.where(known, hgt, nz.nominal_height_m)
        bw, bh = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
        uc = (b[:, 0] + b[:, 2]) / 2.0
        side_cut = (b[:, 0] <= nz.cut_margin_px) | (b[:, 2] >= k.width - 1 - nz.cut_margin_px)
        sigma_u = np.where(side_cut, bw, nz.centre_px * bw)  # cut at the side: the centre is anywhere in it
        sigma_v = nz.edge_px * bh
        covering = _covering_torso(b)
        if own_depth_m is None:
            own = np.where(covering.any(axis=1), 0.0, z)
        else:
            own = np.nan_to_num(np.asarray(own_depth_m, dtype=np.float64).reshape(n), nan=0.0)
        # A reading that would make the box wider than a person is not of the person (the background beside them).
        farthest = nz.max_width_m * k.fx / np.maximum(bw, 1.0)
        z, own = np.where(z <= farthest, z, 0.0), np.where(own <= farthest, own, 0.0)
        order = _DepthOrder(b, z, own, covering, nz.same_depth_m, k.height - 1 - nz.cut_margin_px)
        side_by_side = np.abs(uc[:, None] - uc[None, :]) * np.maximum(order.depth[:, None], order.depth[None, :]) / k.fx
        # An edge cut by the image, or where someone may stand in front of it, is not the person's own. An edge
        # within two of its own σ of the border may be the border's: the person may go on beyond it.
        margin = np.maximum(nz.cut_margin_px, 2.0 * sigma_v)
        top_ok = (b[:, 1] > margin) & ~_inside_hiding(b, uc, b[:, 1], order.in_front)
        bottom_ok = (b[:, 3] < k.height - 1 - margin) & ~_inside_hiding(b, uc, b[:, 3], order.in_front)
        # The depth of the person: read where only they are seen, else the patch's unless it is a coverer's.
        use_z = np.where(order.theirs(covering), 0.0, order.depth)
        # A depth may be someone else's where an overlapping box reads it too and neither is known to be in
        # front; or the background's, where the box is cut at the side (its torso patch may miss the body).
        doubtful = (use_z > 0) & (order.doubtful(covering & (side_by_side < nz.separation_m)) | side_cut)
        has_depth = use_z > 0
        # The image cues: the position without depth, and the check of one with depth.
        xy, cov = np.full((n, 2), np.nan), np.full((n, 2, 2), np.nan)
        source = np.full(n, NONE)
        if n:
            # The foot point (the floor, height 0 known exactly) and the head top, in one pass.
            both, both_cov = self._ray_cue(np.concatenate([uc, uc]), np.concatenate([b[:, 3], b[:, 1]]),
                                           np.concatenate([np.zeros(n), hgt]), np.concatenate([sigma_u, sigma_u]),
                                           np.concatenate([sigma_v, sigma_v]), np.concatenate([np.zeros(n), h_sigma]))
            foot, foot_cov, head, head_cov = both[:n], both_cov[:n], both[n:], both_cov[n:]
            foot_ok = bottom_ok & np.isfinite(foot).all(axis=1) & np.isfinite(foot_cov).all(axis=(1, 2))
            head_ok = top_ok & np.isfinite(head).all(axis=1) & np.isfinite(head_cov).all(axis=(1, 2))
            xy, cov = _fuse(foot, foot_cov, foot_ok, head, head_cov, head_ok)
            source = np.where(foot_ok & head_ok, FOOT_HEAD, np.where(foot_ok, FOOT, np.where(head_ok, HEAD, NONE)))
        alt_xy, alt_cov = np.full((n, 2), np.nan), np.full((n, 2, 2), np.nan)
        if has_depth.any():
            d_xy, d_cov = self._depth_cue(b, use_z, sigma_u)
            # A depth nearer than the image cues put the person is someone else's (an occluder no box covers, e.g.
            # a person the detector missed): the image cues stand, and the depth is not offered as a second
            # reading. It is where that someone else stands, and would continue their track with this box (in the
            # simulator a far person half behind a missed target took the target's track that way). A depth
            # farther than the image cues is not overruled by them: nobody stands behind a person and in front of
            # the camera at once, and the image cues lean on the camera's height and tilt and on a nominal
            # height, which a real mounting gets wrong by enough (on the real PCL frame, a camera configured
            # 20 cm high and untilted put five people at 0.8-1.0 m where the depth read 1.8-2.7 m, and the
            # tracker kept one track of them). Where depth can be the background's (a box cut at the image's
            # side, one wider than a person at that depth) it is doubtful or refused above.
            disagree = np.zeros(n, dtype=bool)
            check = np.flatnonzero(has_depth & (source != NONE))
            if len(check):
                gap = d_xy[check] - xy[check]
                d2 = np.einsum("ni,nij,nj->n", gap, _inv2(d_cov[check] + cov[check]), gap)
                nearer = (np.linalg.norm(d_xy[check] - self.mount, axis=1)
                          < np.linalg.norm(xy[check] - self.mount, axis=1))
                disagree[check] = (d2 > nz.consistency_chi2) & nearer
            second = doubtful & ~disagree & (source != NONE)
            alt_xy[second], alt_cov[second] = xy[second], cov[second]
            agree = has_depth & ~disagree
            xy[agree], cov[agree], source[agree] = d_xy[agree], d_cov[agree], DEPTH
        # Where the head top is seen: its height above the floor at the position found.
        height = self._head_height(b, xy, top_ok & (source != NONE) & (source != HEAD))
        xy[source == NONE], cov[source == NONE] = np.nan, np.nan
        return FloorMeasurements(xy, cov, source, height, alt_xy, alt_cov, order.hides, doubtful & (source == DEPTH))

    def head_top(self, boxes: np.ndarray, heights_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The head-top cue alone of boxes (N, 4) for people of ``heights_m`` (N,): base-frame positions and
        covariances, NaN where the top is cut (e.g. again with a track's learnt height)."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        nz, k = self.noise, self.camera.intrinsics
        bw, bh = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
        side_cut = (b[:, 0] <= nz.cut_margin_px) | (b[:, 2] >= k.width - 1 - nz.cut_margin_px)
        sigma_v = nz.edge_px * bh
        xy, cov = self._ray_cue((b[:, 0] + b[:, 2]) / 2.0, b[:, 1], np.asarray(heights_m, dtype=np.float64),
                                np.where(side_cut, bw, nz.centre_px * bw), sigma_v,
                                np.full(len(b), nz.learnt_height_sigma_m))
        cut = b[:, 1] <= np.maximum(nz.cut_margin_px, 2.0 * sigma_v)
        xy[cut], cov[cut] = np.nan, np.nan
        return xy, cov

    def _depth_cue(self, b: np.ndarray, z: np.ndarray, sigma_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nz, k = self.noise, self.camera.intrinsics
        uc = (b[:, 0] + b[:, 2]) / 2.0
        vt = b[:, 1] + 0.35 * (b[:, 3] - b[:, 1])    # the torso patch's centre row (camera.box_depth_m)
        xy, radial = self._behind_surface(self.to_base(self.camera.backproject(uc, vt, z)))
        sigma_r = np.hypot(nz.depth_k * z ** 2, nz.body_m)
        sigma_t = np.hypot(z * sigma_u / k.fx, nz.body_m)
        tangent = np.stack([-radial[:, 1], radial[:, 0]], axis=1)
        cov = (sigma_r ** 2)[:, None, None] * radial[:, :, None] * radial[:, None, :] \
            + (sigma_t ** 2)[:, None, None] * tangent[:, :, None] * tangent[:, None, :]
        return xy, cov

    def _ray_cue(self, u: np.ndarray, v: np.ndarray, h: np.ndarray, su: np.ndarray, sv: np.ndarray,
                 sh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A ray cue's position and covariance: the Jacobian over (u, v, height) by central differences."""
        du, dv, dh = 0.5, 0.5, 0.01
        us = np.stack([u, u - du, u + du, u, u, u, u])
        vs = np.stack([v, v, v, v - dv, v + dv, v, v])
        hs = np.stack([h, h, h, h, h, h - dh, h + dh])
        p = self.ray_at_height(us, vs, hs)            # (7, N, 2)
        jac = np.stack([(p[2] - p[1]) / (2 * du), (p[4] - p[3]) / (2 * dv), (p[6] - p[5]) / (2 * dh)], axis=2)
        s = np.stack([su, sv, sh], axis=1) ** 2        # (N, 3)
        cov = np.einsum("nik,nk,njk->nij", jac, s, jac) + self.noise.body_m ** 2 * np.eye(2)
        return self._behind_surface(p[0])[0], cov

    def _behind_surface(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every cue sees the front of a person: their axis is a body radius farther along the view."""
        ray = xy - self.mount
        dist = np.linalg.norm(ray, axis=1)
        radial = ray / np.where(dist > 1e-9, dist, 1.0)[:, None]
        return xy + self.noise.body_radius_m * radial, radial

    def _head_height(self, b: np.ndarray, xy: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """Height above the floor of the head-top ray where it is over ``xy`` (the person's position)."""
        out = np.full(len(b), np.nan)
        if not ok.any():
            return out
        k = self.camera.intrinsics
        rows = np.flatnonzero(ok)
        uc = (b[rows, 0] + b[rows, 2]) / 2.0
        d = np.stack([(uc - k.cx) / k.fx, (b[rows, 1] - k.cy) / k.fy, np.ones(len(rows))], axis=1)
        # The ray point as far out over the floor as the person's front (their axis less a body radius).
        target = np.linalg.norm(xy[rows] - self.mount, axis=1) - self.noise.body_radius_m
        flat = self.to_base(d) - self.mount
        reach = np.linalg.norm(flat, axis=1)
        t = target / np.where(reach > 1e-9, reach, np.nan)
        out[rows] = (d * t[:, None]) @ self.up + self.offset
        return out


class _DepthOrder:
    """Who is in front of whom among a frame's boxes, from their depths (else from where their feet are).

    For a pair of boxes, by what is known:

    * both have their own depth (read where no other box covers them): the nearer is in front (equal: unknown);
    * one has its own depth, the other only its patch's (all of its torso patch covered): the patch shows
      the first person (same depth: the second is behind and reads the first's depth), something nearer (the
      second is in front), or something farther (the second is behind, seen past the first's silhouette);
    * neither has its own depth: the patch depths, when they differ, put the nearer in front; equal ones are
      one person's read in both boxes, and which is in front is unknown;
    * without depths: the box whose bottom is lower in the image is nearer (on a floor seen from above the
      feet), when one of the bottoms is in view (not at ``bottom_row`` or below).
    """

    def __init__(self, boxes: np.ndarray, z: np.ndarray, own: np.ndarray, covering: np.ndarray, tol: float,
                 bottom_row: float) -> None:
        self.z, self.tol = z, tol
        self.depth = np.where(own > 0, own, z)              # each box's best reading of its person
        s = np.where(own > 0, own, np.nan)
        p = np.where(z > 0, z, np.nan)
        mine, other = np.isfinite(s)[:, None], np.isfinite(s)[None, :]
        with np.errstate(invalid="ignore"):
            both = mine & other
            behind = both & (s[:, None] > s[None, :] + tol)                     # [i, j]: i behind j
            known = both & (np.abs(s[:, None] - s[None, :]) > tol)
            # i has only its patch's depth, j its own and covers that patch: it shows j, or i in front of j, or i
            # past j's silhouette.
            one = ~mine & other & np.isfinite(p)[:, None] & covering
            behind |= one & (p[:, None] >= s[None, :] - tol)
            known |= one
            behind |= (one & (p[:, None] < s[None, :] - tol)).T
            known |= one.T
            neither = ~mine & ~other & np.isfinite(p)[:, None] & np.isfinite(p)[None, :]
            behind |= neither & (p[:, None] > p[None, :] + tol)
            known |= neither & (np.abs(p[:, None] - p[None, :]) > tol)
        # Where the depths cannot tell: the feet.
        h = boxes[:, 3] - boxes[:, 1]
        in_view = boxes[:, 3] < bottom_row
        feet = ~known & (in_view[:, None] | in_view[None, :])
        lower = boxes[None, :, 3] > boxes[:, None, 3] + 0.02 * h[:, None]
        higher = boxes[:, None, 3] > boxes[None, :, 3] + 0.02 * h[None, :]
        behind |= feet & lower
        known |= feet & (lower | higher)
        np.fill_diagonal(known, True)
        np.fill_diagonal(behind, False)
        self.behind, self.known = behind, known
        overlapping = _overlapping(boxes)
        self.in_front = overlapping & behind             # [i, j]: j is known to stand in front of i
        self.hides = self.in_front                        # a sample is masked only behind someone known in front

    def theirs(self, covering: np.ndarray) -> np.ndarray:
        """(N,): the box's depth is that of someone known to stand in front who covers its torso patch: no one
        stands behind someone else at their own distance."""
        same = np.abs(self.depth[:, None] - self.depth[None, :]) <= self.tol
        return np.any(covering & self.behind & self.known & same & (self.depth[None, :] > 0), axis=1)

    def doubtful(self, close: np.ndarray) -> np.ndarray:
        """(N,): the box's depth is also read by a box that covers its torso patch too closely for two people
        side by side at that depth (``close``), and neither is known to be in front: one reads the other's."""
        same = np.abs(self.depth[:, None] - self.depth[None, :]) <= self.tol
        return np.any(close & ~self.known & same & (self.depth[None, :] > 0), axis=1)


def _overlapping(boxes: np.ndarray) -> np.ndarray:
    """(N, N): the boxes overlap (not on the diagonal)."""
    b = boxes
    out = (b[:, None, 0] < b[None, :, 2]) & (b[:, None, 2] > b[None, :, 0]) \
        & (b[:, None, 1] < b[None, :, 3]) & (b[:, None, 3] > b[None, :, 1])
    np.fill_diagonal(out, False)
    return out


def _inside_hiding(boxes: np.ndarray, u: np.ndarray, v: np.ndarray, hides: np.ndarray) -> np.ndarray:
    """Whether each box's point (u, v) lies inside the box of someone who may hide it (``hides[i, j]``)."""
    if len(boxes) < 2:
        return np.zeros(len(boxes), dtype=bool)
    inside = (u[:, None] > boxes[None, :, 0]) & (u[:, None] < boxes[None, :, 2]) \
        & (v[:, None] > boxes[None, :, 1]) & (v[:, None] < boxes[None, :, 3])
    return np.any(inside & hides, axis=1)


def _covering_torso(boxes: np.ndarray) -> np.ndarray:
    """(N, N): box j overlaps box i's torso patch (the patch :func:`common.camera.box_depth_m` reads)."""
    n = len(boxes)
    if n < 2:
        return np.zeros((n, n), dtype=bool)
    w, h = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    patch = np.stack([boxes[:, 0] + 0.35 * w, boxes[:, 1] + 0.15 * h, boxes[:, 0] + 0.65 * w, boxes[:, 1] + 0.55 * h], 1)
    overlap = (patch[:, None, 0] < boxes[None, :, 2]) & (patch[:, None, 2] > boxes[None, :, 0]) \
        & (patch[:, None, 1] < boxes[None, :, 3]) & (patch[:, None, 3] > boxes[None, :, 1])
    np.fill_diagonal(overlap, False)
    return overlap


def _inv2(m: np.ndarray) -> np.ndarray:
    """Inverses of (N, 2, 2) matrices in closed form (NaN where singular)."""
    a, b, c, d = m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1]
    det = a * d - b * c
    adj = np.empty_like(m, dtype=np.float64)
    adj[:, 0, 0], adj[:, 0, 1], adj[:, 1, 0], adj[:, 1, 1] = d, -b, -c, a
    with np.errstate(divide="ignore", invalid="ignore"):
        return adj / det[:, None, None]


def _fuse(xa: np.ndarray, pa: np.ndarray, oka: np.ndarray, xb: np.ndarray, pb: np.ndarray,
          okb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Information-weighted fusion of two Gaussian cues, each present where its mask says."""
    n = len(xa)
    xy = np.full((n, 2), np.nan)
    cov = np.full((n, 2, 2), np.nan)
    xy[oka], cov[oka] = xa[oka], pa[oka]
    only_b = okb & ~oka
    xy[only_b], cov[only_b] = xb[only_b], pb[only_b]
    both = oka & okb
    if both.any():
        ia, ib = _inv2(pa[both]), _inv2(pb[both])
        p = _inv2(ia + ib)
        cov[both] = p
        xy[both] = np.einsum("nij,nj->ni", p, np.einsum("nij,nj->ni", ia, xa[both]) + np.einsum("nij,nj->ni", ib, xb[both]))
    return xy, cov
