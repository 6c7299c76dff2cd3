"""The identifier's compiled frame path gives what its step-by-step reference path gives, verdict for verdict.

The reference path is the code the compiled calls replaced: the look measured by ``common.camera``'s numpy code
(:func:`~workstation_side.identifier.features.look_at_numpy`), the colour bins and f1 in two calls and the
feature matrix in a third (not the one call of ``paper_look``), a colour ROI learnt by numpy's bincount and
blend, a scored frame learnt in separate answers, chains and learning steps, and the paper rules' per-track
bookkeeping with numpy's NaN tests. A recorded stream (synthetic corridors with
depth and without it for some frames, the target hidden, crossed and re-identified) goes through both, and every
field of every verdict must be the same, bit for bit.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from bench.synthetic_people import BLACK, BLUE, Corridor
from common.camera import CameraModel
from common.config import load_config
from workstation_side.identifier import Observation, TargetIdentifier
from workstation_side.identifier.boosting.ozaboost import OzaBoost
from workstation_side.identifier.color import HsvColorModel
from workstation_side.identifier.features import feature_matrix, look_at_numpy
from workstation_side.identifier.paper import model as paper_model
from workstation_side.identifier.paper.evidence import TrackEvidence, TrackRecord


def _reference_color_features(self: HsvColorModel, image, boxes):
    bins, ok = self.bins(image, boxes)
    return self.area_ratio(bins, ok), bins


def _reference_paper_look(camera, obs, cfg, color, ref, *, use_location):
    look = look_at_numpy(camera, obs, cfg)
    f1, bins = _reference_color_features(color, obs.color, obs.boxes)
    return look, f1, bins, feature_matrix(f1, look.meas, obs.boxes, ref, height_bound_m=cfg.height_bound_m,
                                          angle_bound_deg=cfg.angle_bound_deg, use_location=use_location)


def _reference_learn_bins(self: HsvColorModel, bins) -> None:
    h = self.histogram(bins)
    self.hist = h if self.hist is None else (1.0 - self.rate) * self.hist + self.rate * h
    self._member = None


def _reference_learn_many(learn_many):
    def steps(self: OzaBoost, X, Y, weights=None):
        self._scores = None  # answered afresh, then chained and learnt step by step
        return learn_many(self, X, Y, weights)
    return steps


def _reference_evidence_update(self: TrackEvidence, frame_no, track_ids, scores, color, height, clear_view, accept):
    def blend(old: float, new: float) -> float:
        return new if np.isnan(old) else old + self.alpha * (new - old)

    for tid, s, c, h, clear in zip(track_ids.tolist(), scores.tolist(), color.tolist(), height.tolist(),
                                   clear_view.tolist()):
        rec = self.tracks.get(tid)
        if rec is None:
            rec = self.tracks[tid] = TrackRecord(first_seen=frame_no, last_seen=frame_no)
        rec.streak = (rec.streak + 1 if rec.last_seen == frame_no - 1 else 1) if s >= accept else 0
        rec.last_seen = frame_no
        if clear and not np.isnan(h):
            rec.height, rec.height_n = blend(rec.height, h), rec.height_n + 1
        if clear and not np.isnan(c):
            rec.color, rec.color_n = blend(rec.color, c), rec.color_n + 1
    if len(self.tracks) > 64:
        for t in [t for t, r in self.tracks.items() if r.last_seen < frame_no - self.forget_after]:
            del self.tracks[t]


def _stream(camera: CameraModel, shirt, seed: int) -> list[Observation]:
    return [Observation(f.color, f.depth if t % 7 else None, f.track_ids, f.boxes, stamp_ns=int(t * 33.3e6))
            for t, f in enumerate(Corridor(camera, shirt=shirt, frames=150, seed=seed))]


def _verdicts(cfg, camera: CameraModel, stream: list[Observation]) -> list[tuple]:
    ident = TargetIdentifier(cfg.identifier, camera)
    out = []
    for t, obs in enumerate(stream):
        v = ident.select(obs, track_id=1) if t == 0 else ident.update(obs)
        values = (getattr(v, f.name) for f in fields(v))  # arrays as their bytes, the rest as repr (NaN == NaN)
        out.append(tuple((x.dtype.str, x.tobytes()) if isinstance(x, np.ndarray) else repr(x) for x in values))
    return out


@pytest.mark.parametrize(("shirt", "seed"), [(BLUE, 1), (BLACK, 4)])
def test_the_compiled_frame_path_gives_the_reference_paths_verdicts(shirt, seed, monkeypatch):
    cfg = load_config(None, overrides=['identifier.mode="paper"'])
    camera = CameraModel.from_config(cfg.camera)
    stream = _stream(camera, shirt, seed)
    fast = _verdicts(cfg, camera, stream)
    monkeypatch.setattr(paper_model, "paper_look", _reference_paper_look)
    monkeypatch.setattr(HsvColorModel, "learn_bins", _reference_learn_bins)
    monkeypatch.setattr(OzaBoost, "learn_many", _reference_learn_many(OzaBoost.learn_many))
    monkeypatch.setattr(TrackEvidence, "update", _reference_evidence_update)
    slow = _verdicts(cfg, camera, stream)
    states = {v[0] for v in fast}
    assert states >= {"'tracking'", "'lost'"}  # the stream is decided both ways, not only followed
    assert [i for i, (a, b) in enumerate(zip(fast, slow)) if a != b] == []
