"""Real street data (TUD-Stadtmitte): ground-truth boxes as detections, their ids as track ids, no depth.

For every person visible in at least 30 frames: select them at their first frame, then measure the
share of the frames they are visible in for which the identifier's target is them, in both modes.
Measured with the default config: 1.000 for each of the 9 such ids in either (docs/identifier.md); the
floor leaves room for a different but reasonable decision on a frame or two.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_path

from common.camera import CameraModel
from common.config import load_config
from workstation_side.identifier import Observation, TargetIdentifier

FLOOR_PER_ID = 0.95
FLOOR_MEAN = 0.98


def load_sequence():
    import cv2

    root = data_path("tud_stadtmitte")
    gt = np.loadtxt(root / "gt.txt", delimiter=",")
    frames = {}
    for f in np.unique(gt[:, 0]).astype(int):
        rows = gt[gt[:, 0] == f]
        boxes = np.stack([rows[:, 2], rows[:, 3], rows[:, 2] + rows[:, 4], rows[:, 3] + rows[:, 5]], axis=1)
        image = cv2.imread(str(root / "frames" / f"{f:06d}.jpg"))
        assert image is not None and image.shape == (480, 640, 3)
        frames[f] = (image, rows[:, 1].astype(int), boxes)
    return frames


def follow(frames, person: int, cfg) -> tuple[float, int]:
    """(share of the person's visible frames in which they are the target, frames with someone else)."""
    camera = CameraModel.from_config(cfg.camera)
    ident = TargetIdentifier(cfg.identifier, camera)
    order = sorted(frames)
    first = next(f for f in order if person in frames[f][1])
    hits = visible = others = 0
    for f in order[order.index(first):]:
        image, ids, boxes = frames[f]
        obs = Observation(image, None, ids, boxes)
        v = ident.select(obs, track_id=person) if f == first else ident.update(obs)
        if person in ids:
            visible += 1
            hits += v.target_track_id == person
        others += v.target_track_id not in (None, person)
    return hits / visible, others


@pytest.mark.parametrize("mode", ["identity", "paper"])
def test_identifier_follows_each_person_of_tud_stadtmitte(mode: str):
    frames = load_sequence()
    counts: dict[int, int] = {}
    for _, ids, _ in frames.values():
        for i in ids.tolist():
            counts[i] = counts.get(i, 0) + 1
    people = sorted(i for i, n in counts.items() if n >= 30)
    assert len(people) == 9
    cfg = load_config(None, overrides=[f'identifier.mode="{mode}"'])
    shares = {p: follow(frames, p, cfg)[0] for p in people}
    assert min(shares.values()) >= FLOOR_PER_ID, shares
    assert np.mean(list(shares.values())) >= FLOOR_MEAN, shares
