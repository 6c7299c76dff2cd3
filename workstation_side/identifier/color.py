"""The target's clothing color model and the color feature f1 (paper eq. 1).

Hue alone cannot describe black, white or grey clothes: their hue is noise. Each pixel is
therefore put in one of two families of bins — chromatic pixels (saturation ≥ ``s_min`` and
value ≥ ``v_min``) by hue, achromatic ones (the rest) by brightness — so a black shirt is "dark",
a white one "bright and unsaturated", and a blue one "hue ≈ 110". The model is the normalised
histogram of the target's upper-body ROI over those bins, learnt at selection and blended
online from confirmed target ROIs; a bin is the target's color if it holds at least
``min_mass`` of it (after spreading each bin to its neighbours, so a little hue or brightness
drift under changing light still matches). f1 is the area ratio A_c / A_ROI: the share of a
person's ROI whose pixels fall in the target's bins.

All people of a frame are handled together, in one compiled pass: their ROIs are sampled on a fixed grid
(nearest pixel, as ``cv2.resize(INTER_NEAREST)`` picks it, so every sample is a real pixel colour, not a
blend across a shirt's edge), each sample converted to HSV as ``cv2.cvtColor`` converts it and binned.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from workstation_side.identifier import feature_kernels

_SDIV, _HDIV = feature_kernels.hsv_tables()
bin_tables = lru_cache(maxsize=8)(feature_kernels.bin_tables)
_NO_MEMBER = np.zeros(1, dtype=np.bool_)


class HsvColorModel:
    """HSV color model gating on saturation and value, and the area-ratio feature it gives."""

    def __init__(self, *, roi: tuple[float, float, float, float] = (0.25, 0.18, 0.75, 0.5),
                 roi_size: tuple[int, int] = (16, 24), s_min: int = 60, v_min: int = 50, hue_bins: int = 18,
                 value_bins: int = 8, min_mass: float = 0.15, rate: float = 0.05, min_box_px: float = 8.0) -> None:
        self.roi, self.roi_size = roi, roi_size
        self.s_min, self.v_min = s_min, v_min
        self.hue_bins, self.value_bins = hue_bins, value_bins
        self.min_mass, self.rate, self.min_box_px = min_mass, rate, min_box_px
        self.hist: np.ndarray | None = None
        self._member: np.ndarray | None = None
        self._roi = np.asarray(roi, dtype=np.float64)

    @classmethod
    def from_config(cls, cfg) -> "HsvColorModel":  # cfg: IdentifierSection
        return cls(roi=cfg.roi, roi_size=cfg.roi_size, s_min=cfg.saturation_min, v_min=cfg.value_min,
                   hue_bins=cfg.hue_bins, value_bins=cfg.value_bins, min_mass=cfg.color_min_mass,
                   rate=cfg.color_rate, min_box_px=cfg.min_box_px)

    @property
    def n_bins(self) -> int:
        return self.hue_bins + self.value_bins

    @property
    def learnt(self) -> bool:
        return self.hist is not None

    # -- pixels to bins -----------------------------------------------------------------------
    def roi_boxes(self, boxes: np.ndarray) -> np.ndarray:
        """Upper-body ROI of each box (u_min, v_min, u_max, v_max), in pixels."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        w, h = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
        u0, v0, u1, v1 = self.roi
        return np.stack([b[:, 0] + u0 * w, b[:, 1] + v0 * h, b[:, 0] + u1 * w, b[:, 1] + v1 * h], axis=1)

    def bins(self, image_bgr: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bin index of every resampled ROI pixel (N, rh*rw), and which boxes had a usable ROI (N,).

        One compiled pass over all ROIs (:func:`.feature_kernels.roi_bins`): each ROI resampled as
        ``cv2.resize(INTER_NEAREST)`` would, each pixel converted as ``cv2.cvtColor(BGR2HSV)`` would and binned,
        in one call for the frame. An unusable ROI's row is the darkest value bin (it is never read)."""
        if image_bgr.dtype != np.uint8:
            raise TypeError(f"the color image must be 8-bit BGR, not {image_bgr.dtype}")
        rw, rh = self.roi_size
        b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
        out = np.empty((len(b), rh * rw), dtype=np.int64)
        ok = np.empty(len(b), dtype=np.bool_)
        if len(b):
            hue_bin, value_bin = bin_tables(self.hue_bins, self.value_bins)
            feature_kernels.roi_bins(image_bgr, b, np.asarray(self.roi, dtype=np.float64), float(self.min_box_px), rw, rh,
                     self.s_min, self.v_min, hue_bin, value_bin, _SDIV, _HDIV, out, ok)
        return out, ok

    def histogram(self, bins: np.ndarray) -> np.ndarray:
        """Normalised bin histogram of one ROI's pixel bins."""
        counts = np.bincount(bins, minlength=self.n_bins).astype(np.float64)
        return counts / max(counts.sum(), 1.0)

    # -- the model ------------------------------------------------------------------------------
    def learn(self, image_bgr: np.ndarray, box: np.ndarray) -> bool:
        """Learn (first call) or blend in (later calls, at ``rate``) the target's ROI. False if unusable."""
        bins, ok = self.bins(image_bgr, np.asarray(box, dtype=np.float64).reshape(1, 4))
        if not ok[0]:
            return False
        self.learn_bins(bins[0])
        return True

    def learn_bins(self, bins: np.ndarray) -> None:
        """Learn (first call) or blend in at ``rate`` one ROI's pixel bins (:meth:`histogram`), in one compiled call."""
        out = np.empty(self.n_bins)
        first = self.hist is None
        feature_kernels.blend_histogram(np.ascontiguousarray(bins), out if first else self.hist, first,
                                        float(self.rate), out)
        self.hist = out
        self._member = None

    def member_bins(self) -> np.ndarray:
        """Boolean (n_bins,): which bins are the target's color."""
        if self._member is None:
            if self.hist is None:
                raise RuntimeError("the color model has not learnt a target yet")
            member = np.empty(self.n_bins, dtype=np.bool_)
            if not feature_kernels.spread_members(self._spread(), self.hist, float(self.min_mass), member):
                member = self._spread() @ self.hist >= self.min_mass  # a sum too near min_mass: BLAS's own
            self._member = member
        return self._member

    def _spread(self) -> np.ndarray:
        """Each bin plus half of each neighbour (hue wraps around; brightness does not), as a matrix."""
        if getattr(self, "_spread_matrix", None) is None:
            n, nh = self.n_bins, self.hue_bins
            m = np.eye(n)
            for i in range(nh):
                m[i, (i - 1) % nh] += 0.5
                m[i, (i + 1) % nh] += 0.5
            for i in range(nh, n):
                if i > nh:
                    m[i, i - 1] += 0.5
                if i < n - 1:
                    m[i, i + 1] += 0.5
            self._spread_matrix = m
        return self._spread_matrix

    def area_ratio(self, bins: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """f1 of every person: share of ROI pixels in the target's bins; NaN without a usable ROI."""
        if self.hist is None:
            return np.full(len(bins), np.nan)
        out = np.empty(len(bins))
        feature_kernels.member_share(bins, self.member_bins(), ok, out)
        return out

    def kernel_inputs(self) -> tuple:
        """What the compiled colour pass needs of the model: (ROI fractions, hue and value bin tables, OpenCV's
        division tables, the member bins (a placeholder before anything is learnt), whether it has learnt, ROI
        width and height, S min, V min, min box px)."""
        learnt = self.hist is not None
        hue_bin, value_bin = bin_tables(self.hue_bins, self.value_bins)
        rw, rh = self.roi_size
        return (self._roi, hue_bin, value_bin, _SDIV, _HDIV, self.member_bins() if learnt else _NO_MEMBER, learnt,
                rw, rh, self.s_min, self.v_min, float(self.min_box_px))

    def features(self, image_bgr: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(f1 per box, the pixel bins so a confirmed target ROI can be learnt without re-binning): :meth:`bins`
        and :meth:`area_ratio` in one compiled call (:func:`.feature_kernels.roi_features`)."""
        if image_bgr.dtype != np.uint8:
            raise TypeError(f"the color image must be 8-bit BGR, not {image_bgr.dtype}")
        rw, rh = self.roi_size
        b = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 4)
        n = len(b)
        out, ok, share = np.empty((n, rh * rw), dtype=np.int64), np.empty(n, dtype=np.bool_), np.empty(n)
        if n:
            hue_bin, value_bin = bin_tables(self.hue_bins, self.value_bins)
            learnt = self.hist is not None
            feature_kernels.roi_features(image_bgr, b, self._roi, float(self.min_box_px), rw, rh, self.s_min,
                                         self.v_min, hue_bin, value_bin, _SDIV, _HDIV,
                                         self.member_bins() if learnt else _NO_MEMBER, learnt, out, ok, share)
        return share, out
