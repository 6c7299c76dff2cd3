"""The identity mode's decisions, as functions of a frame and the target's memory (DESIGN §3b).

1. **Continuity**: while the target's track is followed (detected, and not refuted by its looks), it is the
   target; when the tracker brings that track back after a loss, where the target could be, it is again.
   Its looks can refute it (the tracker gave it to someone else): then the people it met a moment ago — one
   of whom may carry the target's track now — are no longer proven somebody else.
2. **Reachability**: after a loss, only people physically reachable from the target's last floor position
   and velocity in the time elapsed (:mod:`.reach`) are candidates; people tracked as someone else while the
   target was in view (its companions) never are, nor anyone standing where a companion in view stands (two
   people cannot stand in one place).
3. **Re-identification by appearance**: among the candidates, the one whose windowed appearance score
   (:mod:`.evidence`) beats every other candidate's by ``margin``, over at least ``window_s`` (longer among
   several look-alikes: :meth:`IdentityRules.evidence_span_s`), and is not
   refuted by its looks (the same bar as refuting the followed track); otherwise nobody — the robot searches
   rather than guessing.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from common.config.identifier import IdentifierSection
from workstation_side.identifier.frame import Frame
from workstation_side.identifier.identity.evidence import Evidence
from workstation_side.identifier.identity.reach import reachable
from workstation_side.identifier.memory import TargetMemory, Whereabouts


class IdentityRules:
    """Continuity, reachability and re-identification by appearance over (frame, memory)."""

    def __init__(self, cfg: IdentifierSection, evidence: Evidence,
                 usual_score: Callable[[TargetMemory, float], float]) -> None:
        self.cfg, self.icfg, self.evidence, self.usual_score = cfg, cfg.identity, evidence, usual_score

    # -- how target-like is target-like: the model's own view of the target ------------------------
    def unlike(self, memory: TargetMemory, now_s: float) -> float:
        """A score below this is unlike the target: ``reject_score``, or less where the model gives the target's
        own looks (before the last window: not what a track just handed over looks like) less than that plus the
        margin — a model that cannot tell the target from the people around it refutes nobody, nor one that has
        not yet seen what the target usually looks like (−inf)."""
        usual = self.usual_score(memory, now_s - self.icfg.window_s)
        return -np.inf if not np.isfinite(usual) else min(self.icfg.reject_score, usual - self.icfg.margin)

    def as_usual(self, memory: TargetMemory, now_s: float) -> float:
        """A score of at least this looks like the target as usual: ``accept_score``, or less where the model gives
        the target's own looks (before the last window) less than that plus the margin; −inf while it has not
        seen what the target usually looks like. The followed track is learnt from only then: a track handed to
        someone else teaches nothing of them, even before its looks refute it."""
        usual = self.usual_score(memory, now_s - self.icfg.window_s)
        return -np.inf if not np.isfinite(usual) else min(self.icfg.accept_score, usual - self.icfg.margin)

    def acceptable(self, memory: TargetMemory, now_s: float) -> float:
        """A candidate's windowed score must reach this: whatever its looks do not refute (the bar of :meth:`unlike`;
        ``reject_score`` while the model has not yet seen what the target usually looks like). Reachability has
        already ruled out who cannot be the target and the margin who is not clearly it; the same cloth under the
        corridor's light scores 0.2–0.5 where it scored 0.8 in the lab, and a higher bar left the robot alone with
        the target and naming nobody."""
        bar = self.unlike(memory, now_s)
        return self.icfg.reject_score if not np.isfinite(bar) else bar

    def followed(self, frame: Frame, memory: TargetMemory) -> int | None:
        """Row of the target's own track when it is detected in this frame and still the target's (None else)."""
        i = frame.index_of(memory.track_id)
        if i is None or not frame.visible[i] or memory.handed_over == memory.track_id:
            return None
        return i

    def refuted(self, frame: Frame, memory: TargetMemory, i: int) -> bool:
        """The followed track's windowed looks, seen clearly for a whole window, are unlike the target's: the
        tracker gave its track to someone else (who stepped into its place while it was hidden)."""
        score, enough = self.evidence.of(frame.obs.track_ids[i:i + 1], frame.time_s, self.icfg.min_evidence_frames)
        return bool(enough[0] and score[0] < self.icfg.reject_score and score[0] < self.unlike(memory, frame.time_s))

    def disown(self, frame: Frame, memory: TargetMemory, i: int) -> None:
        """Track ``i`` is someone else from now on: its id is not the target's, its evidence starts over."""
        memory.handed_over = int(frame.obs.track_ids[i])
        self.evidence.restart(int(frame.obs.track_ids[i]))

    def reachable(self, frame: Frame, memory: TargetMemory) -> np.ndarray:
        """(N,) the target could be there by now."""
        return reachable(memory.where, frame.time_s, frame.floor_xy, frame.floor_cov, self.icfg)

    def others(self, frame: Frame, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(N,) people in the frame who cannot be person ``i`` (the target): somewhere else on the floor; and (N,)
        those near enough that a tracker could swap them with it (within reach of its place within ``meet_s``)."""
        here = Whereabouts(frame.time_s, frame.floor_xy[i], np.zeros(2), frame.floor_cov[i])
        apart = ~reachable(here, frame.time_s, frame.floor_xy, frame.floor_cov, self.icfg)
        near = reachable(here, frame.time_s + self.icfg.meet_s, frame.floor_xy, frame.floor_cov, self.icfg)
        apart[i] = near[i] = False
        return apart, near & frame.visible

    def known_others(self, frame: Frame, memory: TargetMemory) -> np.ndarray:
        """(N,) people known to be somebody else: the target's companions, and whoever stands where a companion in
        view stands (two people cannot stand in one place: the same person at ``dt = 0``, :func:`.reach.reachable`).
        A tracker that gives a coasting track — the target's own — to a companion's second box, or a new id
        to a companion stepping out from behind someone, hands over no one but that companion (TUD-Stadtmitte:
        the target's track came back on a companion's box, the companion's own track beside it, and was
        followed for a second). They are known others in this frame only: made companions for good, the
        target's own new track passing beside a companion was never a candidate again (corridor_blue seed 2 in
        this mode: following person 2)."""
        ids = frame.obs.track_ids
        companion = np.isin(ids, np.fromiter(memory.companions, dtype=np.int64, count=len(memory.companions)))
        beside = np.zeros(len(ids), dtype=bool)
        b = frame.obs.boxes
        axis, width = (b[:, 0] + b[:, 2]) / 2.0, b[:, 2] - b[:, 0]
        for c in np.flatnonzero(companion & frame.visible & np.isfinite(frame.floor_xy).all(axis=1)):
            here = Whereabouts(frame.time_s, frame.floor_xy[c], np.zeros(2), frame.floor_cov[c])
            # one body: on the floor within the noise, and in the view their axes closer than half a body's width
            # (people side by side stand a body apart; a range from a far foot point is metres uncertain)
            one_body = np.abs(axis - axis[c]) < 0.5 * np.minimum(width, width[c])
            beside |= one_body & reachable(here, frame.time_s, frame.floor_xy, frame.floor_cov, self.icfg)
        beside &= frame.visible & np.isfinite(frame.floor_xy).all(axis=1) & ~companion
        return companion | beside

    def refute(self, frame: Frame, memory: TargetMemory, i: int) -> None:
        """The followed track ``i`` is refuted by its looks: the tracker gave it to someone else, most likely
        where the target met someone — so the companions it met in the last ``usual_s`` may carry the target's
        track now: they are no longer proven somebody else."""
        self.disown(frame, memory, i)
        since = frame.time_s - self.icfg.usual_s
        for tid in [t for t, met_s in memory.met.items() if met_s >= since]:
            memory.companions.discard(tid)

    def evidence_span_s(self, candidates: int) -> float:
        """How long a candidate must be seen clearly (and its score averaged) to be named among ``candidates``
        look-alikes (reachable people whose looks do not refute them): ``window_s`` for one, growing as log2 of
        their number — picking one of n hypotheses asks for evidence in proportion to log n (a sequential
        test), and the best of many alike people's noisy scores beats the rest by the margin for a moment by
        chance far more often than one person's beats nobody. People whose looks refute them are not
        hypotheses. One reachable person who looks right is named soon; among look-alikes it waits."""
        return self.icfg.window_s * (1.0 + math.log2(max(candidates, 1)))

    def find(self, frame: Frame, memory: TargetMemory) -> int | None:
        """While lost: the target's own track back where it could be (continuity), else the candidate the
        appearance evidence names with a margin (re-identification); None when nobody is clearly it."""
        reach = self.reachable(frame, memory)
        ids = frame.obs.track_ids
        companion = self.known_others(frame, memory)
        own = self.followed(frame, memory)
        if own is not None and reach[own] and not companion[own]:
            return own
        if own is not None:
            # its track, but where the target cannot be, or where someone known to be somebody else stands:
            # the tracker gave it away
            self.disown(frame, memory, own)
        candidate = frame.visible & reach & ~companion
        bar = self.acceptable(memory, frame.time_s)
        score, _ = self.evidence.of(ids, frame.time_s, self.icfg.min_evidence_frames)
        alike = int((candidate & (score >= bar)).sum())  # the hypotheses left: reachable, not refuted by their looks
        score, enough = self.evidence.of(ids, frame.time_s, self.icfg.min_evidence_frames, self.evidence_span_s(alike))
        ranked = np.where(candidate & np.isfinite(score), score, -np.inf)
        if not len(ranked) or not np.isfinite(ranked.max()):
            return None
        k = int(np.argmax(ranked))
        rivals = np.delete(ranked, k)
        margin = ranked[k] - (rivals.max() if len(rivals) and np.isfinite(rivals.max()) else -np.inf)
        others = np.where(frame.visible & ~candidate & np.isfinite(score), score, -np.inf)
        if not (frame.clear[k] and enough[k] and margin >= self.icfg.margin and ranked[k] >= others.max()):
            return None
        return k if ranked[k] >= bar else None
