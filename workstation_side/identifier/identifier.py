"""The target identifier: features → OzaBoost score → windowed decision → online update.

Usage (what perception calls)::

    ident = TargetIdentifier(cfg.identifier, CameraModel.from_config(cfg.camera))
    ident.select(obs, track_id=7)      # the operator's pick; initial training starts here
    verdict = ident.update(obs)        # every frame after that
    ident.clear()                      # back to waiting

Where heeler goes beyond the paper (DESIGN §3): a person without valid depth is still decided
(the height learners abstain instead of the frame being dropped); f2 compares with the target's
long-term height (median of confirmed heights) rather than the last frame's; only unambiguous
frames are learnt; the target's track is kept by continuity, re-identified after an occlusion
against its predicted state, and a wrong pick is reverted when another track's windowed height
evidence clearly beats the followed one's (:mod:`.evidence`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.camera import CameraModel
from common.config.identifier import IdentifierSection
from common.errors import SelectionError
from workstation_side.identifier.boosting.ozaboost import OzaBoost
from workstation_side.identifier.color import HsvColorModel
from workstation_side.identifier.evidence import TrackEvidence
from workstation_side.identifier.features import (COLOR, HEIGHT, N_FEATURES, PARTIAL_WIDTH, PERSON_WIDTH_M,
                                                  Measurements, feature_matrix, measure, occluded_by_nearer,
                                                  overlap_matrix, pairwise_overlap)
from workstation_side.identifier.memory import TargetMemory
from workstation_side.identifier.timing import FrameClock

EDGE_PX = 8.0        # a box this close to the image's left or right edge is cut there
REACH_SLACK_M = 0.3  # a returning track's distance may be off the target's last by this, whatever the time
from workstation_side.identifier.states import State, Training, Waiting


@dataclass(frozen=True)
class Observation:
    """One frame of people: BGR image, optional uint16 depth in mm, track ids and boxes (u_min, v_min, u_max, v_max);
    ``stamp_ns``, the frame's stamp, lets the identifier measure the frame rate (without it: 30 fps)."""

    color: np.ndarray
    depth: np.ndarray | None
    track_ids: np.ndarray
    boxes: np.ndarray
    stamp_ns: int | None = None

    def __post_init__(self) -> None:
        ids = np.asarray(self.track_ids, dtype=np.int64).reshape(-1)
        boxes = np.asarray(self.boxes, dtype=np.float64).reshape(-1, 4)
        if len(ids) != len(boxes):
            raise ValueError(f"{len(ids)} track ids but {len(boxes)} boxes")
        if len(set(ids.tolist())) != len(ids):
            raise ValueError("track ids of one frame must be unique")
        if self.color.ndim != 3 or self.color.shape[2] != 3:
            raise ValueError(f"color must be H x W x 3 BGR, not {self.color.shape}")
        if self.depth is not None and self.depth.shape[:2] != self.color.shape[:2]:
            raise ValueError(f"depth {self.depth.shape} does not match color {self.color.shape}")
        object.__setattr__(self, "track_ids", ids)
        object.__setattr__(self, "boxes", boxes)


@dataclass(frozen=True)
class Verdict:
    """The identifier's answer for one frame; per-person arrays follow the observation's order."""

    state: str
    target_track_id: int | None
    target_index: int | None
    confidence: float
    track_ids: np.ndarray
    features: np.ndarray      # (N, 4) color, height, location, IoU; NaN where unknown
    scores: np.ndarray        # (N,) classifier probability of being the target (NaN while waiting)
    distance_m: np.ndarray    # (N,) forward distance, NaN without valid depth
    height_m: np.ndarray      # (N,)
    angle_h_deg: np.ndarray   # (N,) positive to the left
    is_target: np.ndarray     # (N,) bool
    frames_lost: int = 0


@dataclass
class Frame:
    """One observation as the identifier worked on it."""

    frame_no: int
    obs: Observation
    meas: Measurements
    features: np.ndarray
    X: np.ndarray             # the classifier's input (features, or their first two)
    scores: np.ndarray
    bins: np.ndarray          # color bins of every ROI pixel, to learn the target's color
    color_ok: np.ndarray
    overlap: np.ndarray       # largest mIoU with another box of the frame
    _index: dict[int, int] = field(default_factory=dict)

    def index_of(self, track_id: int | None) -> int | None:
        if track_id is None:
            return None
        if not self._index:
            self._index = {t: i for i, t in enumerate(self.obs.track_ids.tolist())}
        return self._index.get(int(track_id))


def initial_samples(thresholds: np.ndarray, n_pos: int, n_neg: int,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Paper §4.1: positives uniform in [thresholds, 1], negatives uniform in [0, 1] outside that box; shuffled."""
    t = np.asarray(thresholds, dtype=np.float64)
    pos = t + (1.0 - t) * rng.random((n_pos, len(t)))
    neg = np.empty((0, len(t)))
    while len(neg) < n_neg:
        cand = rng.random((2 * (n_neg - len(neg)) + 8, len(t)))
        neg = np.concatenate([neg, cand[~np.all(cand >= t, axis=1)]])
    X = np.concatenate([pos, neg[:n_neg]])
    Y = np.concatenate([np.ones(n_pos, dtype=int), np.zeros(n_neg, dtype=int)])
    order = rng.permutation(len(X))
    return X[order], Y[order]


class TargetIdentifier:
    """Decides, frame by frame, which tracked person is the operator's target."""

    def __init__(self, cfg: IdentifierSection, camera: CameraModel) -> None:
        self.cfg = cfg
        self.camera = camera
        self.n_used = 2 if cfg.two_features else N_FEATURES
        self.memory = TargetMemory(cfg.height_memory, cfg.height_bound_m / 2.0)
        self.evidence = TrackEvidence(cfg.window_frames)
        self.clock = FrameClock()
        self.state: State = Waiting()
        self.frame_no = 0
        self.last_missed_frame = -1
        self._target_index: int | None = None
        self._reset_model()

    # -- public API ------------------------------------------------------------------------------
    @property
    def state_name(self) -> str:
        return self.state.name

    def select(self, obs: Observation, *, track_id: int | None = None,
               pixel: tuple[float, float] | None = None) -> Verdict:
        """The operator picks the target (by track id, or the smallest box containing a pixel)."""
        if (track_id is None) == (pixel is None):
            raise SelectionError("select needs exactly one of track_id= or pixel=")
        if pixel is not None:
            track_id = self._track_at(obs, pixel)
        ids = obs.track_ids.tolist()
        if track_id not in ids:
            raise SelectionError(f"track {track_id} is not in this frame (tracks: {ids})")
        i = ids.index(track_id)
        self.clear()
        m = measure(self.camera, obs.boxes, obs.depth, depth_stride=self.cfg.depth_stride)
        if not self.color.learn(obs.color, obs.boxes[i]):
            raise SelectionError(f"track {track_id}'s box {obs.boxes[i].tolist()} is too small to learn a color from")
        self.memory.observe(int(track_id), obs.boxes[i], float(m.angle_h_deg[i]), continuous=False)
        self.memory.confirm_height(float(m.height_m[i]))
        self.state = Training(self.cfg.training_frames)
        return self.update(obs)

    def update(self, obs: Observation) -> Verdict:
        """Decide the target in this frame, learn from it if it is unambiguous, and say what was decided."""
        self.frame_no += 1
        self._target_index = None
        self.clock.tick(obs.stamp_ns)
        if isinstance(self.state, Waiting):
            return self._verdict(self._waiting_frame(obs))
        frame = self._assess(obs)
        self.state = self.state.update(self, frame)
        return self._verdict(frame)

    def clear(self) -> None:
        """Forget the target and everything learnt since selection; wait for a new selection."""
        self.state = Waiting()
        self.memory.reset()
        self.evidence.clear()
        self._reset_model()

    # -- per frame ---------------------------------------------------------------------------------
    def _reset_model(self) -> None:
        cfg = self.cfg
        rng = np.random.default_rng(cfg.seed)
        self.classifier = OzaBoost(self.n_used, 2, n_models=cfg.learners, seed=cfg.seed)
        X, Y = initial_samples(np.asarray(cfg.init_thresholds)[:self.n_used], cfg.init_positives,
                               cfg.init_negatives, rng)
        for x, y in zip(X, Y):
            self.classifier.learn_one(x, int(y))
        self.color = HsvColorModel.from_config(cfg)

    def _waiting_frame(self, obs: Observation) -> Frame:
        n = len(obs.track_ids)
        m = measure(self.camera, obs.boxes, obs.depth, depth_stride=self.cfg.depth_stride)
        nan = np.full((n, N_FEATURES), np.nan)
        return Frame(self.frame_no, obs, m, nan, nan, np.full(n, np.nan), np.zeros((n, 0), dtype=int),
                     np.zeros(n, dtype=bool), np.zeros(n))

    def _assess(self, obs: Observation) -> Frame:
        """Measurements, the four features against the target's (predicted) state, and scores."""
        cfg = self.cfg
        m = measure(self.camera, obs.boxes, obs.depth, depth_stride=self.cfg.depth_stride)
        pairs = overlap_matrix(obs.boxes)
        hidden = occluded_by_nearer(obs.boxes, cfg.overlap_ambiguous, pairs)
        if hidden.any():  # a nearer person's depth would give them someone else's height
            m = Measurements(np.where(hidden, np.nan, m.distance_m), np.where(hidden, np.nan, m.height_m),
                             m.angle_h_deg)
        f1, bins = self.color.features(obs.color, obs.boxes)
        use_location = self.memory.lost_span <= cfg.lost_location_frames
        ref = self.memory.reference(use_location=use_location, slack_per_frame_deg=cfg.lost_angle_rate_deg,
                                    max_slack_deg=cfg.angle_bound_deg, iou_frames=cfg.window_frames,
                                    frame_scale=self.clock.scale)
        feats = feature_matrix(f1, m, obs.boxes, ref, height_bound_m=cfg.height_bound_m,
                               angle_bound_deg=cfg.angle_bound_deg, use_location=use_location)
        X = np.ascontiguousarray(feats[:, :self.n_used])
        scores = self.classifier.predict_proba_many(X)[:, 1] if len(X) else np.zeros(0)
        overlap = pairwise_overlap(obs.boxes, pairs)
        frame = Frame(self.frame_no, obs, m, feats, X, scores, bins, ~np.isnan(f1), overlap)
        self.evidence.update(self.frame_no, obs.track_ids, scores, feats[:, COLOR], feats[:, HEIGHT],
                             overlap <= cfg.overlap_ambiguous, cfg.accept_score)
        return frame

    # -- decisions the states call -------------------------------------------------------------------
    def confirm(self, frame: Frame, i: int, *, trusted: bool) -> None:
        """Person i is the target: remember its state and learn from the frame unless it is ambiguous."""
        cfg = self.cfg
        tid = int(frame.obs.track_ids[i])
        self._target_index = i
        self.memory.observe(tid, frame.obs.boxes[i], float(frame.meas.angle_h_deg[i]),
                            continuous=tid == self.memory.track_id, distance_m=float(frame.meas.distance_m[i]))
        other_shirt = bool(self._another_shirt(frame)[i])
        if not other_shirt:  # beside someone in another shirt under the target's id proves nothing about anyone
            self.memory.companions.update(t for t in frame.obs.track_ids.tolist() if t != tid)
        if frame.overlap[i] > cfg.overlap_ambiguous:
            return
        others = np.delete(frame.scores, i)
        if not trusted and (frame.scores[i] < cfg.accept_score
                            or (len(others) and frame.scores[i] - others.max() < cfg.update_margin)):
            return
        Y = np.zeros(len(frame.X), dtype=int)
        Y[i] = 1
        self.classifier.learn_many(frame.X, Y)
        if frame.color_ok[i] and not other_shirt:  # never learn another shirt
            self.color.learn_bins(frame.bins[i])
        self.memory.confirm_height(float(frame.meas.height_m[i]))

    def switch_to(self, frame: Frame, i: int) -> None:
        """The target is now person i (re-identified, taken over or corrected)."""
        self.memory.companions.discard(int(frame.obs.track_ids[i]))
        self.memory.observe(int(frame.obs.track_ids[i]), frame.obs.boxes[i], float(frame.meas.angle_h_deg[i]),
                            continuous=False)
        self.confirm(frame, i, trusted=False)

    def correction_candidate(self, frame: Frame, i: int) -> int | None:
        """Another track whose windowed height match beats the followed one's by ``switch_margin``."""
        cfg = self.cfg
        mine = self.evidence.get(int(frame.obs.track_ids[i]))
        need = cfg.reid_frames
        if mine is None or mine.height_n < need:
            return None
        best, best_h = None, mine.height + cfg.switch_margin
        for k, tid in enumerate(frame.obs.track_ids.tolist()):
            rec = self.evidence.get(tid)
            if k == i or rec is None or rec.height_n < need or rec.last_seen != frame.frame_no:
                continue
            color_ok = np.isnan(mine.color) or np.isnan(rec.color) or rec.color >= mine.color - cfg.switch_margin
            if rec.height >= best_h and rec.height >= 1.0 - cfg.switch_margin and color_ok:
                best, best_h = k, rec.height
        return best

    def takeover_candidate(self, frame: Frame, i: int) -> int | None:
        """When the followed track scores low: a track never seen beside the target that has clearly
        scored as the target for ``reid_frames`` frames (the tracker moved the target to a new id)."""
        cfg = self.cfg
        s = frame.scores
        order = np.argsort(s)[::-1]
        k = int(order[0]) if order[0] != i else (int(order[1]) if len(order) > 1 else None)
        if k is None or s[k] < cfg.accept_score or s[k] - s[i] < cfg.update_margin:
            return None
        tid = int(frame.obs.track_ids[k])
        rec = self.evidence.get(tid)
        if tid in self.memory.companions or rec is None or rec.streak < cfg.reid_frames:
            return None
        return k if self._looks_like_target(tid) else None

    def _looks_like_target(self, track_id: int) -> bool:
        """No windowed evidence against the track's height (a look-alike of another height is refused)."""
        rec = self.evidence.get(track_id)
        return rec is None or rec.height_n == 0 or rec.height >= 1.0 - self.cfg.switch_margin

    def reidentify(self, frame: Frame) -> int | None:
        """The target's track is gone: the best candidate that has scored as the target long enough.

        The target's own track coming back is taken at once soon after the loss when it scores as the
        target (the tracker says it is the same person; a detector missing someone for a frame is
        common), without asking for its windowed height evidence — the followed track is not asked for
        it either; later only if it clearly outscores the other candidates. So is a track first seen
        since the target vanished, at least two frames ago, that clearly outscores the others (the
        tracker gave the target a new id) — while location still counts, so where it appears agrees.
        Any other track needs ``reid_frames`` consecutive frames scoring as the target *since the loss*
        (a track that scored well beside the target was a rival, not the target). All need a windowed
        height match that is not poor, and to be in view (not cut by the image's side). Tracks that were
        seen beside the target are someone else and never qualify (a tracker's id swap is the wrong-pick
        correction's business).
        """
        cfg = self.cfg
        s = frame.scores
        ids = frame.obs.track_ids.tolist()
        lost, span = self.memory.frames_lost, self.memory.lost_span
        in_view = self._in_view(frame.obs.boxes, frame.meas.distance_m)
        other_shirt = self._another_shirt(frame)
        eligible = np.array([t not in self.memory.companions and self._looks_like_target(t) for t in ids],
                            dtype=bool) & in_view & ~other_shirt
        own = frame.index_of(self.memory.track_id)
        if own is not None:
            d = float(frame.meas.distance_m[own])
            if not self.reachable(d, span):
                # Its id, but too far from where the target was: the tracker gave it to someone else. Until its
                # depth agrees again it is a track like any other, its streak (the target's) starts again.
                self.handed_over(frame, own)
            elif np.isfinite(d) and not other_shirt[own]:
                self.memory.handed_over = None  # where the target could be after all: a bad depth reading passed
        if self.memory.handed_over == self.memory.track_id:
            own = None
        if own is not None and s[own] >= cfg.accept_score and span <= cfg.window_frames:
            return own  # its own track, back at once: as if it had been followed on (no height evidence asked)
        best, best_s = None, cfg.accept_score
        for k in np.flatnonzero(eligible & (s >= cfg.accept_score)).tolist():
            tid = ids[k]
            if tid == self.memory.track_id and own is not None and self._clear_winner(s, eligible, k):
                return k
            rec = self.evidence.get(tid)
            if lost >= 2 and span <= cfg.lost_location_frames and rec.first_seen > self.frame_no - lost \
                    and self._clear_winner(s, eligible, k):
                return k  # new since the target vanished (not a one-frame miss), clearly the best, where it could be
            if min(rec.streak, lost) >= cfg.reid_frames and s[k] >= best_s:
                best, best_s = k, s[k]
        return best

    def _another_shirt(self, frame: Frame) -> np.ndarray:
        """People clear of other boxes whose color matches the target's less than ``color_veto``: not the
        target, whatever location and height say."""
        f1 = frame.features[:, COLOR]
        with np.errstate(invalid="ignore"):
            return (f1 < self.cfg.color_veto) & (frame.overlap <= self.cfg.overlap_ambiguous)

    def newcomers_unproven(self, frame: Frame) -> None:
        """The followed track is lost: tracks born in the last ``window_frames`` (nominal) were seen beside a
        track that may already not have been the target's — a tracker swapping ids gives the target a new
        one just then — so being seen beside it proves nothing; they are not companions."""
        recent = self.frame_no - self.cfg.window_frames / max(self.clock.scale, 1e-9)
        for tid in frame.obs.track_ids.tolist():
            rec = self.evidence.get(tid)
            if rec is not None and rec.first_seen >= recent:
                self.memory.companions.discard(tid)

    def handed_over(self, frame: Frame, i: int) -> None:
        """The target's track ``i`` is someone else now (the tracker gave its id away)."""
        self.memory.handed_over = self.memory.track_id
        self.evidence.get(int(frame.obs.track_ids[i])).streak = 0

    def reachable(self, distance_m: float, frames: float) -> bool:
        """Whether the target could be at ``distance_m`` now, ``frames`` nominal (30 fps) frames after it was
        last seen (``clock.scale`` per real frame)."""
        last = self.memory.distance_m
        if np.isnan(distance_m) or np.isnan(last):
            return True
        return abs(distance_m - last) <= REACH_SLACK_M + self.cfg.lost_range_rate_m * frames

    def _in_view(self, boxes: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
        """Boxes showing a person, not a sliver of one: clear of the image's left and right edges, or at
        least half as wide as a person at their distance (``features.PARTIAL_WIDTH``). A person half out of view shows too little (a sliver's color
        and height are not the person's) to be taken for the target by its looks alone."""
        width = self.camera.intrinsics.width
        clear = (boxes[:, 0] > EDGE_PX) & (boxes[:, 2] < width - EDGE_PX)
        expected = self.camera.intrinsics.fx * PERSON_WIDTH_M / np.where(distance_m > 0, distance_m, np.inf)
        return clear | (boxes[:, 2] - boxes[:, 0] >= PARTIAL_WIDTH * expected)

    def _clear_winner(self, s: np.ndarray, eligible: np.ndarray, k: int) -> bool:
        rivals = s[eligible & (np.arange(len(s)) != k)]
        return not len(rivals) or s[k] - rivals.max() >= self.cfg.update_margin

    # -- output --------------------------------------------------------------------------------------
    def _verdict(self, frame: Frame) -> Verdict:
        i = self._target_index
        n = len(frame.obs.track_ids)
        is_target = np.zeros(n, dtype=bool)
        if i is not None:
            is_target[i] = True
        return Verdict(
            state=self.state.name,
            target_track_id=int(frame.obs.track_ids[i]) if i is not None else None,
            target_index=i,
            confidence=float(frame.scores[i]) if i is not None else 0.0,
            track_ids=frame.obs.track_ids,
            features=frame.features,
            scores=frame.scores,
            distance_m=frame.meas.distance_m,
            height_m=frame.meas.height_m,
            angle_h_deg=frame.meas.angle_h_deg,
            is_target=is_target,
            frames_lost=self.memory.frames_lost,
        )

    @staticmethod
    def _track_at(obs: Observation, pixel: tuple[float, float]) -> int:
        u, v = pixel
        b = obs.boxes
        inside = (b[:, 0] <= u) & (u <= b[:, 2]) & (b[:, 1] <= v) & (v <= b[:, 3])
        if not inside.any():
            raise SelectionError(f"no person's box contains pixel ({u}, {v})")
        area = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        return int(obs.track_ids[np.flatnonzero(inside)[np.argmin(area[inside])]])
