"""How good detections and tracks are against ground truth: precision/recall, ID switches, IDF1.

Test and bench support (not part of the product): the MOT metrics the tracker's tests and benches use.

Frames are dicts ``frame number → (ids (N,), boxes (N, 4))``. A box matches a truth box at
IoU ≥ ``iou`` (0.5, as MOTChallenge). ID switches follow CLEAR MOT (Bernardin & Stiefelhagen
2008, as py-motmetrics counts them): a truth keeps last frame's partner while they still
match, the rest are assigned optimally, and a truth whose new partner differs from its last
one is a switch. IDF1 follows Ristani et al. 2016: one global optimal truth ↔ track pairing,
IDF1 = 2·IDTP / (truth boxes + track boxes).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
from scipy.optimize import linear_sum_assignment

from workstation_side.detection.boxes import iou_matrix
from workstation_side.detection.types import Detections
from workstation_side.tracking.context import FrameContext

Frames = Mapping[int, tuple[np.ndarray, np.ndarray]]


def read_mot(path: str | Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """A MOTChallenge text file (``frame,id,left,top,width,height,...``; 1-based pixels) as Frames."""
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    frames: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for f in np.unique(rows[:, 0]).astype(int):
        r = rows[rows[:, 0] == f]
        left, top = r[:, 2] - 1.0, r[:, 3] - 1.0
        boxes = np.stack([left, top, left + r[:, 4], top + r[:, 5]], axis=1)
        frames[int(f)] = (r[:, 1].astype(int), boxes)
    return frames


@dataclass(frozen=True)
class DetectionScore:
    true_positives: int
    false_positives: int
    false_negatives: int

    @property
    def precision(self) -> float:
        found = self.true_positives + self.false_positives
        return self.true_positives / found if found else 1.0

    @property
    def recall(self) -> float:
        real = self.true_positives + self.false_negatives
        return self.true_positives / real if real else 1.0


def assign_most(cost: np.ndarray) -> np.ndarray:
    """Pairs (K, 2) of a matching with as many finite-cost pairs as possible, then the least total cost.

    The CLEAR-MOT rule (and py-motmetrics'): infinite entries get a cost larger than any
    allowed total, so the optimum first avoids them, then minimises.
    """
    if cost.size == 0:
        return np.zeros((0, 2), dtype=np.intp)
    allowed = np.isfinite(cost)
    big = (np.abs(cost[allowed]).sum() + 1.0) * 2.0
    r, c = linear_sum_assignment(np.where(allowed, cost, big))
    ok = allowed[r, c]
    return np.stack([r[ok], c[ok]], axis=1)


def _matches(truth_boxes: np.ndarray, boxes: np.ndarray, iou: float) -> np.ndarray:
    """Pairs (K, 2) of a one-to-one matching at IoU ≥ ``iou`` with the largest total IoU."""
    overlap = iou_matrix(truth_boxes, boxes)
    return assign_most(np.where(overlap >= iou, 1.0 - overlap, np.inf))


def detection_score(truth: Frames, found: Mapping[int, np.ndarray], *, iou: float = 0.5) -> DetectionScore:
    """Precision and recall of per-frame boxes ``found[frame]`` (N, 4) against ``truth``."""
    tp = fp = fn = 0
    for f in sorted(set(truth) | set(found)):
        t = truth.get(f, (np.zeros(0), np.zeros((0, 4))))[1]
        b = found.get(f, np.zeros((0, 4)))
        k = len(_matches(t, b, iou))
        tp, fp, fn = tp + k, fp + len(b) - k, fn + len(t) - k
    return DetectionScore(tp, fp, fn)


@dataclass(frozen=True)
class TrackingScore:
    id_switches: int
    idf1: float
    idp: float
    idr: float
    mota: float
    truth_boxes: int
    track_boxes: int
    matches: int


def tracking_score(truth: Frames, tracks: Frames, *, iou: float = 0.5) -> TrackingScore:
    """CLEAR-MOT ID switches and MOTA, and IDF1/IDP/IDR of ``tracks`` against ``truth``."""
    last_partner: dict[int, int] = {}
    switches = matches = false_pos = misses = 0
    pair_frames: dict[tuple[int, int], int] = {}
    frames = sorted(set(truth) | set(tracks))
    empty = (np.zeros(0, dtype=int), np.zeros((0, 4)))
    for f in frames:
        t_ids, t_boxes = truth.get(f, empty)
        h_ids, h_boxes = tracks.get(f, empty)
        overlap = iou_matrix(t_boxes, h_boxes)
        ok = overlap >= iou
        for i, j in zip(*np.nonzero(ok)):
            key = (int(t_ids[i]), int(h_ids[j]))
            pair_frames[key] = pair_frames.get(key, 0) + 1
        pairs = _clear_mot_pairs(t_ids, h_ids, overlap, ok, last_partner)
        for i, j in pairs:
            o, h = int(t_ids[i]), int(h_ids[j])
            switches += o in last_partner and last_partner[o] != h
            last_partner[o] = h
        matches += len(pairs)
        false_pos += len(h_ids) - len(pairs)
        misses += len(t_ids) - len(pairs)
    n_truth = sum(len(truth[f][0]) for f in truth)
    n_track = sum(len(tracks[f][0]) for f in tracks)
    idtp = _idtp(pair_frames)
    return TrackingScore(
        id_switches=switches,
        idf1=2.0 * idtp / (n_truth + n_track) if n_truth + n_track else 1.0,
        idp=idtp / n_track if n_track else 1.0,
        idr=idtp / n_truth if n_truth else 1.0,
        mota=1.0 - (misses + false_pos + switches) / n_truth if n_truth else 1.0,
        truth_boxes=n_truth, track_boxes=n_track, matches=matches)


def _clear_mot_pairs(t_ids: np.ndarray, h_ids: np.ndarray, overlap: np.ndarray, ok: np.ndarray,
                     last_partner: dict[int, int]) -> list[tuple[int, int]]:
    """One frame's CLEAR-MOT correspondences: kept partners first, then an optimal assignment."""
    col_of = {int(h): j for j, h in enumerate(h_ids)}
    pairs: list[tuple[int, int]] = []
    for i, o in enumerate(t_ids):
        j = col_of.get(last_partner.get(int(o)))
        if j is not None and ok[i, j]:
            pairs.append((i, j))
            del col_of[int(h_ids[j])]                        # a track keeps at most one truth
    free_t = np.setdiff1d(np.arange(len(t_ids)), [p[0] for p in pairs])
    free_h = np.setdiff1d(np.arange(len(h_ids)), [p[1] for p in pairs])
    sub = np.ix_(free_t, free_h)
    cost = np.where(ok[sub], 1.0 - overlap[sub], np.inf)
    for r, c in assign_most(cost):
        pairs.append((int(free_t[r]), int(free_h[c])))
    return pairs


def _idtp(pair_frames: dict[tuple[int, int], int]) -> int:
    """Identity true positives: the largest total of co-matched frames over one-to-one truth↔track pairs."""
    if not pair_frames:
        return 0
    truths = sorted({o for o, _ in pair_frames})
    hyps = sorted({h for _, h in pair_frames})
    counts = np.zeros((len(truths), len(hyps)))
    for (o, h), n in pair_frames.items():
        counts[truths.index(o), hyps.index(h)] = n
    r, c = linear_sum_assignment(counts, maximize=True)
    return int(counts[r, c].sum())


def degrade(truth: Frames, *, drop: float, jitter: float, seed: int) -> dict[int, Detections]:
    """Truth as a detector might see it: each box dropped with probability ``drop`` and its edges
    moved by Gaussian noise of ``jitter`` × the box's width (u) or height (v); score 1, truth ids kept."""
    rng = np.random.default_rng(seed)
    out = {}
    for f in sorted(truth):
        ids, boxes = truth[f]
        keep = rng.random(len(ids)) >= drop
        b = boxes[keep]
        size = np.stack([b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]] * 2, axis=1)
        out[f] = Detections(b + rng.normal(0.0, jitter, b.shape) * size, np.ones(len(b)), truth_ids=ids[keep])
    return out


def track_sequence(tracker: Any, detections: Mapping[int, Detections], frames: range, *,
                   context: Callable[[int], FrameContext | None] | None = None, coasting_frames: int = 0) -> Frames:
    """Run ``tracker`` over ``frames`` and keep, per frame, the confirmed tracks seen in it.

    ``context(frame)`` gives each frame's :class:`FrameContext` (stamp, images, pose) when the tracker
    wants one (the floor tracker). ``coasting_frames`` > 0 also keeps the predicted boxes of confirmed
    tracks unseen for at most that many frames (a hidden person the tracker still places)."""
    out = {}
    for f in frames:
        ctx = context(f) if context is not None else None
        tracks = [t for t in tracker.update(detections.get(f, Detections.empty()), ctx)
                  if t.confirmed and t.misses <= coasting_frames]
        out[f] = (np.array([t.track_id for t in tracks], dtype=int),
                  np.array([t.box for t in tracks], dtype=np.float64).reshape(-1, 4))
    return out
