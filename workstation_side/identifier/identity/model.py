"""The identity mode: people on the floor, scored by their looks; what is learnt from a confirmed frame.

Per frame every person gets a floor position with its covariance (the floor tracker's, else measured here
with :class:`common.floor.FloorGeometry` and the robot's pose at the frame), appearance features against the
target's (:mod:`.appearance`) and OzaBoost's score on them; clear views feed each track's windowed evidence.
Learning is discriminative: on each frame the target is confirmed in and seen clearly, it is the positive and
everyone else seen clearly is a negative — the people seen alongside it are who it is not.
"""

from __future__ import annotations

import math

import numpy as np

from common.camera import CameraModel
from common.config.appearance import AppearanceSection
from common.config.identifier import IdentifierSection
from common.errors import SelectionError
from common.floor import FloorGeometry, Pose2D
from workstation_side.identifier.features import N_FEATURES, Measurements, in_view, look_at
from workstation_side.identifier.frame import Frame, Observation
from workstation_side.identifier.identity.appearance import HEIGHT, N_APPEARANCE, TORSO, Appearance, with_worst
from workstation_side.identifier.identity.evidence import Evidence
from workstation_side.identifier.identity.reach import seen
from workstation_side.identifier.identity.rules import IdentityRules
from workstation_side.identifier.memory import TargetMemory
from workstation_side.identifier.paper.model import pretrained
from workstation_side.identifier.states import Lost, State
from workstation_side.identifier.timing import FrameClock

PREDICT_S = 1.0  # a hidden target is reported moving on its last velocity for at most this long
class IdentityMode:
    """Continuity, reachability and re-identification by appearance (DESIGN §3b)."""

    name = "identity"

    def __init__(self, cfg: IdentifierSection, camera: CameraModel, *, appearance: AppearanceSection | None = None,
                 floor: FloorGeometry | None = None) -> None:
        self.cfg, self.camera = cfg, camera
        self.floor = floor if floor is not None else FloorGeometry(camera)
        # Four features: head, torso, legs, height, with the worst of them; two (the paper's comparison with
        # Koide et al.): torso colour and height.
        self.used = [TORSO, HEIGHT] if cfg.two_features else list(range(N_APPEARANCE))
        self.evidence = Evidence(cfg.identity.window_s, cfg.identity.height_span_s)
        self.rules = IdentityRules(cfg, self.evidence, self.usual_score)
        self.appearance = Appearance(cfg, appearance if appearance is not None else AppearanceSection())
        self.reset()

    def reset(self) -> None:
        thresholds = np.asarray(self.cfg.identity.init_thresholds)
        if self.cfg.two_features:
            self.classifier = pretrained(2, thresholds[[TORSO, HEIGHT]], self.cfg, increasing=True)
        else:
            self.classifier = pretrained(4, thresholds, self.cfg, derive=with_worst, increasing=True)
        self.appearance.reset()
        self.evidence.clear()
        self.rng = np.random.default_rng(self.cfg.seed)

    def tracking(self) -> State:
        from workstation_side.identifier.identity.states import Tracking
        return Tracking()

    def lost(self) -> State:
        return Lost()

    def usual_score(self, memory: TargetMemory, until_s: float) -> float:
        """The median score the model gives now to the target's own looks of ``usual_s`` before ``until_s``; NaN
        until it has seen the target clearly over that long (it does not know yet what the target usually looks
        like)."""
        icfg = self.cfg.identity
        looks = [x for t, x in memory.looks if until_s - icfg.usual_s <= t <= until_s]
        if not looks or until_s - memory.looks[0][0] < icfg.usual_s:
            return float("nan")
        return float(np.median(self.classifier.predict_proba_many(np.stack(looks))[:, 1]))

    # -- per frame ---------------------------------------------------------------------------------
    def assess(self, obs: Observation, frame_no: int, time_s: float, memory: TargetMemory,
               clock: FrameClock) -> Frame:
        """Floor positions, appearance features and scores of everyone; clear views feed the evidence."""
        look = look_at(self.camera, obs, self.cfg)
        height = self.evidence.height(time_s, obs.track_ids, look.meas.height_m)  # each track's, over a second
        if obs.height_m is not None:  # the floor tracker's, where it has one
            height = np.where(np.isfinite(obs.height_m), obs.height_m, height)
        looks = self.appearance.describe(obs.color, obs.boxes, look.meas.distance_m, height)
        features = self.appearance.features(looks, memory.height_m)
        X = np.ascontiguousarray(features[:, self.used])
        scores = self.classifier.predict_proba_many(X)[:, 1] if len(X) else np.zeros(0)
        scores = np.where(np.isfinite(X).any(axis=1), scores, np.nan)  # nothing seen of them: no evidence either way
        xy, cov = self._on_floor(obs, look.meas, height)
        clear = look.visible & (look.overlap <= self.cfg.overlap_ambiguous) \
            & in_view(self.camera, obs.boxes, look.meas.distance_m)
        shown = np.full((len(X), N_FEATURES), np.nan)  # the Verdict's: color = torso, height
        shown[:, 0], shown[:, 1] = features[:, TORSO], features[:, HEIGHT]
        self.evidence.update(time_s, obs.track_ids, scores, clear)
        return Frame(frame_no, time_s, obs, look.meas, shown, X, scores, look.overlap, look.visible, looks,
                     clear, xy, cov)

    def _on_floor(self, obs: Observation, meas: Measurements, heights_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Everyone's floor position and covariance in the odometry frame: the floor tracker's where it has one,
        else measured from the box and its depth (without depth, their height — else a nominal one — ranges it)."""
        if obs.floor_xy is not None and obs.floor_cov is not None:
            known = np.isfinite(obs.floor_xy).all(axis=1) & np.isfinite(obs.floor_cov).all(axis=(1, 2))
            if known.all():
                return obs.floor_xy, obs.floor_cov
        else:
            known = np.zeros(len(obs.boxes), dtype=bool)
        m = self.floor.measure(obs.boxes, meas.distance_m, heights_m)
        pose = Pose2D(*obs.pose) if obs.pose is not None else Pose2D()
        xy, cov = pose.to_world(m.xy, m.cov)
        if known.any():
            xy = np.where(known[:, None], obs.floor_xy, xy)
            cov = np.where(known[:, None, None], obs.floor_cov, cov)
        return xy, cov

    # -- what the target's frames teach -------------------------------------------------------------
    def begin(self, obs: Observation, i: int, memory: TargetMemory) -> None:
        """The operator picked person ``i``: learn their looks (when they are seen: half hidden behind someone,
        from their first clear view in training)."""
        b = obs.boxes[i]
        if min(b[2] - b[0], b[3] - b[1]) < self.cfg.min_box_px:
            raise SelectionError(f"track {int(obs.track_ids[i])}'s box {b.tolist()} is too small to learn their "
                                 "looks from")
        look = look_at(self.camera, obs, self.cfg)
        self.appearance.learn(self.appearance.describe(obs.color, obs.boxes, look.meas.distance_m,
                                                       look.meas.height_m), i)
        memory.observe(int(obs.track_ids[i]), obs.boxes[i], float(look.meas.angle_h_deg[i]), continuous=False)

    def confirm(self, frame: Frame, i: int, memory: TargetMemory, *, trusted: bool) -> None:
        """Person i is the target: where it is, who is somebody else, and — seen clearly — what it looks like
        against everyone else seen clearly. Only while it looks like the target as usual (``rules.as_usual``;
        always when ``trusted``, just after the selection) are the people beside it proven someone else, and is
        it learnt from: a track the tracker gave to someone else is followed until its looks refute it, and
        neither its looks nor its neighbours are the target's."""
        obs = frame.obs
        tid = int(obs.track_ids[i])
        memory.observe(tid, obs.boxes[i], float(frame.meas.angle_h_deg[i]), continuous=tid == memory.track_id,
                       distance_m=float(frame.meas.distance_m[i]))
        as_usual = trusted or not frame.scores[i] < self.rules.as_usual(memory, frame.time_s)
        if as_usual:
            apart, near = self.rules.others(frame, i)
            memory.companions.update(obs.track_ids[apart].tolist())  # somebody else
            memory.met.update((int(t), frame.time_s) for t in obs.track_ids[near])
            if len(memory.met) > 64:
                memory.met = {t: s for t, s in memory.met.items() if frame.time_s - s <= self.cfg.identity.usual_s}
        memory.companions.discard(tid)
        if not frame.clear[i]:
            return  # partly hidden: where it is and what it looks like are not its own
        memory.looks.append((frame.time_s, frame.X[i].copy()))  # what the target's track looks like, whatever it is
        while frame.time_s - memory.looks[0][0] > self.cfg.identity.usual_s + 2 * self.cfg.identity.window_s:
            memory.looks.popleft()
        if not as_usual:
            return  # not the target's usual looks (a track handed to someone else until refuted): nothing learnt
        velocity = obs.floor_velocity[i] if obs.floor_velocity is not None else None
        seen(memory.where, frame.time_s, frame.floor_xy[i], frame.floor_cov[i], velocity, self.cfg.identity)
        use = frame.clear
        Y = (np.arange(frame.n) == i).astype(int)
        self.classifier.learn_many(frame.X if use.all() else frame.X[use], Y[use])
        if not self.cfg.two_features:
            self.classifier.learn_one(self._look_alike(frame.X[i]), 0)
        self.appearance.learn(frame.colors, i)
        memory.confirm_height(self._height_of(frame, i))  # this frame's: the target's is their median

    @staticmethod
    def _height_of(frame: Frame, i: int) -> float:
        """Person i's height in this frame: measured from its depth, else its track's (the floor tracker's head top
        over its foot point, or the median of its recent measurements). Without depth (TUD-Stadtmitte) the
        target had no height at all, and a look-alike differing only in height was told apart by nothing."""
        h = float(frame.meas.height_m[i])
        return h if not math.isnan(h) else float(frame.colors.height_m[i])

    def _look_alike(self, x: np.ndarray) -> np.ndarray:
        """A look-alike of the target as seen now: alike in every part but one — head, torso, legs or height —
        which is below the prior's threshold (another hair colour, other trousers, 3 cm taller). The people seen
        beside the target teach who it is not among them; these teach the same of look-alikes not met yet, so
        a height that every passer-by shares does not stop counting."""
        thresholds = np.asarray(self.cfg.identity.init_thresholds)
        f = int(self.rng.integers(4))
        y = x[:4].copy()
        y[f] = self.rng.uniform(0.0, thresholds[f])
        return with_worst(y[None, :])[0]

    def switch_to(self, frame: Frame, i: int, memory: TargetMemory) -> None:
        """The target is now person i (its own track back, or re-identified)."""
        memory.observe(int(frame.obs.track_ids[i]), frame.obs.boxes[i], float(frame.meas.angle_h_deg[i]),
                       continuous=False)
        self.confirm(frame, i, memory, trusted=False)

    def whereabouts(self, frame: Frame, i: int | None, memory: TargetMemory) -> dict:
        """Where the target is on the floor for the Verdict: seen now, or predicted from its last sighting."""
        where = memory.where
        xy = frame.floor_xy[i] if i is not None else where.predicted(frame.time_s, PREDICT_S)
        lost = 0.0 if i is not None or not where.known else max(frame.time_s - where.seen_s, 0.0)
        return {"target_floor_xy": np.asarray(xy, dtype=np.float64).copy(), "seconds_lost": lost}
