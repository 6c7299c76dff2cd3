"""The target identifier: a mode's scores → the state machine's decision → what is learnt → the verdict.

Usage (what perception calls)::

    ident = TargetIdentifier(cfg.identifier, CameraModel.from_config(cfg.camera))
    ident.select(obs, track_id=7)      # the operator's pick; initial training starts here
    verdict = ident.update(obs)        # every frame after that
    ident.clear()                      # back to waiting

``identifier.mode`` picks how people are scored and decided (DESIGN §3, §3b): ``"identity"`` (where a
person can be, what they look like, who they are not: :mod:`.identity`) or ``"paper"`` (the paper's four
features and OzaBoost, with heeler's rules: :mod:`.paper`). This module only drives them: it owns the
target's memory, the clock and the state, and offers the states their :class:`~.states.Context`.
"""

from __future__ import annotations

import numpy as np

from common.camera import CameraModel
from common.config.appearance import AppearanceSection
from common.config.identifier import IdentifierSection
from common.floor import FloorGeometry
from common.errors import SelectionError
from workstation_side.identifier.features import N_FEATURES, look_at
from workstation_side.identifier.frame import Frame, Observation, Verdict
from workstation_side.identifier.memory import TargetMemory
from workstation_side.identifier.states import State, Training, Waiting
from workstation_side.identifier.timing import NOMINAL_FPS, FrameClock


def make_mode(cfg: IdentifierSection, camera: CameraModel, appearance: AppearanceSection | None,
              floor: FloorGeometry | None):
    """The configured mode (``identifier.mode``)."""
    if cfg.mode == "paper":
        from workstation_side.identifier.paper import PaperMode
        return PaperMode(cfg, camera)
    from workstation_side.identifier.identity import IdentityMode
    return IdentityMode(cfg, camera, appearance=appearance, floor=floor)


class TargetIdentifier:
    """Decides, frame by frame, which tracked person is the operator's target."""

    def __init__(self, cfg: IdentifierSection, camera: CameraModel, *, appearance: AppearanceSection | None = None,
                 floor: FloorGeometry | None = None) -> None:
        """``appearance`` (the descriptor the tracker shares; default: its defaults) and ``floor`` (the camera on
        the base; default: at the base's origin) serve the identity mode."""
        self._cfg = cfg
        self.camera = camera
        self._memory = TargetMemory(cfg.height_memory, cfg.height_bound_m / 2.0)
        self.clock = FrameClock()
        self.mode = make_mode(cfg, camera, appearance, floor)
        self.state: State = Waiting()
        self.frame_no = 0
        self._missed_frame = -1
        self._target_index: int | None = None

    # -- public API ------------------------------------------------------------------------------
    @property
    def state_name(self) -> str:
        return self.state.name

    @property
    def classifier(self):
        """The mode's online classifier (OzaBoost)."""
        return self.mode.classifier

    @property
    def last_gap_s(self) -> float:
        """The latest stamp difference, long gaps included (a paused stream, a cut link)."""
        return self.clock.last_gap_s

    def select(self, obs: Observation, *, track_id: int | None = None,
               pixel: tuple[float, float] | None = None) -> Verdict:
        """The operator picks the target (by track id, or the smallest box containing a pixel)."""
        if (track_id is None) == (pixel is None):
            raise SelectionError("select needs exactly one of track_id= or pixel=")
        if pixel is not None:
            track_id = self._track_at(obs, pixel)
        ids = obs.track_ids.tolist()
        if track_id not in ids:
            raise SelectionError(f"track {track_id} is not in this frame (tracks: {ids})")
        self.clear()
        self.mode.begin(obs, ids.index(track_id), self._memory)
        self.state = Training(self._cfg.training_frames)
        return self.update(obs)

    def update(self, obs: Observation) -> Verdict:
        """Decide the target in this frame, learn from it if it is unambiguous, and say what was decided."""
        self.frame_no += 1
        self._target_index = None
        self.clock.tick(obs.stamp_ns)
        if isinstance(self.state, Waiting):
            return self._verdict(self._waiting_frame(obs))
        frame = self.mode.assess(obs, self.frame_no, self._time_s(obs), self._memory, self.clock)
        self.state = self.state.update(self, frame)
        return self._verdict(frame)

    def clear(self) -> None:
        """Forget the target and everything learnt since selection; wait for a new selection."""
        self.state = Waiting()
        self._memory.reset()
        self.mode.reset()

    # -- the states' context (states.Context) -------------------------------------------------------
    @property
    def cfg(self) -> IdentifierSection:
        return self._cfg

    @property
    def memory(self) -> TargetMemory:
        """The target's memory (read it; it changes through the actions below)."""
        return self._memory

    @property
    def rules(self):
        return self.mode.rules

    @property
    def frame_scale(self) -> float:
        return self.clock.scale

    def confirm(self, frame: Frame, i: int, *, trusted: bool) -> None:
        """Person i is the target in this frame: the mode remembers it and learns from it if it may."""
        self._target_index = i
        self.mode.confirm(frame, i, self._memory, trusted=trusted)

    def switch_to(self, frame: Frame, i: int) -> None:
        """The target is now person i (re-identified, taken over or corrected)."""
        self._target_index = i
        self.mode.switch_to(frame, i, self._memory)

    def missed(self, frame: Frame) -> None:
        """The target is not confirmed in this frame (counted once per frame)."""
        if frame.frame_no != self._missed_frame:
            self._memory.missed(self.clock.scale)
            self._missed_frame = frame.frame_no

    def tracking(self) -> State:
        return self.mode.tracking()

    def lost(self) -> State:
        return self.mode.lost()

    # -- per frame ---------------------------------------------------------------------------------
    def _time_s(self, obs: Observation) -> float:
        return obs.stamp_ns / 1e9 if obs.stamp_ns is not None else self.frame_no / NOMINAL_FPS

    def _waiting_frame(self, obs: Observation) -> Frame:
        n = len(obs.track_ids)
        look = look_at(self.camera, obs, self._cfg)
        nan = np.full((n, N_FEATURES), np.nan)
        return Frame(self.frame_no, self._time_s(obs), obs, look.meas, nan, nan, np.full(n, np.nan), look.overlap,
                     look.visible)

    def _verdict(self, frame: Frame) -> Verdict:
        i = self._target_index
        n = len(frame.obs.track_ids)
        is_target = np.zeros(n, dtype=bool)
        if i is not None:
            is_target[i] = True
        return Verdict(
            state=self.state.name,
            target_track_id=int(frame.obs.track_ids[i]) if i is not None else None,
            target_index=i,
            confidence=float(frame.scores[i]) if i is not None else 0.0,
            track_ids=frame.obs.track_ids,
            features=frame.features,
            scores=frame.scores,
            distance_m=frame.meas.distance_m,
            height_m=frame.meas.height_m,
            angle_h_deg=frame.meas.angle_h_deg,
            is_target=is_target,
            frames_lost=self._memory.frames_lost,
            target_height_m=self._memory.height_m,
            last_track_id=self._memory.track_id,
            **self.mode.whereabouts(frame, i, self._memory),
        )

    @staticmethod
    def _track_at(obs: Observation, pixel: tuple[float, float]) -> int:
        u, v = pixel
        b = obs.boxes
        inside = (b[:, 0] <= u) & (u <= b[:, 2]) & (b[:, 1] <= v) & (v <= b[:, 3])
        if not inside.any():
            raise SelectionError(f"no person's box contains pixel ({u}, {v})")
        area = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        return int(obs.track_ids[np.flatnonzero(inside)[np.argmin(area[inside])]])
