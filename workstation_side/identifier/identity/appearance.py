"""What a person looks like, as the identity mode's classifier sees it: how much of their head/hair, torso and
legs colours are the target's, how close their height is, and the worst of these.

The descriptor is the one the floor tracker associates with (:mod:`workstation_side.appearance`: per-region
HSV histograms, gated on saturation and value, hidden regions masked). The target's descriptor is learnt at
selection and blended online (``identifier.color_rate`` per frame) from its confirmed clear views. Per region the feature is the paper's area
ratio (eq. 1): the share of the region's pixels in the target's colours of that region, a colour being a bin
that holds, with half its neighbours (a quarter of the next but one in brightness), ``color_min_mass`` of
the target's region — so the same cloth under the corridor's or the sun's light still matches. (The shared
Bhattacharyya distance, which the tracker uses from frame to frame, fell from 0.85 to 0.4–0.5 for the
target walking from the lab into the corridor, where these ratios stay at 0.5–0.95; docs/identifier.md.)
The worst match is what tells a look-alike: the target matches in every part, a look-alike in the same
shirt fails in one — trousers, hair or height — and a vote over the parts alone lets three good matches
outvote it. A region not seen (hidden, cut) is NaN and its learners abstain.
"""

from __future__ import annotations

import numpy as np

from common.config.appearance import AppearanceSection
from common.config.identifier import IdentifierSection
from workstation_side.appearance import AppearanceExtractor, Descriptor, Descriptors, HsvBinning
from workstation_side.identifier.features import closeness

HEAD, TORSO, LEGS, HEIGHT, WORST = range(5)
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


def similarities(looks: Descriptors, target: Descriptor | None, height_bound_m: float, spread: np.ndarray,
                 min_mass: float) -> np.ndarray:
    """(N, 5) head, torso, legs, height and worst similarity of each person to the target: per region the share
    of its colours that are the target's in that region (paper eq. 1's area ratio, per region: a bin is the
    target's if, with half its neighbours, it holds ``min_mass`` of the target's region), the height's
    closeness, and the worst of these four."""
    X = np.full((len(looks), N_APPEARANCE), np.nan)
    if target is None or not len(looks):
        return X
    seen = looks.valid & target.valid[None, :]
    member = target.hist @ spread.T >= min_mass                      # (3, B): the target's colours, per region
    X[:, :3] = np.where(seen, (looks.hist * member[None]).sum(axis=2), np.nan)
    X[:, HEIGHT] = closeness(looks.height_m - target.height_m, height_bound_m)
    return with_worst(X[:, :WORST])


def with_worst(X: np.ndarray) -> np.ndarray:
    """The four similarities (N, 4) with the worst known one appended (N, 5); NaN where none is known."""
    known = np.isfinite(X)
    worst = np.where(known, X, np.inf).min(axis=1)
    return np.concatenate([X, np.where(known.any(axis=1), worst, np.nan)[:, None]], axis=1)


class Appearance:
    """The target's descriptor, and every person's similarity to it."""

    def __init__(self, cfg: IdentifierSection, appearance: AppearanceSection) -> None:
        self.cfg, self.acfg = cfg, appearance
        self.extractor = AppearanceExtractor(appearance, HsvBinning.of(cfg, hue_bins=appearance.hue_bins,
                                                                       value_bins=appearance.value_bins),
                                             relative_brightness=cfg.identity.brightness == "relative")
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
        return similarities(looks, target, self.cfg.identity.height_bound_m, self.spread, self.cfg.color_min_mass)

    def learn(self, looks: Descriptors, i: int) -> bool:
        """Blend person ``i``'s descriptor into the target's (the first time: take it); False when none of its
        regions was seen."""
        new = looks[i]
        if not new.valid.any():
            return False
        self.target = new if self.target is None else self.target.blend(new, self.cfg.color_rate)
        return True

    def reset(self) -> None:
        self.target = None
