"""Pixel colours to bins, gated on saturation and value: the one definition of the colour gating.

Hue alone cannot describe black, white or grey clothes: their hue is noise. A pixel is chromatic when its
saturation and its value are both high enough, and then binned by hue; otherwise it is binned by
brightness. The thresholds are the identifier's (``identifier.saturation_min``, ``value_min``), so the
identifier's colour model and the appearance descriptor gate pixels alike; each chooses its bin counts.
Binning is table look-ups on OpenCV's 8-bit HSV (hue 0–179).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class HsvBinning:
    """Bins ``0 .. hue_bins-1`` for chromatic pixels by hue, then ``value_bins`` by brightness for the rest."""

    s_min: int
    v_min: int
    hue_bins: int
    value_bins: int
    _hue: np.ndarray = field(init=False, repr=False, compare=False)
    _gray: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        levels = np.arange(256)
        hue = np.minimum(levels * self.hue_bins // 180, self.hue_bins - 1)
        value = self.hue_bins + np.minimum(levels * self.value_bins // 256, self.value_bins - 1)
        # gray[s, v]: the brightness bin of an achromatic pixel, -1 for a chromatic one.
        chromatic = (levels[:, None] >= self.s_min) & (levels[None, :] >= self.v_min)
        object.__setattr__(self, "_hue", hue.astype(np.int16))
        object.__setattr__(self, "_gray", np.where(chromatic, -1, value[None, :]).astype(np.int16))

    @classmethod
    def of(cls, identifier: object, *, hue_bins: int | None = None, value_bins: int | None = None) -> "HsvBinning":
        """The identifier section's gating (``saturation_min``, ``value_min``), with these bin counts
        (default: the identifier's own)."""
        return cls(int(identifier.saturation_min), int(identifier.value_min),  # type: ignore[attr-defined]
                   int(hue_bins if hue_bins is not None else identifier.hue_bins),  # type: ignore[attr-defined]
                   int(value_bins if value_bins is not None else identifier.value_bins))  # type: ignore[attr-defined]

    @property
    def n_bins(self) -> int:
        return self.hue_bins + self.value_bins

    def of_hsv(self, hsv: np.ndarray) -> np.ndarray:
        """Bin of every pixel of an 8-bit HSV array (..., 3)."""
        h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        gray = self._gray[s, v]
        return np.where(gray >= 0, gray, self._hue[h])

    def of_bgr(self, bgr: np.ndarray) -> np.ndarray:
        """Bin of every pixel of a BGR array (..., 3): one colour conversion, then the tables."""
        flat = np.ascontiguousarray(bgr, dtype=np.uint8).reshape(1, -1, 3)
        return self.of_hsv(cv2.cvtColor(flat, cv2.COLOR_BGR2HSV)).reshape(bgr.shape[:-1])
