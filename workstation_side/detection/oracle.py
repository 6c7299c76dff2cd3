"""The oracle detector: detector-like boxes from the simulator's truth.

A COCO detector does not see rendered figures, so in the simulator perception takes its
boxes from ``sim/truth`` instead — with the faults of a real detector, seeded so a run is
repeatable: edge jitter proportional to the box size, misses that grow with occlusion, with
distance beyond ``distance_ref_m`` and nearer than ``near_ref_m`` (a person filling the view, cut
below the waist, is harder for a detector trained on whole people), people cut by the image's left or right side found as often as the real detector finds
them with that share of their width in view (a logistic calibrated on SSDLite by bench/truncation.py:
none below a fifth, half at about half, nearly all above 0.8), boxes cut at the top (or most of the
person out of view below) missed more often, and occasional false positives. ``truth_ids`` says which person each box came from (-1 for a false
positive), for evaluation only.

The noise of frame n depends only on (seed, n), not on which frames came before, so a
frame dropped in real-time mode does not change the others.
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np

from common import messages as m
from common.config.sim import OracleSection
from workstation_side.detection.types import Detections


def width_share(p: Any, width: int) -> float:
    """Share of a SimPerson's width inside the image's left and right sides (1 when not cut there, or when the
    truth has no unclipped box)."""
    full = p.full_u_max - p.full_u_min
    if full <= 0:
        return 1.0
    return float(np.clip((min(p.full_u_max, width) - max(p.full_u_min, 0.0)) / full, 0.0, 1.0))


def side_cut_recall(share: float, cfg: OracleSection) -> float:
    """How often a detector finds a person with ``share`` of their width in the image, relative to in full view."""
    if cfg.side_cut_share_50 <= 0.0 or share >= 1.0:
        return 1.0
    if cfg.side_cut_spread <= 0.0:
        return 1.0 if share >= cfg.side_cut_share_50 else 0.0
    return float(1.0 / (1.0 + np.exp(-(share - cfg.side_cut_share_50) / cfg.side_cut_spread)))


class OracleDetector:
    """Turns one heeler_msgs/SimTruth into :class:`Detections`."""

    def __init__(self, cfg: OracleSection, *, width: int = 640, height: int = 480, seed: int = 0) -> None:
        self.cfg, self.width, self.height, self.seed = cfg, width, height, seed

    def detect(self, truth: Any) -> Detections:
        """Boxes of the people the truth shows, with realistic, seeded noise."""
        c = self.cfg
        rng = np.random.default_rng([int(truth.seed), int(truth.frame), self.seed, 0x0AC1E])
        boxes, scores, ids = [], [], []
        for p in truth.people:
            box = np.array([p.u_min, p.v_min, p.u_max, p.v_max], dtype=np.float64)
            h = box[3] - box[1]
            unoccluded = p.visibility / p.in_image if p.in_image > 0 else 0.0  # occlusion, not the image border
            if (unoccluded < c.min_visibility or h < c.min_box_height_px or p.distance_m > c.max_distance_m
                    or box[2] <= box[0]):
                rng.random(6)  # keep the stream of draws per person aligned
                continue
            # Cut at the top, or less than half of them in the image below. A box cut only at the bottom
            # is how a person 1–3 m ahead of a camera 1.47 m up always looks (the feet leave the view below
            # ~3.2 m) and a COCO detector sees them; counting it as truncated missed a followed target 1 frame in 6.
            # A cut at the left or right side costs what it costs the real detector (side_cut_recall).
            truncated = box[1] <= c.border_px or (box[3] >= self.height - c.border_px and p.in_image < 0.5)
            far = max(0.0, p.distance_m - c.distance_ref_m)
            near = max(0.0, c.near_ref_m - p.distance_m)
            p_miss = c.miss_rate + c.miss_occlusion * (1.0 - unoccluded) ** 2 + c.miss_per_m * far \
                + c.miss_near_per_m * near + c.border_miss * truncated
            draws = rng.random(6)
            if draws[0] >= (1.0 - p_miss) * side_cut_recall(width_share(p, self.width), c):
                continue
            jitter = rng.normal(0.0, c.jitter * h, 4)
            b = np.clip(box + jitter, [0, 0, 0, 0], [self.width, self.height, self.width, self.height])
            if b[2] - b[0] < 2 or b[3] - b[1] < 2:
                continue
            score = 0.55 + 0.4 * unoccluded - 0.03 * far + c.score_noise * (draws[1] - 0.5) * 3.46
            boxes.append(b)
            scores.append(float(np.clip(score, 0.05, 0.999)))
            ids.append(int(p.id))
        for _ in range(rng.poisson(c.false_positive_rate)):
            bh = rng.uniform(60.0, 0.7 * self.height)
            bw = bh * rng.uniform(0.3, 0.5)
            u0, v0 = rng.uniform(0, self.width - bw), rng.uniform(0, self.height - bh)
            boxes.append(np.array([u0, v0, u0 + bw, v0 + bh]))
            scores.append(float(rng.uniform(0.3, 0.6)))
            ids.append(-1)
        if not boxes:
            return Detections(np.zeros((0, 4)), np.zeros(0), np.zeros(0, dtype=np.int64))
        return Detections(np.array(boxes), np.array(scores), np.array(ids, dtype=np.int64))


class TruthMatcher:
    """Keeps recent SimTruth messages and finds the one of a camera frame by stamp.

    In lockstep the stamps are equal; from ``heeler robot`` the truth is stamped at render
    time and the images a moment later, so the nearest truth within ``tolerance_s`` wins.
    """

    def __init__(self, *, tolerance_s: float = 0.015, keep: int = 16) -> None:
        self._tol = int(tolerance_s * 1e9)
        self._recent: collections.deque[tuple[int, Any]] = collections.deque(maxlen=keep)

    def add(self, truth: Any) -> None:
        self._recent.append((m.stamp_ns(truth.header.stamp), truth))

    def match(self, stamp_ns: int) -> Any | None:
        best = min(self._recent, key=lambda st: abs(st[0] - stamp_ns), default=None)
        if best is None or abs(best[0] - stamp_ns) > self._tol:
            return None
        return best[1]
