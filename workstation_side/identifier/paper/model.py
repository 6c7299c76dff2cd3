"""The paper's mode: the four features against the target's (predicted) last state, OzaBoost's score, and what
is learnt from a confirmed frame (paper §3, §4.1)."""

from __future__ import annotations

import math

import numpy as np

from common.camera import CameraModel
from common.config.identifier import IdentifierSection
from common.errors import SelectionError
from workstation_side.identifier.boosting.ozaboost import OzaBoost
from workstation_side.identifier.color import HsvColorModel
from workstation_side.identifier.paper.evidence import TrackEvidence
from workstation_side.identifier.features import COLOR, HEIGHT, N_FEATURES, measure, paper_look
from workstation_side.identifier.frame import Frame, Observation
from workstation_side.identifier.memory import TargetMemory
from workstation_side.identifier.paper.rules import PaperRules
from workstation_side.identifier.states import Lost, State
from workstation_side.identifier.timing import FrameClock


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


def pretrained(n_features: int, thresholds, cfg: IdentifierSection, derive=None, increasing: bool = False) -> OzaBoost:
    """OzaBoost over stumps, trained on the paper's random initial samples (seeded) of the first ``n_features``
    thresholds; ``derive`` (X → X with more columns) adds features computed from those."""
    rng = np.random.default_rng(cfg.seed)
    X, Y = initial_samples(np.asarray(thresholds)[:n_features], cfg.init_positives, cfg.init_negatives, rng)
    if derive is not None:
        X = derive(X)
    classifier = OzaBoost(X.shape[1], 2, n_models=cfg.learners, seed=cfg.seed, increasing=increasing)
    for x, y in zip(X, Y):
        classifier.learn_one(x, int(y))
    return classifier


def _nanmax(values: list[float]) -> float:
    """``ndarray.max()`` of Python floats: NaN if any is NaN."""
    return math.nan if any(v != v for v in values) else max(values)


class PaperMode:
    """Scores people on color, height, location and IoU; its rules keep, correct and re-identify the target."""

    name = "paper"

    def __init__(self, cfg: IdentifierSection, camera: CameraModel) -> None:
        self.cfg, self.camera = cfg, camera
        self.n_used = 2 if cfg.two_features else N_FEATURES
        self.evidence = TrackEvidence(cfg.window_frames)
        self.rules = PaperRules(cfg, camera, self.evidence)
        self.reset()

    def reset(self) -> None:
        self.classifier = pretrained(self.n_used, self.cfg.init_thresholds, self.cfg)
        self.color = HsvColorModel.from_config(self.cfg)
        self.evidence.clear()

    def tracking(self) -> State:
        from workstation_side.identifier.paper.states import Tracking
        return Tracking()

    def lost(self) -> State:
        return Lost()

    def begin(self, obs: Observation, i: int, memory: TargetMemory) -> None:
        """The operator picked person ``i``: learn the shirt's color and where the target is."""
        m = measure(self.camera, obs.boxes, obs.depth, depth_stride=self.cfg.depth_stride)
        if not self.color.learn(obs.color, obs.boxes[i]):
            raise SelectionError(f"track {int(obs.track_ids[i])}'s box {obs.boxes[i].tolist()} is too small to "
                                 "learn a color from")
        memory.observe(int(obs.track_ids[i]), obs.boxes[i], float(m.angle_h_deg[i]), continuous=False)
        memory.confirm_height(float(m.height_m[i]))

    def assess(self, obs: Observation, frame_no: int, time_s: float, memory: TargetMemory,
               clock: FrameClock) -> Frame:
        """Measurements, the four features against the target's (predicted) state, and scores."""
        cfg = self.cfg
        use_location = memory.lost_span <= cfg.lost_location_frames
        ref = memory.reference(use_location=use_location, slack_per_frame_deg=cfg.lost_angle_rate_deg,
                               max_slack_deg=cfg.angle_bound_deg, iou_frames=cfg.window_frames,
                               frame_scale=clock.scale)
        look, f1, bins, feats = paper_look(self.camera, obs, cfg, self.color, ref, use_location=use_location)
        X = np.ascontiguousarray(feats[:, :self.n_used])
        scores = self.classifier.predict_proba_many(X)[:, 1] if len(X) else np.zeros(0)
        frame = Frame(frame_no, time_s, obs, look.meas, feats, X, scores, look.overlap, look.visible,
                      (bins, ~np.isnan(f1)))
        self.evidence.update(frame_no, obs.track_ids, scores, feats[:, COLOR], feats[:, HEIGHT],
                             look.overlap <= cfg.overlap_ambiguous, cfg.accept_score)
        return frame

    def confirm(self, frame: Frame, i: int, memory: TargetMemory, *, trusted: bool) -> None:
        """Person i is the target: remember its state and learn from the frame unless it is ambiguous."""
        cfg = self.cfg
        tid = int(frame.obs.track_ids[i])
        memory.observe(tid, frame.obs.boxes[i], float(frame.meas.angle_h_deg[i]),
                       continuous=tid == memory.track_id, distance_m=float(frame.meas.distance_m[i]))
        other_shirt = self.rules.in_another_shirt(frame, i)
        if not other_shirt:  # beside someone in another shirt under the target's id proves nothing about anyone
            memory.companions.update(t for t in frame.obs.track_ids.tolist() if t != tid)
        if frame.overlap[i] > cfg.overlap_ambiguous:
            return
        if not trusted:
            scores = frame.scores.tolist()
            mine = scores.pop(i)
            if mine < cfg.accept_score or (scores and mine - _nanmax(scores) < cfg.update_margin):
                return
        Y = np.zeros(len(frame.X), dtype=int)
        Y[i] = 1
        self.classifier.learn_many(frame.X, Y)
        bins, color_ok = frame.colors
        if color_ok[i] and not other_shirt:  # never learn another shirt
            self.color.learn_bins(bins[i])
        memory.confirm_height(float(frame.meas.height_m[i]))

    def switch_to(self, frame: Frame, i: int, memory: TargetMemory) -> None:
        """The target is now person i (re-identified, taken over or corrected)."""
        memory.companions.discard(int(frame.obs.track_ids[i]))
        memory.observe(int(frame.obs.track_ids[i]), frame.obs.boxes[i], float(frame.meas.angle_h_deg[i]),
                       continuous=False)
        self.confirm(frame, i, memory, trusted=False)

    def whereabouts(self, frame: Frame, i: int | None, memory: TargetMemory) -> dict:
        """The paper mode does not place people on the floor."""
        return {}
