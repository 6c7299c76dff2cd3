"""How different two people look: the one distance the tracker and the identifier share.

Per region (head/hair, torso, legs) the Bhattacharyya distance between the colour histograms,
``sqrt(1 − Σ sqrt(p·q))`` in [0, 1]; plus the height difference over ``height_scale_m`` (capped at 1).
The distance is their weighted power mean (``appearance.power``: 2, the root mean square, lets one region
that differs wholly — another shirt — count for more than an average would) over what both descriptors have (a region seen in both, heights known
in both), so a person whose legs are hidden is compared on head, torso and height; NaN when they have
nothing in common.
"""

from __future__ import annotations

import numpy as np

from common.config.appearance import AppearanceSection
from workstation_side.appearance.descriptor import Descriptor, Descriptors


class AppearanceDistance:
    """Distances between descriptors with the configured weights."""

    def __init__(self, cfg: AppearanceSection) -> None:
        self.weights = np.asarray(cfg.weights, dtype=np.float64)
        self.height_weight = float(cfg.height_weight)
        self.height_scale_m = float(cfg.height_scale_m)
        self.power = float(cfg.power)

    def matrix(self, a: Descriptors, b: Descriptors) -> np.ndarray:
        """(len(a), len(b)) distances in [0, 1]; NaN where a pair has nothing in common."""
        if len(a) == 0 or len(b) == 0:
            return np.zeros((len(a), len(b)))
        coef = np.einsum("apk,bpk->abp", np.sqrt(a.hist), np.sqrt(b.hist))
        region = np.sqrt(np.clip(1.0 - coef, 0.0, 1.0))                    # (A, B, P)
        both = a.valid[:, None, :] & b.valid[None, :, :]
        w = np.where(both, self.weights, 0.0)
        p = self.power
        total = (w * region ** p).sum(axis=2)
        weight = w.sum(axis=2)
        dh = np.abs(a.height_m[:, None] - b.height_m[None, :])
        known = np.isfinite(dh)
        total += np.where(known, self.height_weight * np.minimum(np.nan_to_num(dh) / self.height_scale_m, 1.0) ** p, 0.0)
        weight += np.where(known, self.height_weight, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(weight > 0, (total / np.where(weight > 0, weight, 1.0)) ** (1.0 / p), np.nan)

    def __call__(self, a: Descriptor, b: Descriptor) -> float:
        """The distance of two single descriptors."""
        return float(self.matrix(Descriptors.stack([a]), Descriptors.stack([b]))[0, 0])
