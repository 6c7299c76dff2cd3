"""Choosing the target: the operator's ``target/select`` (a pixel, a track, "the nearest", clear) or auto-select,
applied on the first frame it can be applied on.

"The nearest person near the image centre" is for NEAREST and auto-select; a pixel or a track id the
identifier resolves itself (``TargetIdentifier.select(obs, pixel=...)`` takes the smallest box holding it).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from common import messages as m
from common.camera import CameraModel
from common.config.follow import PerceptionSection
from common.errors import SelectionError
from workstation_side.identifier import Observation, TargetIdentifier, Verdict
from workstation_side.identifier.features import measure

log = logging.getLogger(__name__)

PIXEL, TRACK, NEAREST, CLEAR = 0, 1, 2, 3  # heeler_msgs/SelectTarget modes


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


class Selection:
    """The pending selection and auto-select, applied to the identifier frame by frame.

    A selection that finds nobody (a click on a person the detector missed in the frame it landed on) is
    tried on up to ``select_retry_frames`` more frames before it is refused; refusals are counted and
    logged, and the target stays. Each selection gets an epoch (``time.time_ns()``) and a Resume.
    """

    def __init__(self, pcfg: PerceptionSection, camera: CameraModel, *, depth_stride: int) -> None:
        self.pcfg, self.camera, self.depth_stride = pcfg, camera, depth_stride
        self.auto = AutoSelect(pcfg.auto_select_frames, pcfg.centre_band) if pcfg.auto_select == "nearest" else None
        self.epoch = 0
        self.selections = 0
        self.errors = 0
        self._request: Any = None
        self._retrying: Any = None  # the request being tried again, and how many more frames it may take
        self._retries_left = 0

    def request(self, msg: Any, identifier: TargetIdentifier) -> None:
        """A ``target/select``; CLEAR forgets the target at once (and auto-select stops for good)."""
        self._request = msg
        if int(msg.mode) == CLEAR:
            self._request = None
            identifier.clear()
            self.auto = None  # the operator cleared: do not pick someone again by ourselves
            log.info("target cleared")

    def apply(self, obs: Observation, identifier: TargetIdentifier, stamp_ns: int) -> tuple[Verdict | None, Any]:
        """Apply a pending selection (or auto-select) on this frame: its verdict and Resume, or (None, None)."""
        request, self._request = self._request, None
        if request is not None and request is not self._retrying:
            self._retrying, self._retries_left = request, self.pcfg.select_retry_frames
        kwargs: dict[str, Any] | None = None
        if request is not None:
            try:
                kwargs = self._target_of(request, obs)
            except SelectionError as exc:
                return self._refused(request, exc), None
        elif self.auto is not None and identifier.state_name == "waiting":
            tid = self.auto.update(obs.track_ids, obs.boxes, self._distances(obs), self.camera.intrinsics.width)
            kwargs = None if tid is None else {"track_id": tid}
        if kwargs is None:
            return None, None
        try:
            verdict = identifier.select(obs, **kwargs)
        except SelectionError as exc:
            return self._refused(request, exc), None
        self.auto = None
        self.selections += 1
        self.epoch = time.time_ns()
        log.info("target selected: track %s (%s)", verdict.target_track_id, kwargs)
        return verdict, m.resume(stamp_ns, m.RESUME_SELECTED, self.epoch, verdict.target_track_id)

    def _refused(self, request: Any, exc: SelectionError) -> None:
        """A selection that found nobody: tried again on the next frames (it may show the person the operator
        saw), up to ``select_retry_frames``; then refused."""
        if request is not None and self._retries_left > 0:
            self._retries_left -= 1
            self._request = request
            return None
        self.errors += 1
        log.warning("selection refused: %s", exc)
        return None

    def _distances(self, obs: Observation) -> np.ndarray:
        return measure(self.camera, obs.boxes, obs.depth, depth_stride=self.depth_stride).distance_m

    def _target_of(self, msg: Any, obs: Observation) -> dict[str, Any] | None:
        mode = int(msg.mode)
        if mode == PIXEL:
            return {"pixel": (float(msg.u), float(msg.v))}
        if mode == TRACK:
            return {"track_id": int(msg.track_id)}
        if mode == NEAREST:
            if not len(obs.track_ids):
                raise SelectionError("nobody in view")
            return {"track_id": nearest_near_centre(obs.track_ids, obs.boxes, self._distances(obs),
                                                    width=self.camera.intrinsics.width, band=self.pcfg.centre_band)}
        self.errors += 1
        log.warning("selection refused: unknown mode %d", mode)
        return None
