""""The nearest person near the image centre", for target/select NEAREST and for auto-select.

(A pixel or a track id the identifier resolves itself: ``TargetIdentifier.select(obs, pixel=...)``
takes the smallest box holding the pixel.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.errors import SelectionError


def nearest_near_centre(track_ids: np.ndarray, boxes: np.ndarray, distance_m: np.ndarray, *, width: int,
                        band: float = 0.5) -> int:
    """The nearest person whose box centre lies within the central ``band`` of the image width.

    Nearest by depth; people without valid depth count as farther than anyone measured, and among
    them the tallest box (the nearest by perspective). Nobody in the band: the most central person.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if not len(b):
        raise SelectionError("nobody in view to select")
    centre_off = np.abs((b[:, 0] + b[:, 2]) / 2.0 - width / 2.0) / width  # 0 … 0.5
    rows = np.flatnonzero(centre_off <= band / 2.0)
    if not len(rows):
        return int(np.asarray(track_ids)[np.argmin(centre_off)])
    d = np.asarray(distance_m, dtype=np.float64)[rows]
    if np.isfinite(d).any():
        pick = rows[np.nanargmin(np.where(np.isfinite(d), d, np.inf))]
    else:
        pick = rows[np.argmax(b[rows, 3] - b[rows, 1])]
    return int(np.asarray(track_ids)[pick])


@dataclass
class AutoSelect:
    """Selects once the same candidate has been the nearest-near-centre person for ``frames`` frames in a row."""

    frames: int
    band: float
    candidate: int | None = None
    streak: int = 0

    def update(self, track_ids: np.ndarray, boxes: np.ndarray, distance_m: np.ndarray, width: int) -> int | None:
        """This frame's candidate counted; the track id to select when it is steady, else None."""
        if not len(track_ids):
            self.candidate, self.streak = None, 0
            return None
        tid = nearest_near_centre(track_ids, boxes, distance_m, width=width, band=self.band)
        self.streak = self.streak + 1 if tid == self.candidate else 1
        self.candidate = tid
        return tid if self.streak >= self.frames else None
