"""What a person looks like, as the identity mode's classifier sees it: how alike their head/hair, torso and
legs colours are to the target's, how close their height is, and how alike they are as a whole.

The descriptor and its distance are the ones the floor tracker associates with (:mod:`workstation_side.
appearance`: per-region HSV histograms, gated on saturation and value, hidden regions masked; the
Bhattacharyya distance per region, combined with the height by a power mean). The target's descriptor is
learnt at selection and blended online from its confirmed clear views. Each feature is a similarity in
[0, 1] (1 − distance), NaN where a region was not seen. The whole-person similarity (the shared distance) is
what tells a look-alike: the target matches in every region, a look-alike in the same shirt fails in one —
trousers, hair or height — and the power mean lets that one count; a vote over the regions alone lets two
good matches outvote it.
"""

from __future__ import annotations

import numpy as np

from common.config.appearance import AppearanceSection
from common.config.identifier import IdentifierSection
from workstation_side.appearance import AppearanceDistance, AppearanceExtractor, Descriptor, Descriptors, HsvBinning
from workstation_side.identifier.features import closeness

HEAD, TORSO, LEGS, HEIGHT, WHOLE = range(5)
N_APPEARANCE = 5


def tolerance(hue_bins: int, value_bins: int) -> np.ndarray:
    """(B, B) matrix adding to each bin half of each neighbour's mass (hue wraps round; brightness, binned
    twice as finely as the identifier's own colour model, a quarter of the next but one too): the same cloth
    under other light moves a bin or two, more in brightness than in hue, and is still the target's colour."""
    n = hue_bins + value_bins
    m = np.eye(n)
    for i in range(hue_bins):
        m[i, (i - 1) % hue_bins] = m[i, (i + 1) % hue_bins] = 0.5
    for i in range(value_bins):
        for d, w in ((1, 0.5), (2, 0.25)):
            for j in (i - d, i + d):
                if 0 <= j < value_bins:
                    m[hue_bins + i, hue_bins + j] = w
    return m


def similarities(looks: Descriptors, target: Descriptor | None, distance: AppearanceDistance,
                 height_bound_m: float, spread: np.ndarray, min_mass: float) -> np.ndarray:
    """(N, 5) head, torso, legs, height and whole-person similarity of each person to the target: per region the
    share of its colours that are the target's in that region (paper eq. 1's area ratio, per region: a bin is
    the target's if, with half its neighbours, it holds ``min_mass`` of the target's region), the height's
    closeness, and one minus the shared appearance distance."""
    X = np.full((len(looks), N_APPEARANCE), np.nan)
    if target is None or not len(looks):
        return X
    ref = Descriptors.stack([target])
    seen = looks.valid & target.valid[None, :]
    member = target.hist @ spread.T >= min_mass                      # (3, B): the target's colours, per region
    X[:, :3] = np.where(seen, (looks.hist * member[None]).sum(axis=2), np.nan)
    X[:, HEIGHT] = closeness(looks.height_m - target.height_m, height_bound_m)
    X[:, WHOLE] = 1.0 - distance.matrix(looks, ref)[:, 0]
    return X


class Appearance:
    """The target's descriptor, and every person's similarity to it."""

    def __init__(self, cfg: IdentifierSection, appearance: AppearanceSection) -> None:
        self.cfg, self.acfg = cfg, appearance
        self.extractor = AppearanceExtractor(appearance, HsvBinning.of(cfg, hue_bins=appearance.hue_bins,
                                                                       value_bins=appearance.value_bins))
        self.distance = AppearanceDistance(appearance)
        self.spread = tolerance(appearance.hue_bins, appearance.value_bins)
        self.target: Descriptor | None = None

    def describe(self, image: np.ndarray, boxes: np.ndarray, distance_m: np.ndarray,
                 heights_m: np.ndarray) -> Descriptors:
        """This frame's descriptors of every box (the nearer person's box hides the farther)."""
        near = np.where(np.isfinite(distance_m), -distance_m, np.nan)
        nearness = None if not np.isfinite(near).all() else near
        return self.extractor.describe(image, boxes, nearness=nearness, heights_m=heights_m)

    def features(self, looks: Descriptors, target_height_m: float) -> np.ndarray:
        target = None if self.target is None else self.target.with_height(target_height_m)
        return similarities(looks, target, self.distance, self.cfg.identity.height_bound_m, self.spread,
                            self.cfg.color_min_mass)

    def learn(self, looks: Descriptors, i: int) -> bool:
        """Blend person ``i``'s descriptor into the target's (the first time: take it); False when none of its
        regions was seen."""
        new = looks[i]
        if not new.valid.any():
            return False
        self.target = new if self.target is None else self.target.blend(new, self.acfg.rate)
        return True

    def reset(self) -> None:
        self.target = None
