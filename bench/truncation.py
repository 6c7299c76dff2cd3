"""How often the real detector finds a person cut by the image's side, by the share of their width in view.

    python bench/truncation.py [--step 4] [--shares 0.1,0.2,...] [--sim N]

The oracle detector (simulator) must miss people cut at the image edge as the real one does, or a
sliver of the target at the edge would be "detected" where no real detector sees anyone. This
measures it on real images: every isolated TUD-Stadtmitte person that SSDLite finds in full view is
shifted sideways (grey fill) until only a share of their width is left inside the image's right (or
left) side; a detection counts when it overlaps the part in view at IoU ≥ 0.5. Recall is relative to
the same people in full view. It then fits the oracle's logistic (``oracle.side_cut_share_50``,
``oracle.side_cut_spread``) and prints it beside the configured one. ``--sim N`` measures the same on N
simulator frames per shipped corridor scenario (robot 2 m behind the target; the truth's visible boxes of
people wholly in view and unoccluded), so the oracle's calibration can be checked on the simulator's people too.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Iterable, Iterator

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.evaluation import box_iou  # noqa: E402
from common.config.perception import DetectorSection  # noqa: E402
from common.config.sim import OracleSection  # noqa: E402
from workstation_side.detection import make_detector  # noqa: E402
from workstation_side.detection.oracle import side_cut_recall  # noqa: E402
from bench.mot_metrics import read_mot  # noqa: E402

DATA = Path(os.environ.get("HEELER_DATA", REPO.parent / "shared" / "data"))
TUD = DATA / "tud_stadtmitte"
SHARES = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0)
GREY = 114          # the fill where the image had nothing (the detector's own letterbox grey)
EDGE_PX = 5         # a person this close to a side in the original frame is cut already
ISOLATED_IOU = 0.05  # people overlapping another more than this are left out (occlusion is another matter)
MATCH_IOU = 0.5


def cut_at_side(image: np.ndarray, box: np.ndarray, share: float, side: str) -> tuple[np.ndarray, np.ndarray]:
    """The image shifted so only ``share`` of the box's width is inside its ``side``; and the part in view."""
    width = image.shape[1]
    out = np.full_like(image, GREY)
    if side == "right":
        shift = int(round(width - (box[0] + share * (box[2] - box[0]))))
        out[:, shift:] = image[:, :width - shift]
        return out, np.array([box[0] + shift, box[1], width, box[3]])
    shift = int(round(box[2] - share * (box[2] - box[0])))
    out[:, :width - shift] = image[:, shift:]
    return out, np.array([0.0, box[1], box[2] - shift, box[3]])


def tud_frames(frames: range) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """TUD-Stadtmitte frames with their ground-truth boxes."""
    truth = read_mot(TUD / "gt.txt")
    for f in frames:
        yield cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg")), np.asarray(truth[f][1], dtype=np.float64).reshape(-1, 4)


def sim_frames(per_scenario: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Simulator frames (corridor scenarios, robot 2 m behind the target) with the visible boxes of the people
    wholly in view and unoccluded (others as boxes too, so isolation is judged against them)."""
    from bench.sim_detector import trail_frames
    from common.config import load_config

    cfg = load_config(None)
    for scenario in ("corridor_blue", "corridor_white", "corridor_black"):
        for f in trail_frames(cfg, scenario, 0, per_scenario, 2.0):
            whole = [p for p in f.truth.people if p.u_max > p.u_min and p.visibility > 0.95]
            rest = [p for p in f.truth.people if p.u_max > p.u_min and p.visibility <= 0.95]
            boxes = np.array([[p.u_min, p.v_min, p.u_max, p.v_max] for p in whole + rest]).reshape(-1, 4)
            yield f.color, boxes[:len(whole)], boxes[len(whole):]


def measure(detector, frames: Iterable[tuple], shares: tuple[float, ...]) -> tuple[np.ndarray, int]:
    """Recall per share (relative to full view) and the number of people it was measured on; ``frames`` yields
    (image, boxes to cut[, boxes of other people])."""
    hits, people = np.zeros(len(shares)), 0
    for image, boxes, *more in frames:
        everyone = np.concatenate([boxes, *more]) if more else boxes
        seen = detector.detect(image).boxes
        for j, box in enumerate(boxes):
            if box[0] < EDGE_PX or box[2] > image.shape[1] - EDGE_PX:
                continue
            others = np.delete(everyone, j, axis=0)
            if (len(others) and box_iou(box, others).max() > ISOLATED_IOU) or not len(seen) \
                    or box_iou(box, seen).max() < MATCH_IOU:
                continue
            for side in ("right", "left"):
                people += 1
                for k, share in enumerate(shares):
                    cut, part = cut_at_side(image, box, share, side)
                    found = detector.detect(cut).boxes
                    hits[k] += bool(len(found)) and box_iou(part, found).max() >= MATCH_IOU
    return hits / max(people, 1), people


def fit_logistic(shares: np.ndarray, recall: np.ndarray) -> tuple[float, float]:
    """Least-squares (share_50, spread) of recall = 1 / (1 + exp(-(share - share_50) / spread)), by grid."""
    best = (np.inf, 0.5, 0.1)
    for s50 in np.arange(0.2, 0.8, 0.005):
        for spread in np.arange(0.01, 0.3, 0.0025):
            err = float(np.sum((1.0 / (1.0 + np.exp(-(shares - s50) / spread)) - recall) ** 2))
            best = min(best, (err, s50, spread))
    return best[1], best[2]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=int, default=4, help="every STEP-th frame of the 179 (default 4)")
    parser.add_argument("--shares", type=lambda s: tuple(float(x) for x in s.split(",")), default=SHARES)
    parser.add_argument("--sim", type=int, default=0, metavar="N",
                        help="measure on N simulator frames per corridor scenario instead of TUD-Stadtmitte")
    args = parser.parse_args()
    if args.sim:
        frames, where = sim_frames(args.sim), "simulator frames (corridor scenarios, robot 2 m behind)"
    elif not (TUD / "gt.txt").is_file():
        print(f"{TUD} not found; set HEELER_DATA to the shared data folder")
        return 1
    else:
        frames, where = tud_frames(range(1, 180, args.step)), "TUD-Stadtmitte"
    recall, people = measure(make_detector(DetectorSection()), frames, args.shares)
    full = recall[-1] if args.shares[-1] == 1.0 else 1.0
    relative = recall / full if full > 0 else recall
    s50, spread = fit_logistic(np.array(args.shares), relative)
    cfg = OracleSection()
    fitted = OracleSection(side_cut_share_50=s50, side_cut_spread=spread)
    print(f"SSDLite on {where}: {people} cuts (isolated people found in full view, each cut at the right "
          f"and the left side)")
    print(f"{'share':>6} {'recall':>7} {'relative':>9} {'fitted':>7} {'config':>7}")
    for share, r, rel in zip(args.shares, recall, relative):
        print(f"{share:6.2f} {r:7.3f} {rel:9.3f} {side_cut_recall(share, fitted):7.3f} {side_cut_recall(share, cfg):7.3f}")
    print(f"fitted: side_cut_share_50 = {s50:.3f}, side_cut_spread = {spread:.4f}; configured: "
          f"{cfg.side_cut_share_50}, {cfg.side_cut_spread}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
