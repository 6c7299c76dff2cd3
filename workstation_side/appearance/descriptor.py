"""What a person looks like: colour histograms of head/hair, torso and legs, plus height.

One pass per frame: every region of every box is sampled on a fixed grid (nearest pixel), all samples
are converted to HSV at once and binned by table look-up (:mod:`.binning`'s gating), and the histograms
of all regions come from one ``bincount``. A sample that falls outside the image or inside the box of a
nearer person is masked, not averaged in: a half-hidden person is described by what is visible of them,
and a region with too little of itself visible (``appearance.min_coverage``) is marked invalid rather
than described by someone else's coat.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.config.appearance import AppearanceSection
from workstation_side.appearance.binning import HsvBinning

PARTS = ("head", "torso", "legs")


@dataclass(frozen=True)
class Descriptor:
    """One person's appearance: per-region normalised histograms, which regions were seen, their height."""

    hist: np.ndarray      # (P, B), each valid row sums to 1
    valid: np.ndarray     # (P,) bool
    height_m: float = float("nan")

    def with_height(self, height_m: float) -> "Descriptor":
        return Descriptor(self.hist, self.valid, float(height_m))

    def blend(self, new: "Descriptor", rate: float) -> "Descriptor":
        """This running descriptor with ``rate`` of ``new`` folded into each region ``new`` saw (a region
        this one had not seen yet is taken whole); the height stays this one's."""
        take = new.valid & ~self.valid
        mix = new.valid & self.valid
        hist = self.hist.copy()
        hist[take] = new.hist[take]
        hist[mix] = (1.0 - rate) * self.hist[mix] + rate * new.hist[mix]
        return Descriptor(hist, self.valid | new.valid, self.height_m)


@dataclass(frozen=True)
class Descriptors:
    """The descriptors of a frame's boxes, as arrays."""

    hist: np.ndarray      # (N, P, B)
    valid: np.ndarray     # (N, P)
    height_m: np.ndarray  # (N,)
    coverage: np.ndarray  # (N, P) share of each region's samples that were usable

    def __len__(self) -> int:
        return len(self.valid)

    def __getitem__(self, i: int) -> Descriptor:
        return Descriptor(self.hist[i].copy(), self.valid[i].copy(), float(self.height_m[i]))

    @classmethod
    def empty(cls, parts: int, bins: int) -> "Descriptors":
        return cls(np.zeros((0, parts, bins)), np.zeros((0, parts), dtype=bool), np.zeros(0), np.zeros((0, parts)))

    def blend(self, new: "Descriptors", rate: float) -> list[Descriptor]:
        """Each running descriptor ``self[k]`` blended with ``new[k]`` (:meth:`Descriptor.blend`, the same numbers to
        the bit), for all of them in one pass."""
        take = new.valid & ~self.valid
        mix = new.valid & self.valid
        hist = np.where(take[..., None], new.hist,
                        np.where(mix[..., None], (1.0 - rate) * self.hist + rate * new.hist, self.hist))
        valid = self.valid | new.valid
        return [Descriptor(hist[k], valid[k], float(self.height_m[k])) for k in range(len(valid))]

    @classmethod
    def stack(cls, items: list[Descriptor]) -> "Descriptors":
        """Single descriptors (e.g. the tracks' running ones) as one array set."""
        hist = np.stack([d.hist for d in items])
        valid = np.stack([d.valid for d in items])
        return cls(hist, valid, np.array([d.height_m for d in items], dtype=np.float64), valid.astype(np.float64))


class AppearanceExtractor:
    """Describes every box of a frame at once."""

    def __init__(self, cfg: AppearanceSection, binning: HsvBinning, *, relative_brightness: bool = False) -> None:
        """``relative_brightness``: achromatic pixels are binned by their brightness over the person's own
        (:func:`relative_bins`) instead of by their brightness."""
        self.cfg, self.binning = cfg, binning
        self.relative_brightness = relative_brightness
        self.parts = np.array(cfg.parts, dtype=np.float64)          # (P, 4) fractions of the box
        self.samples = cfg.grid[0] * cfg.grid[1]
        self._fu = (np.arange(cfg.grid[0]) + 0.5) / cfg.grid[0]   # sample centres across a region
        self._fv = (np.arange(cfg.grid[1]) + 0.5) / cfg.grid[1]

    @classmethod
    def from_config(cls, cfg: object) -> "AppearanceExtractor":
        """From a HeelerConfig: its ``[appearance]`` section, gated as its ``[identifier]`` gates colour."""
        a = cfg.appearance  # type: ignore[attr-defined]
        return cls(a, HsvBinning.of(cfg.identifier, hue_bins=a.hue_bins, value_bins=a.value_bins))  # type: ignore[attr-defined]

    @property
    def shape(self) -> tuple[int, int]:
        """(regions, bins) of one descriptor."""
        return len(self.parts), self.binning.n_bins

    def regions(self, boxes: np.ndarray) -> np.ndarray:
        """Every box's regions in pixels, (N, P, 4)."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 1, 4)
        w, h = b[..., 2] - b[..., 0], b[..., 3] - b[..., 1]
        p = self.parts[None]
        return np.stack([b[..., 0] + p[..., 0] * w, b[..., 1] + p[..., 1] * h,
                         b[..., 0] + p[..., 2] * w, b[..., 1] + p[..., 3] * h], axis=-1)

    def describe(self, image_bgr: np.ndarray, boxes: np.ndarray, *, nearness: np.ndarray | None = None,
                 heights_m: np.ndarray | None = None, hidden_by: np.ndarray | None = None) -> Descriptors:
        """Descriptors of ``boxes`` (N, 4) in one image.

        ``nearness`` (N,): larger is nearer the camera (e.g. minus the distance); by default the box
        height (people being of similar height, a taller box is a nearer person). A sample inside a
        nearer person's box is hidden. ``hidden_by`` (N, N), instead of ``nearness``: ``[i, j]`` when box
        j's person hides box i's (:attr:`common.floor.FloorMeasurements.hides`: known to stand in front). ``heights_m`` (N,) is carried into the descriptors (NaN unknown).
        """
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        n = len(b)
        parts, bins = self.shape
        if n == 0:
            return Descriptors.empty(parts, bins)
        H, W = image_bgr.shape[:2]
        gc, gr = self.cfg.grid
        r = self.regions(b)                                                  # (N, P, 4)
        u = r[..., 0, None] + (r[..., 2] - r[..., 0])[..., None] * self._fu  # (N, P, gc) sample columns
        v = r[..., 1, None] + (r[..., 3] - r[..., 1])[..., None] * self._fv  # (N, P, gr) sample rows
        iu, iv = np.floor(u).astype(np.intp), np.floor(v).astype(np.intp)
        usable = ((iv >= 0) & (iv < H))[..., :, None] & ((iu >= 0) & (iu < W))[..., None, :]   # (N, P, gr, gc)
        if n > 1:
            if hidden_by is not None:
                nearer = np.asarray(hidden_by, dtype=bool).reshape(n, n)[:, None, None, :]
            else:
                near = (b[:, 3] - b[:, 1]) if nearness is None else np.asarray(nearness, dtype=np.float64)
                nearer = (near[None, :] > near[:, None])[:, None, None, :]      # [i, ., ., j]: j is nearer than i
            in_u = (u[..., None] >= b[:, 0]) & (u[..., None] < b[:, 2]) & nearer   # (N, P, gc, N)
            in_v = (v[..., None] >= b[:, 1]) & (v[..., None] < b[:, 3])            # (N, P, gr, N)
            hidden = np.einsum("nprj,npcj->nprc", in_v.astype(np.uint8), in_u.astype(np.uint8)) > 0
            usable &= ~hidden
        flat = np.clip(iv, 0, H - 1)[..., :, None] * W + np.clip(iu, 0, W - 1)[..., None, :]
        pixels = np.take(image_bgr.reshape(-1, 3), flat.ravel(), axis=0)
        hsv = cv2.cvtColor(pixels.reshape(1, -1, 3), cv2.COLOR_BGR2HSV)
        bin_of = self.binning.of_hsv(hsv).reshape(n, parts, self.samples)
        usable = usable.reshape(n, parts, self.samples)
        if self.relative_brightness:
            bin_of = relative_bins(bin_of, hsv[0, :, 2].reshape(n, parts, self.samples), usable, self.binning)
        slot = (np.arange(n * parts).reshape(n, parts, 1) * bins + bin_of)[usable]
        hist = np.bincount(slot, minlength=n * parts * bins).reshape(n, parts, bins).astype(np.float64)
        seen = usable.sum(axis=2)
        hist /= np.maximum(seen, 1)[:, :, None]
        coverage = seen / self.samples
        height = np.full(n, np.nan) if heights_m is None else np.asarray(heights_m, dtype=np.float64).reshape(n)
        return Descriptors(hist, coverage >= self.cfg.min_coverage, height, coverage)


RELATIVE_QUANTILE = 0.9  # a person's own brightness: the brightness of their brightest tenth (skin, a light shirt)
RELATIVE_LEVEL = 200.0   # ... is mapped to this 8-bit level


def relative_bins(bins: np.ndarray, value: np.ndarray, usable: np.ndarray, binning: HsvBinning) -> np.ndarray:
    """``bins`` (N, P, S) with each achromatic sample's brightness bin taken from its value over its person's own
    brightness (the ``RELATIVE_QUANTILE`` of the person's usable samples, all regions), scaled to
    ``RELATIVE_LEVEL``.

    Light multiplies what cloth sends to the camera: a black jacket under the corridor's lights is darker grey
    than in the lab, and the brightness bins it falls in move by more than a bin or two; the person's skin and
    lighter clothes move by the same factor. Chromatic samples keep their hue bins, and the chromatic gate stays
    on the pixel's own saturation and value (dark pixels' hue is noise, whatever the light)."""
    hb = binning.hue_bins
    gray = bins >= hb
    v = value.astype(np.float64)
    own = np.where(usable, v, np.nan).reshape(len(v), -1)
    some = np.isfinite(own).any(axis=1)
    ref = np.full(len(v), np.nan)
    if some.any():
        ref[some] = np.nanquantile(own[some], RELATIVE_QUANTILE, axis=1)
    scale = np.where(np.isfinite(ref) & (ref > 0), RELATIVE_LEVEL / np.where(ref > 0, ref, 1.0), 1.0)
    rel = np.minimum(v * scale[:, None, None], 255.0)
    level = hb + np.minimum((rel * binning.value_bins / 256.0).astype(np.intp), binning.value_bins - 1)
    return np.where(gray, level, bins)
