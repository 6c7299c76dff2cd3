"""The paper mode's decisions, as functions of a frame and the target's memory (docs/identifier.md).

Each rule was added for an incident (named in its docstring); they are kept for ``identifier.mode = "paper"``,
the comparison with the paper. The default mode (:mod:`workstation_side.identifier.identity`) decides from
where a person can be and what they look like instead.
"""

from __future__ import annotations

import math

import numpy as np

from common.camera import CameraModel
from common.config.identifier import IdentifierSection
from workstation_side.identifier.paper.evidence import TrackEvidence
from workstation_side.identifier.features import COLOR, in_view
from workstation_side.identifier.frame import Frame
from workstation_side.identifier.memory import TargetMemory

REACH_SLACK_M = 0.3  # a returning track's distance may be off the target's last by this, whatever the time


class PaperRules:
    """The paper mode's decision rules over (frame, memory), with the configuration and per-track evidence."""

    def __init__(self, cfg: IdentifierSection, camera: CameraModel, evidence: TrackEvidence) -> None:
        self.cfg, self.camera, self.evidence = cfg, camera, evidence

    def correction_candidate(self, frame: Frame, memory: TargetMemory, i: int) -> int | None:
        """Another track whose windowed height match beats the followed one's (row ``i``) by ``switch_margin``."""
        cfg = self.cfg
        tracks = self.evidence.tracks
        ids = frame.obs.track_ids.tolist()
        mine = tracks.get(ids[i])
        need = cfg.reid_frames
        if mine is None or mine.height_n < need:
            return None
        best, best_h = None, mine.height + cfg.switch_margin
        no_color = mine.color != mine.color  # NaN
        for k, tid in enumerate(ids):
            rec = tracks.get(tid)
            if k == i or rec is None or rec.height_n < need or rec.last_seen != frame.frame_no:
                continue
            color_ok = no_color or rec.color != rec.color or rec.color >= mine.color - cfg.switch_margin
            if rec.height >= best_h and rec.height >= 1.0 - cfg.switch_margin and color_ok:
                best, best_h = k, rec.height
        return best

    def takeover_candidate(self, frame: Frame, memory: TargetMemory, i: int) -> int | None:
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
        if tid in memory.companions or rec is None or rec.streak < cfg.reid_frames:
            return None
        return k if self._looks_like_target(tid) else None

    def _looks_like_target(self, track_id: int) -> bool:
        """No windowed evidence against the track's height (a look-alike of another height is refused)."""
        rec = self.evidence.get(track_id)
        return rec is None or rec.height_n == 0 or rec.height >= 1.0 - self.cfg.switch_margin

    def find(self, frame: Frame, memory: TargetMemory) -> int | None:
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
        lost, span = memory.frames_lost, memory.lost_span
        other_shirt = self.another_shirt(frame)
        eligible = np.array([t not in memory.companions and self._looks_like_target(t) for t in ids], dtype=bool) \
            & in_view(self.camera, frame.obs.boxes, frame.meas.distance_m) & ~other_shirt
        own = frame.index_of(memory.track_id)
        if own is not None:
            d = float(frame.meas.distance_m[own])
            if not self.reachable(memory, d, span):
                # Its id, but too far from where the target was: the tracker gave it to someone else. Until its
                # depth agrees again it is a track like any other, its streak (the target's) starts again.
                self.handed_over(frame, memory, own)
            elif np.isfinite(d) and not other_shirt[own]:
                memory.handed_over = None  # where the target could be after all: a bad depth reading passed
        if memory.handed_over == memory.track_id:
            own = None
        if own is not None and s[own] >= cfg.accept_score and span <= cfg.window_frames:
            return own  # its own track, back at once: as if it had been followed on (no height evidence asked)
        best, best_s = None, cfg.accept_score
        for k in np.flatnonzero(eligible & (s >= cfg.accept_score)).tolist():
            tid = ids[k]
            if tid == memory.track_id and own is not None and self._clear_winner(s, eligible, k):
                return k
            rec = self.evidence.get(tid)
            if lost >= 2 and span <= cfg.lost_location_frames and rec.first_seen > frame.frame_no - lost \
                    and self._clear_winner(s, eligible, k):
                return k  # new since the target vanished (not a one-frame miss), clearly the best, where it could be
            if min(rec.streak, lost) >= cfg.reid_frames and s[k] >= best_s:
                best, best_s = k, s[k]
        return best

    def another_shirt(self, frame: Frame) -> np.ndarray:
        """People clear of other boxes whose color matches the target's less than ``color_veto``: not the
        target, whatever location and height say."""
        # NaN compares False without a warning: no np.errstate (a few µs per call) is needed.
        return (frame.features[:, COLOR] < self.cfg.color_veto) & (frame.overlap <= self.cfg.overlap_ambiguous)

    def in_another_shirt(self, frame: Frame, i: int) -> bool:
        """:meth:`another_shirt` of person ``i`` alone: two scalars compared, no array built."""
        return bool(frame.features[i, COLOR] < self.cfg.color_veto and frame.overlap[i] <= self.cfg.overlap_ambiguous)

    def newcomers_unproven(self, frame: Frame, memory: TargetMemory, frame_scale: float) -> None:
        """The followed track is lost: tracks born in the last ``window_frames`` (nominal) were seen beside a
        track that may already not have been the target's — a tracker swapping ids gives the target a new
        one just then — so being seen beside it proves nothing; they are not companions."""
        recent = frame.frame_no - self.cfg.window_frames / max(frame_scale, 1e-9)
        for tid in frame.obs.track_ids.tolist():
            rec = self.evidence.get(tid)
            if rec is not None and rec.first_seen >= recent:
                memory.companions.discard(tid)

    def handed_over(self, frame: Frame, memory: TargetMemory, i: int) -> None:
        """The target's track ``i`` is someone else now (the tracker gave its id away)."""
        memory.handed_over = memory.track_id
        self.evidence.get(int(frame.obs.track_ids[i])).streak = 0

    def reachable(self, memory: TargetMemory, distance_m: float, frames: float) -> bool:
        """Whether the target could be at ``distance_m`` now, ``frames`` nominal (30 fps) frames after it was
        last seen."""
        last = memory.distance_m
        if distance_m != distance_m or last != last:  # NaN
            return True
        return abs(distance_m - last) <= REACH_SLACK_M + self.cfg.lost_range_rate_m * frames

    def wears_another_color(self, frame: Frame, i: int, frame_scale: float, worn: float) -> float:
        """Nominal frames the followed track (row ``i``) has worn another color than the target's with no
        other box over it (whose shirt would be in its ROI), given ``worn`` until the frame before; the same
        ``worn`` when this frame is no evidence either way (no color, or someone else's shirt in the ROI)."""
        cfg = self.cfg
        f1 = float(frame.features[i, COLOR])
        if cfg.color_veto <= 0 or not math.isfinite(f1) or frame.overlap[i] > cfg.overlap_ambiguous:
            return worn
        return worn + frame_scale if f1 < cfg.color_veto else 0.0

    def _clear_winner(self, s: np.ndarray, eligible: np.ndarray, k: int) -> bool:
        rivals = s[eligible & (np.arange(len(s)) != k)]
        return not len(rivals) or s[k] - rivals.max() >= self.cfg.update_margin
