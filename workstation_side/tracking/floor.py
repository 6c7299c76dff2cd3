"""People tracked on the floor: a constant-velocity filter in metres per person, in the odometry frame.

Per frame (one entry point, :meth:`FloorTracker.update`, with the frame's :class:`FrameContext`):

1. every track predicts its floor position to the frame's stamp (time, not frames: the frame rate varies)
   and its box one frame on;
2. every detection becomes a floor position with a covariance (:mod:`common.floor`: depth, else foot point
   and head top) put into the odometry frame with the base's pose at the stamp, and an appearance
   descriptor (:mod:`workstation_side.appearance`, all boxes in one pass, hidden regions masked);
3. the association cost of a track and a detection is the weighted mean of what is known of the pair:
   the squared Mahalanobis floor distance over its gate, 1 − IoU with the track's predicted box while that
   prediction means something (seen within ``max_misses`` frames), and the appearance distance. A pair
   outside the floor gate never matches; without floor positions a recent track needs the image tracker's
   overlap; a track unseen for longer is given only to someone who looks like it (``reid_distance``);
4. confident detections are assigned first, weaker ones to the tracks left (ByteTrack's two passes),
   optimally (:func:`~workstation_side.tracking.association.assign`); confident leftovers start tracks. A
   detection that puts a person where a more confident one already does (closer across the view than two
   people can stand, at the same distance within the noise) counts as weak: it is a box across two people
   or a duplicate, not someone new. Each assignment weighs a track's taking a box against its taking none:
   a track whose person the detector seldom finds (its running detection rate, learnt from the frames in
   which it was in view) is cheap to leave without a box, one whose person is found in every frame is dear.

A confirmed track that is hidden or leaves the view coasts on the floor for ``coast_s``: its gate grows
with the time unseen (the filter's white-acceleration noise), so when the person reappears where they
could have walked to, and looks like them, they get the same track back. The robot's own turns do not
move anyone: positions are in the odometry frame.
"""

from __future__ import annotations

import collections
import statistics
from typing import Any

import numpy as np
from scipy.special import chdtr, gammaincinv

from common.camera import CameraModel, box_depths_m
from common.config.appearance import AppearanceSection
from common.config.perception import TrackerSection
from common.floor import HEAD, FloorGeometry, FloorMeasurements, FloorNoise, Pose2D
from workstation_side.appearance import AppearanceDistance, AppearanceExtractor, Descriptor, Descriptors
from workstation_side.detection.boxes import iou_matrix
from workstation_side.detection.types import Detections
from workstation_side.tracking.association import assign
from workstation_side.tracking.context import FrameContext
from workstation_side.tracking.floor_kalman import FloorKalman
from workstation_side.tracking.kalman import BoxKalman, KalmanNoise
from workstation_side.tracking.tracker import Track

_NO_POSE = Pose2D()
_GRID = 8          # samples per side of a predicted box, for its visible share


def floor_noise(cfg: TrackerSection) -> FloorNoise:
    """The floor cues' noise from the ``[tracker]`` section."""
    return FloorNoise(depth_k=cfg.depth_noise_k, body_m=cfg.body_sigma_m, body_radius_m=cfg.body_radius_m,
                      edge_px=cfg.edge_sigma, centre_px=cfg.centre_sigma, nominal_height_m=cfg.nominal_height_m,
                      nominal_height_sigma_m=cfg.nominal_height_sigma_m,
                      learnt_height_sigma_m=cfg.learnt_height_sigma_m, cut_margin_px=cfg.cut_margin_px,
                      separation_m=cfg.separation_m, max_width_m=cfg.max_width_m)


class _FrameDetections:
    """What the tracker knows of each detection of the frame: box, score, floor position, descriptor."""

    def __init__(self, detections: Detections, floor: FloorMeasurements, pose: Pose2D,
                 descriptors: Descriptors | None) -> None:
        self.detections, self.floor, self.pose = detections, floor, pose
        self.xy, self.cov = pose.to_world(floor.xy, floor.cov)      # odometry frame
        self.alt_xy, self.alt_cov = pose.to_world(floor.alt_xy, floor.alt_cov)   # the second readings
        self.descriptors = descriptors
        self.pairs: _PairCues | None = None   # every track × every detection, once the tracks have predicted
        self.states: _FloorStates | None = None   # the tracks' floor states, stacked with the pairs


class _PairCues:
    """What association needs of every (track, detection) pair of a frame, computed once, after the tracks
    have predicted and before any takes a detection (a track takes at most one per frame, so its row holds
    for every stage): overlap with the predicted box, the floor distance of the better-fitting reading and
    whether that is the second one, the bearing distance, and the appearance distance. (T, D) each."""

    def __init__(self, iou: np.ndarray, d2: np.ndarray, second: np.ndarray, bearing: np.ndarray,
                 app: np.ndarray) -> None:
        self.iou, self.d2, self.second, self.bearing, self.app = iou, d2, second, bearing, app

    def of(self, track_rows: list[int], det_rows: np.ndarray) -> "_PairCues":
        """The sub-matrices of these tracks and detections."""
        ix = np.ix_(np.asarray(track_rows, dtype=np.intp), np.asarray(det_rows, dtype=np.intp))
        return _PairCues(self.iou[ix], self.d2[ix], self.second[ix], self.bearing[ix], self.app[ix])


class _FloorStates:
    """The tracks' floor positions and covariances of one frame, stacked once for all the pair cues: ``rows``
    (the tracks that have a floor state), ``xy`` (R, 2), ``cov`` (R, 2, 2); ``count`` tracks in all."""

    def __init__(self, tracks: "list[_FloorTrack]") -> None:
        self.count = len(tracks)
        kalmans = [(i, t.kalman) for i, t in enumerate(tracks) if t.kalman is not None]
        self.rows = np.array([i for i, _ in kalmans], dtype=np.intp)
        self.xy = np.array([k.x[:2] for _, k in kalmans]).reshape(-1, 2)
        self.cov = np.array([k.P[:2, :2] for _, k in kalmans]).reshape(-1, 2, 2)


class _FloorTrack:
    """The tracker's mutable state of one person."""

    def __init__(self, track_id: int, frame: _FrameDetections, row: int, stamp_ns: int, cfg: TrackerSection,
                 box_noise: KalmanNoise, rate: float) -> None:
        d = frame.detections
        self.track_id, self.cfg, self.rate = track_id, cfg, rate
        self.box = d.boxes[row].copy()
        self.box_kalman = BoxKalman(self.box, box_noise)
        self.box_noise = box_noise
        self.kalman: FloorKalman | None = None
        self.score = float(d.scores[row])
        self.truth_id = _truth(d.truth_ids, row)
        self.hits, self.misses, self.age = 1, 0, 1
        self.confirmed = cfg.min_hits <= 1
        self.detection_index = row
        self.last_seen_ns = stamp_ns
        self.descriptor: Descriptor | None = None
        self.heights: collections.deque[float] = collections.deque(maxlen=cfg.height_samples)
        self.height_m = float("nan")          # the median of ``heights``, kept as they come
        self.detection_rate = cfg.detection_rate_prior   # how often its person is found when in full view
        self.visible_share = 1.0              # of its predicted box, this frame: in the image, not behind anyone nearer
        self._observe(frame, row)

    @staticmethod
    def predict_all(tracks: "list[_FloorTrack]", dt: float) -> None:
        """Every track one frame on (its box) and ``dt`` seconds on (its floor state), in one pass each."""
        boxes = BoxKalman.predict_all([t.box_kalman for t in tracks])
        FloorKalman.predict_all([t.kalman for t in tracks if t.kalman is not None], dt)
        for t, box in zip(tracks, boxes):
            t.age += 1
            t.box = box

    @staticmethod
    def take_all(tracks: "list[_FloorTrack]", frame: _FrameDetections, rows: list[int], stamp_ns: int,
                 positions: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Track ``tracks[k]`` takes detection ``rows[k]`` at floor reading ``positions[k]`` (xy, cov): the box
        and floor filters of all of them in one batched update each, then each one's own bookkeeping."""
        boxes = frame.detections.boxes
        fresh = [k for k, t in enumerate(tracks) if t.misses <= t.cfg.max_misses]   # the others start afresh
        BoxKalman.update_all([tracks[k].box_kalman for k in fresh], boxes[[rows[k] for k in fresh]])
        on_floor = [k for k, t in enumerate(tracks) if t.kalman is not None and np.isfinite(positions[k][0]).all()]
        if on_floor:
            FloorKalman.update_all([tracks[k].kalman for k in on_floor],  # type: ignore[misc]
                                   np.stack([positions[k][0] for k in on_floor]),
                                   np.stack([positions[k][1] for k in on_floor]))
        blended: list[Descriptor | None] = [None] * len(tracks)
        known = [k for k, t in enumerate(tracks) if t.descriptor is not None]
        if frame.descriptors is not None and known:          # the running descriptors, in one pass
            d = frame.descriptors
            mine = np.array([rows[k] for k in known], dtype=np.intp)
            news = Descriptors(d.hist[mine], d.valid[mine], d.height_m[mine], d.coverage[mine])
            olds = Descriptors.stack([tracks[k].descriptor for k in known])  # type: ignore[misc]
            for k, b in zip(known, olds.blend(news, tracks[0].rate)):
                blended[k] = b
        for t, row, (xy, cov), b in zip(tracks, rows, positions, blended):
            t._took(frame, row, stamp_ns, xy, cov, b)

    def _took(self, frame: _FrameDetections, row: int, stamp_ns: int, xy: np.ndarray, cov: np.ndarray,
              blended: Descriptor | None) -> None:
        """The bookkeeping of a take whose filters (and running descriptor: ``blended``) :meth:`take_all` has
        updated."""
        d = frame.detections
        self.box = d.boxes[row].copy()
        if self.misses > self.cfg.max_misses:        # its box velocity is stale: start the box afresh
            self.box_kalman = BoxKalman(self.box, self.box_noise)
        self.score = float(d.scores[row])
        truth_id = _truth(d.truth_ids, row)
        if truth_id is not None:
            self.truth_id = truth_id
        self.hits += 1
        self.misses = 0
        self.detection_index = row
        self.last_seen_ns = stamp_ns
        self.confirmed = self.confirmed or self.hits >= self.cfg.min_hits
        self._observe(frame, row, xy, cov, blended)

    def _observe(self, frame: _FrameDetections, row: int, xy: np.ndarray | None = None,
                 cov: np.ndarray | None = None, blended: Descriptor | None = None) -> None:
        if xy is None or cov is None:          # a new track: a doubtful depth (perhaps an occluder's) is not used
            doubtful = bool(frame.floor.doubtful[row])
            xy = frame.alt_xy[row] if doubtful else frame.xy[row]
            cov = frame.alt_cov[row] if doubtful else frame.cov[row]
        if self.kalman is None and np.isfinite(xy).all():   # a filter that exists took xy in take_all
            c = self.cfg
            self.kalman = FloorKalman(xy, cov, accel_sigma=c.accel_sigma, speed_sigma=c.initial_speed_sigma,
                                      max_speed=c.max_speed)
        new = frame.descriptors[row] if frame.descriptors is not None else None
        head_clear = new is None or bool(new.valid[0])     # the head region not hidden by a nearer person
        h = float(frame.floor.height_m[row])
        if np.isfinite(h) and head_clear:
            self.heights.append(h)
            self.height_m = statistics.median(self.heights)
        if new is not None:
            self.descriptor = new if self.descriptor is None else (
                blended if blended is not None else self.descriptor.blend(new, self.rate))
            self.descriptor = self.descriptor.with_height(self.height_m)

    def miss(self) -> None:
        self.misses += 1
        self.detection_index = -1

    def learn_detection_rate(self) -> None:
        """After the frame's association: the running rate of being found, each frame weighted by how much of
        the person was in view (a frame behind someone else says nothing of how often the detector finds them)."""
        seen = 1.0 if self.misses == 0 else 0.0
        self.detection_rate += self.cfg.detection_rate_gain * self.visible_share * (seen - self.detection_rate)

    def snapshot(self) -> Track:
        k = self.kalman
        nan2 = np.full(2, np.nan)
        return Track(self.track_id, self.box.copy(), float(self.score), self.hits, self.misses, self.age,
                     self.confirmed, self.detection_index, self.box_kalman.velocity, self.truth_id,
                     floor_xy=k.xy if k is not None else nan2, floor_velocity=k.velocity if k is not None else nan2,
                     floor_cov=k.cov if k is not None else np.full((2, 2), np.nan), last_seen_ns=self.last_seen_ns,
                     descriptor=self.descriptor, height_m=self.height_m)


class FloorTracker:
    """Links each frame's detections to persistent people on the floor; one entry point, :meth:`update`."""

    def __init__(self, cfg: TrackerSection, camera: CameraModel, appearance: AppearanceSection,
                 extractor: AppearanceExtractor, *, mount_xy: tuple[float, float] = (0.0, 0.0),
                 frame_period_s: float = 1.0 / 30.0) -> None:
        self.cfg, self.camera = cfg, camera
        self.geometry = FloorGeometry(camera, mount_xy=mount_xy, noise=floor_noise(cfg))
        self.extractor = extractor
        self.distance = AppearanceDistance(appearance)
        self.rate = appearance.rate
        self.box_noise = KalmanNoise(cfg.position_noise, cfg.velocity_noise, cfg.measurement_noise)
        self.frame_period_ns = int(frame_period_s * 1e9)
        self._tracks: list[_FloorTrack] = []
        self._next_id = 1
        self._last_ns: int | None = None
        self.last_descriptors: Descriptors | None = None  # the last frame's detections' descriptors
        # The bearing gate: the 1-dof quantile of the floor gate's probability, chi2.ppf(chi2.cdf(g, 2), 1) by the
        # two functions scipy.stats.chi2 computes them with (the same numbers; scipy.stats takes a second to import).
        self._bearing_gate = float(2.0 * gammaincinv(0.5, chdtr(2, cfg.gate_chi2)))

    @classmethod
    def from_config(cls, cfg: Any) -> "FloorTracker":
        """From a HeelerConfig: ``[tracker]``, ``[camera]`` (model and mount), ``[appearance]``."""
        cam = cfg.camera
        return cls(cfg.tracker, CameraModel.from_config(cam), cfg.appearance, AppearanceExtractor.from_config(cfg),
                   mount_xy=(cam.mount_x_m, cam.mount_y_m), frame_period_s=1.0 / cam.fps)

    # -- the frame ---------------------------------------------------------------------------------
    def update(self, detections: Detections, context: FrameContext | None = None) -> list[Track]:
        """Advance to this frame with its detections; every live track, in id order."""
        stamp = self._stamp(context)
        dt = 0.0 if self._last_ns is None else max(stamp - self._last_ns, 0) / 1e9
        self._last_ns = stamp
        _FloorTrack.predict_all(self._tracks, dt)
        frame = self._measure(detections, context)
        frame.pairs = self._pair_cues(frame)
        self._see_visibility(frame)
        # A box that puts a person where a more confident one already does is weak evidence (ByteTrack's
        # second pass only, and no new track): a box across two people, a duplicate.
        confident = (detections.scores >= self.cfg.new_track_score) & ~self._crowded(frame)
        recent = [i for i, t in enumerate(self._tracks) if t.misses <= self.cfg.max_misses]
        coasting = [i for i, t in enumerate(self._tracks) if t.misses > self.cfg.max_misses]
        near_limit = self.cfg.continue_limit
        left, dets = self._match(recent, np.flatnonzero(confident), frame, stamp, self.continuation_cost, near_limit)
        waiting, newcomers = self._match(left + coasting, dets, frame, stamp, self.reidentification_cost,
                                         self.cfg.cost_limit)
        still_recent = [i for i in waiting if self._tracks[i].misses <= self.cfg.max_misses]
        left, _ = self._match(still_recent, np.flatnonzero(~confident), frame, stamp, self.continuation_cost,
                              near_limit)
        waiting = [i for i in waiting if i not in still_recent] + left
        for i in waiting:
            self._tracks[i].miss()
        for t in self._tracks:
            t.learn_detection_rate()
        for d in newcomers:
            self._tracks.append(_FloorTrack(self._next_id, frame, int(d), stamp, self.cfg, self.box_noise, self.rate))
            self._next_id += 1
        self._tracks = [t for t in self._tracks if self._alive(t, stamp)]
        return [t.snapshot() for t in self._tracks]

    def _crowded(self, frame: _FrameDetections) -> np.ndarray:
        """(D,): detections that put a person where a more confident detection already puts someone: closer
        across the view than two people can stand side by side (``separation_m``) and at the same distance
        within the noise of both (the floor gate). Two people cannot be there; the less confident box shows
        someone else's second reading (a box across two people, a duplicate), and is only weak evidence.
        Greedy by score, as non-maximum suppression on the floor: a box already found crowded crowds no one."""
        fl, n = frame.floor, len(frame.detections.boxes)
        out = np.zeros(n, dtype=bool)
        placed = np.flatnonzero(np.isfinite(fl.xy).all(axis=1))
        if len(placed) < 2:
            return out
        xy, cov = fl.xy[placed] - self.geometry.mount, fl.cov[placed]
        gap = xy[:, None, :] - xy[None, :, :]                                  # (P, P, 2)
        s = cov[:, None] + cov[None, :]
        a, b, d = s[..., 0, 0], s[..., 0, 1], s[..., 1, 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            d2 = (d * gap[..., 0] ** 2 - 2 * b * gap[..., 0] * gap[..., 1] + a * gap[..., 1] ** 2) / (a * d - b * b)
            mid = (xy[:, None, :] + xy[None, :, :]) / 2.0
            ray = mid / np.linalg.norm(mid, axis=2, keepdims=True)
            across = np.abs(ray[..., 0] * gap[..., 1] - ray[..., 1] * gap[..., 0])
        scores = frame.detections.scores[placed]
        close = (d2 <= self.cfg.gate_chi2) & (across < self.cfg.separation_m) & (scores[None, :] < scores[:, None])
        for k in np.argsort(-scores, kind="stable"):     # most confident first; most frames have no pair at all
            if close[k].any() and not out[placed[k]]:
                out[placed[close[k] & ~out[placed]]] = True
        return out

    @property
    def tracks(self) -> list[Track]:
        """The live tracks as of the last update."""
        return [t.snapshot() for t in self._tracks]

    def _stamp(self, context: FrameContext | None) -> int:
        if context is not None:
            return int(context.stamp_ns)
        return 0 if self._last_ns is None else self._last_ns + self.frame_period_ns

    def _measure(self, detections: Detections, context: FrameContext | None) -> _FrameDetections:
        """Floor positions (odometry frame) and descriptors of this frame's detections."""
        boxes = detections.boxes
        depth = context.depth_mm if context is not None else None
        if depth is not None and len(boxes):
            z = box_depths_m(depth, boxes)
            floor = self.geometry.measure(boxes, z.patch, own_depth_m=z.own)
        else:
            floor = self.geometry.measure(boxes)
        pose = context.pose if context is not None and context.pose is not None else _NO_POSE
        descriptors = None
        if context is not None and context.color is not None:
            descriptors = self.extractor.describe(context.color, boxes, hidden_by=floor.hides, heights_m=floor.height_m)
        self.last_descriptors = descriptors
        return _FrameDetections(detections, floor, pose, descriptors)

    # -- association ---------------------------------------------------------------------------
    def continuation_cost(self, track_rows: list[int], det_rows: np.ndarray, frame: _FrameDetections) -> np.ndarray:
        """(T, D) costs of continuing recently seen tracks: 1 − IoU with the predicted box, averaged with the
        appearance distance where both are described; inf outside the image gate (``min_iou``) or the
        floor gate."""
        c = self.cfg
        pairs = self._pairs(frame).of(track_rows, det_rows)
        iou, d2, app = pairs.iou, pairs.d2, pairs.app
        looks = np.isfinite(app)
        total = c.overlap_weight * (1.0 - iou) + np.where(looks, c.appearance_weight * np.nan_to_num(app), 0.0)
        cost = total / (c.overlap_weight + np.where(looks, c.appearance_weight, 0.0))
        allowed = (iou >= c.min_iou) & ~(d2 > c.gate_chi2)
        return np.where(allowed, cost, np.inf)

    def reidentification_cost(self, track_rows: list[int], det_rows: np.ndarray,
                              frame: _FrameDetections) -> np.ndarray:
        """(T, D) costs of giving a detection to a track by where the person could be and what they look
        like: the floor distance over its gate (for a detection without a floor position, the distance of its
        box's column from a recent track's predicted bearing over that gate: a bearing alone does not bring
        back a coasting track), averaged with the appearance distance; inf outside the gate, or (for a track
        unseen for ``max_misses`` frames) for someone who does not look like it (``reid_distance``)."""
        c = self.cfg
        tracks = [self._tracks[i] for i in track_rows]
        pairs = self._pairs(frame).of(track_rows, det_rows)
        d2 = pairs.d2
        # A detection with no floor position still has a bearing: its box's column.
        bearing = pairs.bearing
        no_floor = ~np.isfinite(frame.xy[det_rows]).all(axis=1)[None, :] | (np.isnan(d2) & frame.floor.doubtful[det_rows][None, :])
        gated = np.where(no_floor, bearing / self._bearing_gate, np.nan_to_num(d2, nan=np.inf) / c.gate_chi2)
        app = pairs.app
        looks = np.isfinite(app)
        stale = np.array([t.misses > c.max_misses for t in tracks])[:, None]
        total = c.floor_weight * np.minimum(np.nan_to_num(gated, nan=np.inf), 1.0) \
            + np.where(looks, c.appearance_weight * np.nan_to_num(app), 0.0)
        cost = total / (c.floor_weight + np.where(looks, c.appearance_weight, 0.0))
        allowed = (gated <= 1.0) & (~stale | ~looks | (app < c.reid_distance)) & ~(stale & no_floor)
        return np.where(allowed, cost, np.inf)

    def _pairs(self, frame: _FrameDetections) -> _PairCues:
        if frame.pairs is None:                # a cost asked for outside update(): as of the tracks' state now
            frame.pairs = self._pair_cues(frame)
        return frame.pairs

    def _pair_cues(self, frame: _FrameDetections) -> _PairCues:
        """Every track × every detection of the frame, in one pass each."""
        tracks, n = self._tracks, len(frame.detections.boxes)
        rows = np.arange(n, dtype=np.intp)
        states = frame.states = _FloorStates(tracks)
        if not tracks or not n:
            empty = np.zeros((len(tracks), n))
            return _PairCues(empty, empty, empty.astype(bool), empty, empty)
        iou = iou_matrix(np.stack([t.box for t in tracks]), frame.detections.boxes)
        d2, second = self._floor_d2(states, rows, frame)
        return _PairCues(iou, d2, second, self._bearing_d2(states, rows, frame), self._appearance(tracks, rows, frame))

    def _bearing_d2(self, states: _FloorStates, det_rows: np.ndarray, frame: _FrameDetections) -> np.ndarray:
        """(T, D) squared Mahalanobis distances in the image column between each track's predicted position
        and each detection's box centre (1 dof); NaN without a floor state or behind the camera."""
        out = np.full((states.count, len(det_rows)), np.nan)
        rows, xy, cov = states.rows, states.xy, states.cov
        if not len(rows) or not len(det_rows):
            return out
        k = self.camera.intrinsics
        rot = frame.pose.rotation()
        local = frame.pose.to_local(xy) - self.geometry.mount
        ahead, left = local[:, 0], local[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = k.cx - k.fx * left / ahead                                    # a level camera's column
            jac = np.stack([k.fx * left / ahead ** 2, -k.fx / ahead], axis=1) @ rot.T   # du / d(odom x, y)
        var_track = np.einsum("ni,nij,nj->n", jac, cov, jac)
        b = frame.detections.boxes[det_rows]
        width = b[:, 2] - b[:, 0]
        side_cut = (b[:, 0] <= self.cfg.cut_margin_px) | (b[:, 2] >= k.width - 1 - self.cfg.cut_margin_px)
        var_det = np.where(side_cut, width, self.cfg.centre_sigma * width) ** 2
        gap = (b[:, 0] + b[:, 2])[None, :] / 2.0 - u[:, None]
        d2 = gap ** 2 / (var_track[:, None] + var_det[None, :])
        out[rows] = np.where((ahead > 0.3)[:, None], d2, np.nan)
        return out


    def _floor_d2(self, states: _FloorStates, det_rows: np.ndarray,
                  frame: _FrameDetections) -> tuple[np.ndarray, np.ndarray]:
        """(T, D) squared Mahalanobis distances of each detection's better-fitting reading (its floor position
        or, where that may be someone else's, its second reading), and whether the second one is taken. NaN
        where a pair has no floor distance, and where a doubtful depth (perhaps an occluder's) fits neither
        way: the floor then does not decide."""
        d2 = self._mahalanobis(states, frame.xy[det_rows], frame.cov[det_rows])
        second = np.zeros(d2.shape, dtype=bool)
        alt = frame.alt_xy[det_rows]
        if np.isfinite(alt).any():
            d2_alt = self._mahalanobis(states, alt, frame.alt_cov[det_rows])
            second = np.isfinite(d2_alt) & ~(d2 <= d2_alt)
            d2 = np.where(second, d2_alt, d2)
        doubtful = frame.floor.doubtful[det_rows][None, :]
        nowhere = doubtful & ~(d2 <= self.cfg.gate_chi2)
        return np.where(nowhere, np.nan, d2), second & ~nowhere

    @staticmethod
    def _mahalanobis(states: _FloorStates, xy: np.ndarray, cov: np.ndarray) -> np.ndarray:
        """(T, D) squared Mahalanobis distances; NaN where the track or the detection has no floor position."""
        out = np.full((states.count, len(xy)), np.nan)
        rows, txy, tcov = states.rows, states.xy, states.cov
        if not len(rows) or not len(xy):
            return out
        gap = xy[None, :, :] - txy[:, None, :]                        # (T', D, 2)
        s = tcov[:, None] + cov[None, :]                              # (T', D, 2, 2)
        a, b, d = s[..., 0, 0], s[..., 0, 1], s[..., 1, 1]
        det = a * d - b * b
        with np.errstate(invalid="ignore", divide="ignore"):
            d2 = (d * gap[..., 0] ** 2 - 2 * b * gap[..., 0] * gap[..., 1] + a * gap[..., 1] ** 2) / det
        out[rows] = d2
        return out

    def _appearance(self, tracks: list[_FloorTrack], det_rows: np.ndarray, frame: _FrameDetections) -> np.ndarray:
        out = np.full((len(tracks), len(det_rows)), np.nan)
        rows = [i for i, t in enumerate(tracks) if t.descriptor is not None]
        if frame.descriptors is None or not rows or not len(det_rows):
            return out
        known = Descriptors.stack([tracks[i].descriptor for i in rows])  # type: ignore[misc]
        d = frame.descriptors
        dets = Descriptors(d.hist[det_rows], d.valid[det_rows], d.height_m[det_rows], d.coverage[det_rows])
        out[rows] = self.distance.matrix(known, dets)
        return out

    def _match(self, track_rows: list[int], det_rows: np.ndarray, frame: _FrameDetections, stamp: int,
               cost_of: Any, limit: float) -> tuple[list[int], np.ndarray]:
        """Assign ``det_rows`` to the tracks ``track_rows`` by ``cost_of``; the tracks and detections left over."""
        if not track_rows or det_rows.size == 0:
            return track_rows, det_rows
        cost = cost_of(track_rows, det_rows, frame)
        pairs, lone_tracks, lone_dets = assign(cost, limit, lone_rows=self._miss_costs(track_rows, limit))
        if len(pairs):
            matched = [self._tracks[track_rows[r]] for r, _ in pairs]
            rows = np.array([det_rows[col] for _, col in pairs], dtype=np.intp)
            cues = self._pairs(frame)                               # as before any take
            t_rows = np.array([track_rows[r] for r, _ in pairs], dtype=np.intp)
            d2, second = cues.d2[t_rows, rows], cues.second[t_rows, rows]
            taken = rows.tolist()
            positions = [self._position_for(t, frame, row, float(d2[k]), bool(second[k]))
                         for k, (t, row) in enumerate(zip(matched, taken))]
            _FloorTrack.take_all(matched, frame, taken, stamp, positions)
        return [track_rows[r] for r in lone_tracks], det_rows[lone_dets]

    def _position_for(self, t: _FloorTrack, frame: _FrameDetections, row: int, d2: float,
                      second: bool) -> tuple[np.ndarray, np.ndarray]:
        """The reading of detection ``row`` that fits track ``t`` (``d2``, ``second``: their
        :meth:`_floor_d2`): its second one where that fits better, a head-top position measured again with the
        track's own learnt height (the frame used the nominal)."""
        if second:
            return frame.alt_xy[row], frame.alt_cov[row]
        if t.kalman is not None and np.isnan(d2) and frame.floor.doubtful[row]:
            return np.full(2, np.nan), np.full((2, 2), np.nan)          # an occluder's depth: no position
        h = t.height_m
        if frame.floor.source[row] != HEAD or not np.isfinite(h):
            return frame.xy[row], frame.cov[row]
        xy, cov = self.geometry.head_top(frame.detections.boxes[row:row + 1], np.array([h]))
        if not np.isfinite(xy).all():
            return frame.xy[row], frame.cov[row]
        xy, cov = frame.pose.to_world(xy, cov)
        return xy[0], cov[0]

    def _see_visibility(self, frame: _FrameDetections) -> None:
        """Each recent track's visible share this frame: the part of its predicted box inside the image and
        not behind the predicted box of a recent track known to be nearer (nearer on the floor where both are
        on it, else lower in the image). Sampled on a grid of the box (a union of boxes has no closed form);
        the grid is columns × rows, so a sample is covered where its column and its row both lie in a nearer
        box: one batched product of the two (R, G, R) tables."""
        tracks = self._tracks
        for t in tracks:
            t.visible_share = 0.0             # a coasting track's box means nothing: not known to be in view
        recent = [i for i, t in enumerate(tracks) if t.misses <= self.cfg.max_misses]
        if not recent:
            return
        boxes = np.stack([tracks[i].box for i in recent])                             # (R, 4)
        g = (np.arange(_GRID) + 0.5) / _GRID
        u = boxes[:, None, 0] + g[None, :] * (boxes[:, 2] - boxes[:, 0])[:, None]     # (R, G) sample columns
        v = boxes[:, None, 1] + g[None, :] * (boxes[:, 3] - boxes[:, 1])[:, None]     # (R, G) sample rows
        k = self.camera.intrinsics
        in_u, in_v = (u >= 0) & (u <= k.width - 1), (v >= 0) & (v <= k.height - 1)
        clear = in_u[:, :, None] & in_v[:, None, :]                                   # (R, G, G) in the image
        if len(recent) > 1:
            near = self._nearer(recent, boxes, frame)                # (R, R): [i, j] when j is nearer than i
            cols = (u[:, :, None] >= boxes[None, None, :, 0]) & (u[:, :, None] <= boxes[None, None, :, 2])
            rows = (v[:, :, None] >= boxes[None, None, :, 1]) & (v[:, :, None] <= boxes[None, None, :, 3])
            covers = (cols & near[:, None, :]).astype(np.float64) @ rows.transpose(0, 2, 1).astype(np.float64)
            clear &= covers == 0.0
        for i, share in zip(recent, clear.mean(axis=(1, 2))):
            tracks[i].visible_share = float(share)

    def _nearer(self, recent: list[int], boxes: np.ndarray, frame: _FrameDetections) -> np.ndarray:
        """(R, R) for the tracks ``recent`` with predicted ``boxes``: ``[i, j]`` when track j stands nearer the
        camera than track i: by their floor ranges where both have a floor state (the frame's stacked states),
        else by their boxes' bottoms (the lower one is nearer on a floor)."""
        n = len(recent)
        rng = np.full(len(self._tracks), np.nan)
        states = frame.states
        if states is not None and len(states.rows):       # update() stacks them with the pair cues
            rng[states.rows] = np.linalg.norm(frame.pose.to_local(states.xy) - self.geometry.mount, axis=1)
        rng = rng[recent]
        bottom = boxes[:, 3]
        both = np.isfinite(rng)[:, None] & np.isfinite(rng)[None, :]
        by_floor = rng[None, :] < rng[:, None]
        by_image = bottom[None, :] > bottom[:, None]
        return np.where(both, by_floor, by_image) & ~np.eye(n, dtype=bool)

    def _miss_costs(self, track_rows: list[int], limit: float) -> np.ndarray:
        """(T,) each track's cost of taking no box: ``limit / 2`` for a track found as often as the prior
        (``detection_rate_prior``), more or less by ``miss_weight`` per unit of log-odds of its own detection
        rate over the prior. A track whose person is seldom found is cheap to leave without a box, so in a frame
        where its person is missed it does not take a neighbour's box that only fits it fairly; a track whose
        person is found in every frame is dear to leave without one, so it keeps its person through a frame
        whose box fits it less well, against a track that fits it better but is often missed. The assignment
        weighs both: a track takes a box only where that costs less than the two left alone. A tentative track
        is not yet known to be anyone: until it is confirmed, its rate counts ``hits / min_hits`` of itself."""
        c = self.cfg
        tracks = [self._tracks[i] for i in track_rows]     # a tentative track is not yet known to be anyone
        found = np.clip([t.detection_rate * (1.0 if t.confirmed else t.hits / c.min_hits) for t in tracks], 0.02, 0.98)
        prior = c.detection_rate_prior
        odds = np.log(found / (1.0 - found)) - np.log(prior / (1.0 - prior))
        return np.maximum(limit / 2.0 + c.miss_weight * odds, 0.0)

    def _alive(self, t: _FloorTrack, stamp: int) -> bool:
        if t.misses == 0:
            return True
        if not t.confirmed:
            return False
        if t.kalman is None:                      # never on the floor: an image track's lifetime
            return t.misses <= self.cfg.max_misses
        return (stamp - t.last_seen_ns) / 1e9 <= self.cfg.coast_s


def _truth(truth_ids: np.ndarray | None, row: int) -> int | None:
    return None if truth_ids is None else int(truth_ids[row])
