"""Detector and tracker benchmark: time per stage at 1 and 2 threads, and accuracy on TUD-Stadtmitte.

    python bench/detector.py [--frames 60] [--rounds 5] [--no-eval]

Timing: the packaged SSDLite model on real 640 x 480 street frames (TUD-Stadtmitte when
../shared/data is there, else the PCL corridor image or a synthetic frame), preprocessing,
onnxruntime inference and numpy postprocessing timed separately; 1 and 2 threads alternate
round by round so both see the same machine load. Accuracy: precision/recall at IoU 0.5 over
the 179 frames, and the tracker's ID switches / IDF1 on degraded ground truth and on the
detector's own boxes.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from common.config.perception import DetectorSection, TrackerSection  # noqa: E402
from workstation_side.detection import make_detector  # noqa: E402
from workstation_side.tracking import Tracker  # noqa: E402
from bench.mot_metrics import (  # noqa: E402
    degrade, detection_score, read_mot, track_sequence, tracking_score)

DATA = Path(os.environ.get("HEELER_DATA", REPO.parent / "shared" / "data"))
TUD = DATA / "tud_stadtmitte"
TUD_FRAMES = range(1, 180)


def load_frames(count: int) -> tuple[list[np.ndarray], str]:
    if (TUD / "frames").is_dir():
        return [cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg")) for f in range(1, count + 1)], "TUD-Stadtmitte"
    corridor = DATA / "pcl_five_people" / "rgb.png"
    if corridor.is_file():
        return [cv2.imread(str(corridor))] * count, "pcl_five_people (one frame repeated)"
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(count)], "synthetic noise"


def time_stages(detector, frames: list[np.ndarray]) -> np.ndarray:
    """(frames, 3) seconds for preprocess, infer, postprocess."""
    out = np.zeros((len(frames), 3))
    for i, image in enumerate(frames):
        t0 = time.perf_counter()
        tensor, geometry = detector.preprocess(image)
        t1 = time.perf_counter()
        raw = detector.infer(tensor)
        t2 = time.perf_counter()
        detector.postprocess(raw, geometry)
        out[i] = (t1 - t0, t2 - t1, time.perf_counter() - t2)
    return out


def bench_timing(frames: list[np.ndarray], rounds: int) -> None:
    detectors = {n: make_detector(DetectorSection(threads=n)) for n in (1, 2)}
    for det in detectors.values():
        time_stages(det, frames[:5])                     # warm-up
    samples: dict[int, list[np.ndarray]] = {1: [], 2: []}
    for _ in range(rounds):
        for n, det in detectors.items():
            samples[n].append(time_stages(det, frames))
    print(f"{'threads':>7} {'pre ms':>8} {'infer ms':>9} {'post ms':>8} {'total ms':>9} {'fps':>6} "
          f"{'(pre+post)/infer':>17}")
    medians = {}
    for n, runs in samples.items():
        ms = np.median(np.concatenate(runs), axis=0) * 1e3
        medians[n] = ms
        print(f"{n:>7} {ms[0]:8.2f} {ms[1]:9.2f} {ms[2]:8.2f} {ms.sum():9.2f} {1e3 / ms.sum():6.1f} "
              f"{(ms[0] + ms[2]) / ms[1]:16.1%}")
    print(f"inference speed-up 2 vs 1 thread: {medians[1][1] / medians[2][1]:.2f}x (medians over "
          f"{rounds} x {len(frames)} frames per setting)")


def bench_tracker(found: dict) -> None:
    tracker = Tracker(TrackerSection())
    t0 = time.perf_counter()
    for f in TUD_FRAMES:
        tracker.update(found[f])
    per_frame = (time.perf_counter() - t0) / len(TUD_FRAMES) * 1e3
    mean_dets = statistics.mean(len(found[f]) for f in TUD_FRAMES)
    print(f"tracker update: {per_frame:.3f} ms/frame at {mean_dets:.1f} detections/frame")


def bench_accuracy() -> None:
    truth = read_mot(TUD / "gt.txt")
    low = make_detector(DetectorSection(score_threshold=0.05))
    raw = {f: low.detect(cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg"))) for f in TUD_FRAMES}
    default = DetectorSection().score_threshold
    print(f"\ndetector on TUD-Stadtmitte, {len(TUD_FRAMES)} frames, {sum(len(truth[f][0]) for f in truth)} "
          f"truth boxes, IoU 0.5 (default threshold {default}):")
    print(f"{'threshold':>9} {'precision':>9} {'recall':>7} {'TP':>5} {'FP':>5} {'FN':>5}")
    for th in (0.2, 0.3, 0.4, 0.5, 0.6):
        s = detection_score(truth, {f: d.boxes[d.scores >= th] for f, d in raw.items()})
        mark = "  <- default" if th == default else ""
        print(f"{th:9.1f} {s.precision:9.3f} {s.recall:7.3f} {s.true_positives:5d} {s.false_positives:5d} "
              f"{s.false_negatives:5d}{mark}")
    detector = make_detector(DetectorSection())
    found = {f: detector.detect(cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg"))) for f in TUD_FRAMES}
    print("\ntracker (defaults) on TUD-Stadtmitte:")
    print(f"{'input':>38} {'ID sw':>6} {'IDF1':>6} {'IDP':>6} {'IDR':>6} {'MOTA':>6}")
    rows = [(f"truth, 10% dropped, 5% jitter, seed {s}", degrade(truth, drop=0.1, jitter=0.05, seed=s))
            for s in range(3)]
    rows.append(("detector boxes", found))
    for name, seen in rows:
        s = tracking_score(truth, track_sequence(Tracker(TrackerSection()), seen, TUD_FRAMES))
        print(f"{name:>38} {s.id_switches:6d} {s.idf1:6.3f} {s.idp:6.3f} {s.idr:6.3f} {s.mota:6.3f}")
    bench_tracker(found)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="frames per timing round")
    parser.add_argument("--rounds", type=int, default=5, help="timing rounds per thread count")
    parser.add_argument("--no-eval", action="store_true", help="timing only")
    args = parser.parse_args()
    frames, source = load_frames(args.frames)
    print(f"SSDLite person detector, {frames[0].shape[1]}x{frames[0].shape[0]} frames from {source}, "
          f"{os.cpu_count()} CPUs")
    bench_timing(frames, args.rounds)
    if not args.no_eval:
        if (TUD / "gt.txt").is_file():
            bench_accuracy()
        else:
            print(f"\n(no accuracy figures: {TUD} not found; set HEELER_DATA)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
