"""What a person looks like, as the identity mode's classifier sees it: how well each body part's colours match
the target's (head/hair, torso, legs), how close their height is to the target's, and the worst of these.

Each part has an HSV colour model (:class:`~workstation_side.identifier.color.HsvColorModel`, gated on
saturation and value so black, white and grey clothes have colours too), learnt from the target at selection
and blended online from its confirmed clear views; a part's similarity is the share of its ROI in the target's
colours of that part. Same-shirt look-alikes differ in trousers, hair or height: those features separate them.
A part that is not in view (cut by the image's bottom, a box too small) is NaN, and its learners abstain.
The worst match is what tells a look-alike: the target matches in every part, a look-alike in the same shirt
fails in one (trousers, hair or height) — a vote over the parts alone lets three good matches outvote it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.config.identifier import IdentifierSection
from workstation_side.identifier.color import HsvColorModel
from workstation_side.identifier.features import closeness

HEAD, TORSO, LEGS, HEIGHT, WORST = range(5)
N_APPEARANCE = 5
HEAD_ROI = (0.3, 0.0, 0.7, 0.1)     # the top of the box: hair from behind, face from the front
LEGS_ROI = (0.3, 0.62, 0.7, 0.9)   # thighs to shins, clear of the feet and the floor between them
BOTTOM_CUT_PX = 2.0                 # a box this close to the image's bottom shows no legs


@dataclass(frozen=True)
class Looks:
    """One frame's appearance: features (N, 4) and each part's pixel bins (to learn the target's colours)."""

    X: np.ndarray
    bins: tuple[np.ndarray, np.ndarray, np.ndarray]
    ok: np.ndarray  # (N, 3) the part was in view


def with_worst(X: np.ndarray) -> np.ndarray:
    """The part and height similarities (N, 4) with the worst known one appended (N, 5); NaN if none is known."""
    known = np.isfinite(X)
    worst = np.where(known, X, np.inf).min(axis=1)
    return np.concatenate([X, np.where(known.any(axis=1), worst, np.nan)[:, None]], axis=1)


class PartColors:
    """The target's colours of head, torso and legs, and every person's similarity to them."""

    def __init__(self, cfg: IdentifierSection) -> None:
        self.cfg = cfg
        self.parts = [HsvColorModel.from_config(cfg) for _ in range(3)]
        self.parts[HEAD].roi, self.parts[LEGS].roi = HEAD_ROI, LEGS_ROI

    @property
    def learnt(self) -> bool:
        return self.parts[TORSO].learnt

    def look(self, image: np.ndarray, boxes: np.ndarray, height_m: np.ndarray, target_height_m: float) -> Looks:
        """Features of every box against the target's colours and height."""
        n = len(boxes)
        X = np.full((n, N_APPEARANCE), np.nan)
        bins, ok = [], np.zeros((n, 3), dtype=bool)
        legs_in_view = boxes[:, 3] < image.shape[0] - BOTTOM_CUT_PX
        for p, model in enumerate(self.parts):
            b, usable = model.bins(image, boxes)
            if p == LEGS:
                usable = usable & legs_in_view
            bins.append(b)
            ok[:, p] = usable
            if model.learnt:
                X[:, p] = model.area_ratio(b, usable)
        X[:, HEIGHT] = closeness(height_m - target_height_m, self.cfg.identity.height_bound_m)
        return Looks(with_worst(X[:, :WORST]), (bins[0], bins[1], bins[2]), ok)

    def learn(self, looks: Looks, i: int) -> bool:
        """Blend person ``i``'s parts into the target's colours (the first time: learn them); False when the torso,
        which the colours are named by, was not in view."""
        if not looks.ok[i, TORSO]:
            return False
        for p, model in enumerate(self.parts):
            if looks.ok[i, p]:
                model.learn_bins(looks.bins[p][i])
        return True

    def reset(self) -> None:
        self.__init__(self.cfg)
