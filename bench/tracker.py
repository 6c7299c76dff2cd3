"""Tracker benchmark: the image and the floor tracker side by side, the appearance descriptor's separation,
and the per-frame cost of descriptor + tracker against the old per-box code.

    python bench/tracker.py [--sections tud,sim,descriptor,cost] [--scenarios a,b] [--seeds 1,2] [--seconds S]

* **tud** — MOT metrics (ID switches, IDF1, MOTA) on TUD-Stadtmitte's 179 real frames with the packaged
  detector's boxes. A static camera without depth: the floor tracker runs on its fallback cues (foot point,
  head top) through the camera of ``calib.xml``. Also with the coasting tracks' predicted boxes counted.
* **sim** — the same metrics on simulator runs in lockstep (oracle detector, truth ids), the robot placed
  behind the target on its path each frame (``robot_side/sim/rig.py``'s TrailRig) so both trackers see the
  very same frames, turns included; truth = the people a detector could see.
* **descriptor** — how well the appearance distance separates same-id from different-id pairs on
  TUD-Stadtmitte's ground-truth boxes: ROC AUC, among the dark-clad ids too, and rank-1.
* **cost** — CPU time per frame of box depths + descriptor + tracker at 5 and 10 people, against the old
  code (per-box depth medians, per-box colour resizing, the image tracker), measured interleaved.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.mot_metrics import Frames, read_mot, track_sequence, tracking_score  # noqa: E402
from common.camera import CameraModel  # noqa: E402
from common.config import HeelerConfig, load_config  # noqa: E402
from workstation_side.appearance import AppearanceDistance, AppearanceExtractor, Descriptors, HsvBinning  # noqa: E402
from workstation_side.appearance.sampling import resized_pixels  # noqa: E402
from workstation_side.detection.types import Detections  # noqa: E402
from workstation_side.track.calibration import tsai_camera_settings  # noqa: E402
from workstation_side.tracking import FloorTracker, FrameContext, Tracker  # noqa: E402

DATA = Path(os.environ.get("HEELER_DATA", REPO.parent / "shared" / "data"))
TUD = DATA / "tud_stadtmitte"
TUD_FRAMES = range(1, 180)
TUD_PERIOD_NS = 40_000_000  # 25 fps


# -- TUD-Stadtmitte ---------------------------------------------------------------------------------------
def tud_camera(calib: Path = TUD / "calib.xml") -> CameraModel:
    """The camera of TUD-Stadtmitte's Tsai calibration file, as ``heeler track`` reads it (radial distortion ignored)."""
    cam = dataclasses.replace(load_config(None).camera, width=640, height=480, **tsai_camera_settings(calib))
    return CameraModel.from_config(cam)


def tud_images() -> dict[int, np.ndarray]:
    return {f: cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg")) for f in TUD_FRAMES}


def tud_detections(images: dict[int, np.ndarray]) -> dict[int, Detections]:
    from common.config.perception import DetectorSection
    from workstation_side.detection import make_detector

    detector = make_detector(DetectorSection())
    return {f: detector.detect(img) for f, img in images.items()}


def tud_floor_tracker(cfg: HeelerConfig) -> FloorTracker:
    return FloorTracker(cfg.tracker, tud_camera(), cfg.appearance, AppearanceExtractor.from_config(cfg),
                        frame_period_s=TUD_PERIOD_NS / 1e9)


def tud_context(images: dict[int, np.ndarray]) -> Callable[[int], FrameContext]:
    return lambda f: FrameContext(f * TUD_PERIOD_NS, color=images[f])


def score_row(name: str, truth: Frames, tracks: Any) -> str:
    """A table row; ``tracks`` is the tracks (Frames) or their score already computed."""
    s = tracks if hasattr(tracks, "idf1") else tracking_score(truth, tracks)
    return f"{name:>44} {s.id_switches:6d} {s.idf1:6.3f} {s.idp:6.3f} {s.idr:6.3f} {s.mota:6.3f}"


HEADER = f"{'':>44} {'ID sw':>6} {'IDF1':>6} {'IDP':>6} {'IDR':>6} {'MOTA':>6}"


def bench_tud(cfg: HeelerConfig) -> None:
    truth = read_mot(TUD / "gt.txt")
    images = tud_images()
    found = tud_detections(images)
    print(f"\nTUD-Stadtmitte, {len(TUD_FRAMES)} frames, packaged detector's boxes:")
    print(HEADER)
    for coast in (0, 5):
        label = "seen" if coast == 0 else f"+ predicted boxes unseen <= {coast} frames"
        print(score_row(f"image tracker, {label}", truth,
                        track_sequence(Tracker(cfg.tracker), found, TUD_FRAMES, coasting_frames=coast)))
        print(score_row(f"floor tracker, {label}", truth,
                        track_sequence(tud_floor_tracker(cfg), found, TUD_FRAMES, context=tud_context(images),
                                       coasting_frames=coast)))
    print(score_row("floor tracker without colour, seen", truth,
                    track_sequence(tud_floor_tracker(cfg), found, TUD_FRAMES,
                                   context=lambda f: FrameContext(f * TUD_PERIOD_NS))))


# -- the simulator ----------------------------------------------------------------------------------------
class SimRun:
    """One TrailRig lockstep run's frames as the trackers see them: per frame the truth (the people a detector
    could see), the oracle's detections, stamp, colour, depth and odometry pose. Rendered once and replayed to
    each tracker (the rig does not depend on the tracker, so both see the very same frames); with ``cache`` the
    images are kept on disk (``.npy`` memory maps) and a second bench run on the same scenario skips rendering.
    """

    def __init__(self, overrides: list[str], scenario: str, seed: int, seconds: float, cache: Path | None) -> None:
        self.key = f"{scenario}-{seed}-{seconds:g}-" + "-".join(o for o in overrides if o.startswith(("sim.", "oracle.", "camera.")))
        self.overrides, self.scenario, self.seed, self.seconds = overrides, scenario, seed, seconds
        self.cfg = load_config(None, overrides=[*overrides, f'sim.scenario="{scenario}"', f"sim.seed={seed}"])
        self.cache = None if cache is None else cache / "".join(c if c.isalnum() or c in "-._" else "_" for c in self.key)
        if self.cache is not None and (self.cache / "small.npz").is_file():
            self._load()
        else:
            self._render()

    def _render(self) -> None:
        from bench.evaluation import detectable
        from bench.lockstep import LockstepRunner
        from common import keys
        from common.floor import OdometryBuffer
        from common.frames import FRAME
        from robot_side.sim.rig import TrailRig
        from workstation_side.detection.oracle import OracleDetector

        runner = LockstepRunner(self.cfg)
        rig = TrailRig(runner.world)
        odometry = OdometryBuffer()
        runner.bus.tap(keys.ODOM, odometry.add_message)
        runner.bus.tap(FRAME, lambda _: None)           # someone takes the images: the runner renders them
        cam = self.cfg.camera
        detector = OracleDetector(self.cfg.oracle, width=cam.width, height=cam.height)
        self.frames: list[int] = []
        self.truth: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.detections: list[Detections] = []
        self.stamps: list[int] = []
        self.poses: list[tuple[float, float, float] | None] = []
        colors, depths = [], []
        rig.place()
        limit = min(self.seconds, runner.world.scenario.spec.duration_s)
        while runner.sim_s < limit:
            f = runner.step()
            people = [p for p in f.truth.people if detectable(p, self.cfg.oracle, width=cam.width)]
            self.frames.append(f.frame)
            self.truth[f.frame] = (np.array([p.id for p in people], dtype=int),
                                   np.array([[p.u_min, p.v_min, p.u_max, p.v_max] for p in people],
                                            dtype=np.float64).reshape(-1, 4))
            self.detections.append(detector.detect(f.truth))
            self.stamps.append(f.stamp_ns)
            pose = odometry.pose_at(f.stamp_ns)
            self.poses.append(None if pose is None else (pose.x, pose.y, pose.yaw))
            colors.append(f.color)
            depths.append(f.depth_mm)
            rig.place()
        self.colors, self.depths = np.stack(colors), np.stack(depths)
        if self.cache is not None:
            self._save()

    def _save(self) -> None:
        assert self.cache is not None
        self.cache.mkdir(parents=True, exist_ok=True)
        np.save(self.cache / "color.npy", self.colors)
        np.save(self.cache / "depth.npy", self.depths)
        counts = [len(d) for d in self.detections]
        truth_counts = [len(self.truth[f][0]) for f in self.frames]
        np.savez(self.cache / "small.npz", frames=np.array(self.frames), stamps=np.array(self.stamps, dtype=np.int64),
                 poses=np.array([p if p is not None else (np.nan,) * 3 for p in self.poses]),
                 counts=np.array(counts), boxes=np.concatenate([d.boxes for d in self.detections]).reshape(-1, 4),
                 scores=np.concatenate([d.scores for d in self.detections]),
                 ids=np.concatenate([d.truth_ids if d.truth_ids is not None else np.full(len(d), -1) for d in self.detections]),
                 truth_counts=np.array(truth_counts),
                 truth_ids=np.concatenate([self.truth[f][0] for f in self.frames]),
                 truth_boxes=np.concatenate([self.truth[f][1] for f in self.frames]).reshape(-1, 4))

    def _load(self) -> None:
        assert self.cache is not None
        z = np.load(self.cache / "small.npz")
        self.colors = np.load(self.cache / "color.npy", mmap_mode="r")
        self.depths = np.load(self.cache / "depth.npy", mmap_mode="r")
        self.frames = [int(f) for f in z["frames"]]
        self.stamps = [int(s) for s in z["stamps"]]
        self.poses = [None if np.isnan(p).any() else tuple(float(v) for v in p) for p in z["poses"]]
        cuts = np.cumsum(np.concatenate([[0], z["counts"]]))
        self.detections = [Detections(z["boxes"][a:b], z["scores"][a:b], z["ids"][a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
        tc = np.cumsum(np.concatenate([[0], z["truth_counts"]]))
        self.truth = {f: (z["truth_ids"][a:b], z["truth_boxes"][a:b]) for f, a, b in zip(self.frames, tc[:-1], tc[1:])}

    def track(self, kind: str) -> Frames:
        """The confirmed visible tracks of tracker ``kind`` on these frames."""
        from common.floor import Pose2D

        run_cfg = load_config(None, overrides=[*self.overrides, f'sim.scenario="{self.scenario}"',
                                               f"sim.seed={self.seed}", f'tracker.kind="{kind}"'])
        tracker: Any = FloorTracker.from_config(run_cfg) if kind == "floor" else Tracker(run_cfg.tracker)
        tracks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for k, frame in enumerate(self.frames):
            pose = self.poses[k]
            ctx = FrameContext(self.stamps[k], np.asarray(self.colors[k]), np.asarray(self.depths[k]),
                               None if pose is None else Pose2D(*pose))
            seen = [t for t in tracker.update(self.detections[k], ctx) if t.confirmed and t.visible]
            tracks[frame] = (np.array([t.track_id for t in seen], dtype=int),
                             np.array([t.box for t in seen], dtype=np.float64).reshape(-1, 4))
        return tracks


def bench_sim(overrides: list[str], scenarios: list[str], seeds: list[int], seconds: float,
              cache: Path | None = None) -> None:
    print(f"\nsimulator, TrailRig 1.4 m behind the target, oracle detector, first {seconds:.0f} s:")
    print(HEADER)
    totals = {kind: [0, 0.0, 0] for kind in ("image", "floor")}
    for scenario in scenarios:
        for seed in seeds:
            run = SimRun(overrides, scenario, seed, seconds, cache)
            for kind in ("image", "floor"):
                s = tracking_score(run.truth, run.track(kind))
                totals[kind][0] += s.id_switches
                totals[kind][1] += s.idf1
                totals[kind][2] += 1
                print(score_row(f"{scenario} seed {seed}, {kind}", run.truth, s), flush=True)
            del run
    for kind, (switches, idf1, n) in totals.items():
        if n:
            print(f"{f'all {n} runs, {kind}: switches, mean IDF1':>44} {switches:6d} {idf1 / n:6.3f}")


# -- the descriptor -----------------------------------------------------------------------------------------
def roc_auc(positive: np.ndarray, negative: np.ndarray) -> float:
    """P(a positive pair's distance < a negative pair's), ties halved (Mann-Whitney U)."""
    pos, neg = positive[np.isfinite(positive)], negative[np.isfinite(negative)]
    values = np.concatenate([pos, neg])
    order = values.argsort(kind="stable")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(1, len(values) + 1)
    for v in np.unique(values):                         # average ranks of ties
        tie = values == v
        if tie.sum() > 1:
            ranks[tie] = ranks[tie].mean()
    u = ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2.0
    return 1.0 - u / (len(pos) * len(neg))


def bench_descriptor(cfg: HeelerConfig, *, step: int = 3, min_gap: int = 15) -> None:
    truth = read_mot(TUD / "gt.txt")
    extractor, distance = AppearanceExtractor.from_config(cfg), AppearanceDistance(cfg.appearance)
    ids, frames, items = [], [], []
    for f in TUD_FRAMES[::step]:
        tid, boxes = truth[f]
        d = extractor.describe(cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg")), boxes, nearness=boxes[:, 3])
        for k in range(len(tid)):
            ids.append(int(tid[k]))
            frames.append(f)
            items.append(d[k])
    ids_a, fr = np.array(ids), np.array(frames)
    m = distance.matrix(Descriptors.stack(items), Descriptors.stack(items))
    same = ids_a[:, None] == ids_a[None, :]
    apart = np.abs(fr[:, None] - fr[None, :]) >= min_gap
    upper = np.triu(np.ones_like(same), 1).astype(bool)
    value_bins = slice(cfg.appearance.hue_bins, cfg.appearance.hue_bins + cfg.appearance.value_bins // 3)
    dark_ids = [i for i in np.unique(ids_a)
                if Descriptors.stack([items[k] for k in np.flatnonzero(ids_a == i)]).hist[:, 1, value_bins].sum(1).mean() > 0.5]
    dark = np.isin(ids_a, dark_ids)
    both_dark = dark[:, None] & dark[None, :]
    print(f"\nappearance descriptor on TUD-Stadtmitte ground truth (every {step}rd frame, {len(ids)} boxes; same id "
          f">= {min_gap} frames apart vs different ids; dark-clad ids {sorted(int(i) for i in dark_ids)}):")
    print(f"  ROC AUC all ids   {roc_auc(m[upper & same & apart], m[upper & ~same]):.3f}")
    print(f"  ROC AUC dark ids  {roc_auc(m[upper & same & apart & both_dark], m[upper & ~same & both_dark]):.3f}")
    hits = queries = 0
    for q in range(len(ids_a)):
        gallery = np.flatnonzero(apart[q] & np.isfinite(m[q]))
        if not (ids_a[gallery] == ids_a[q]).any():
            continue
        queries += 1
        hits += int(ids_a[gallery[np.argmin(m[q, gallery])]] == ids_a[q])
    print(f"  rank-1            {hits / queries:.3f} ({queries} queries, gallery: every box >= {min_gap} frames away)")
    q = (0.1, 0.5, 0.9)
    print(f"  distance quantiles {q}: same {np.round(np.nanquantile(m[upper & same & apart], q), 3)}, "
          f"different {np.round(np.nanquantile(m[upper & ~same], q), 3)}")


# -- cost ---------------------------------------------------------------------------------------------------
def old_box_depth_m(depth_mm: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """The per-box depth of before issue 18 (np.partition per box), kept here as the baseline."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    h, w = depth_mm.shape[:2]
    out = np.zeros(len(b))
    for i, (u0, v0, u1, v1) in enumerate(b.tolist()):
        bw, bh = u1 - u0, v1 - v0
        x0, x1 = min(max(math.floor(u0 + 0.35 * bw), 0), w), min(max(math.ceil(u0 + 0.65 * bw), 0), w)
        y0, y1 = min(max(math.floor(v0 + 0.15 * bh), 0), h), min(max(math.ceil(v0 + 0.55 * bh), 0), h)
        if x1 <= x0 or y1 <= y0:
            continue
        roi = depth_mm[y0:y1, x0:x1]
        vals = roi[(roi >= 150) & (roi <= 12000)]
        if vals.size == 0 or vals.size < 0.1 * roi.size:
            continue
        first = _partition_median(vals)
        near = vals[np.abs(vals.astype(np.float64) - first) <= 300.0]
        if near.size:
            out[i] = _partition_median(near) / 1000.0
    return out


def _partition_median(v: np.ndarray) -> float:
    """The old code's median by np.partition (np.median's overhead is about 10x this)."""
    half = v.size // 2
    if v.size % 2:
        return float(np.partition(v, half)[half])
    part = np.partition(v, (half - 1, half))
    return (float(part[half - 1]) + float(part[half])) / 2.0


def cost_scene(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, list[Detections]]:
    """A 640x480 frame (the PCL corridor image when there is one) with depth, and 30 frames of n walking boxes."""
    rng = np.random.default_rng(seed)
    rgb = DATA / "pcl_five_people" / "rgb.png"
    color = cv2.imread(str(rgb)) if rgb.is_file() else rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    depth = rng.integers(1500, 5000, (480, 640)).astype(np.uint16)
    frames = []
    for k in range(30):
        cx = 40.0 + (560.0 / max(n - 1, 1)) * np.arange(n) + 2.0 * k
        top = 120.0 + 10.0 * (np.arange(n) % 3)
        boxes = np.stack([cx - 40, top, cx + 40, top + 260.0], axis=1) + rng.normal(0, 2, (n, 4))
        frames.append(Detections(boxes, np.full(n, 0.9)))
    return color, depth, frames


def bench_cost(cfg: HeelerConfig, rounds: int) -> None:
    from workstation_side.identifier.color import HsvColorModel

    print(f"\nper-frame CPU time, medians of {rounds} interleaved rounds of 30 frames (thread_time):")
    print(f"{'people':>6} {'old depth+colour+tracker':>26} {'new depth+descriptor+floor tracker':>36} {'ratio':>6}"
          f" | {'depth old/new':>14} {'colour/descriptor':>18} {'colour per box/gathered':>24}")
    stride = cfg.identifier.depth_stride
    parts_line: list[str] = []
    for n in (5, 10):
        color, depth, frames = cost_scene(n)
        model = HsvColorModel.from_config(cfg.identifier)
        extractor = AppearanceExtractor.from_config(cfg)
        binning = HsvBinning.of(cfg.identifier)
        from common.camera import box_depth_m, box_depths_m

        geometry = FloorTracker.from_config(cfg).geometry
        own = [box_depths_m(depth, d.boxes) for d in frames]
        cues = [geometry.measure(d.boxes, z.patch, own_depth_m=z.own) for d, z in zip(frames, own)]
        def old() -> None:
            tracker = Tracker(cfg.tracker)
            for d in frames:
                old_box_depth_m(depth[::stride, ::stride], d.boxes / stride)
                model.bins(color, d.boxes)
                tracker.update(d)

        def new() -> None:
            tracker = FloorTracker.from_config(cfg)
            for k, d in enumerate(frames):
                tracker.update(d, FrameContext(k * 33_000_000, color, depth))

        parts = {
            "depth_old": lambda: [old_box_depth_m(depth[::stride, ::stride], d.boxes / stride) for d in frames],
            "depth_new": lambda: [box_depth_m(depth[::stride, ::stride], d.boxes / stride) for d in frames],
            "colour_old": lambda: [model.bins(color, d.boxes) for d in frames],
            "descriptor_new": lambda: [extractor.describe(color, d.boxes) for d in frames],
            "colour_gathered": lambda: [binning.of_bgr(resized_pixels(color, model.roi_boxes(d.boxes), model.roi_size)[0])
                                        for d in frames],
            # the new update's parts, as it calls them
            "part_depths": lambda: [box_depths_m(depth, d.boxes) for d in frames],
            "part_cues": lambda: [geometry.measure(d.boxes, z.patch, own_depth_m=z.own) for d, z in zip(frames, own)],
            "part_descriptors": lambda: [extractor.describe(color, d.boxes, hidden_by=m.hides, heights_m=m.height_m)
                                         for d, m in zip(frames, cues)],
        }
        times: dict[str, list[float]] = {k: [] for k in ("old", "new", *parts)}
        for _ in range(rounds):
            for name, fn in (("old", old), ("new", new), *parts.items()):
                t0 = time.thread_time()
                fn()
                times[name].append((time.thread_time() - t0) / len(frames) * 1e3)
        med = {k: float(np.median(v)) for k, v in times.items()}
        print(f"{n:>6} {med['old']:23.2f} ms {med['new']:33.2f} ms {med['old'] / med['new']:6.2f}"
              f" | {med['depth_old'] / med['depth_new']:14.2f} {med['colour_old'] / med['descriptor_new']:18.2f}"
              f" {med['colour_old'] / med['colour_gathered']:24.2f}")
        rest = med["new"] - med["part_depths"] - med["part_cues"] - med["part_descriptors"]
        parts_line.append(f"{n:>6}   depths (patch + own) {med['part_depths']:.2f} ms, floor cues {med['part_cues']:.2f} ms, "
                          f"descriptors {med['part_descriptors']:.2f} ms, association, filters and snapshots {rest:.2f} ms")
    print("(new = the floor tracker's whole update: depth, floor positions, descriptors and association; "
          "old = per-box depth medians, the identifier's per-box colour resizing and the image tracker; "
          "colour gathered = the identifier's colour bins, exactly, from one gather and one LUT pass)")
    print("the new update's parts (the same calls on the same frames, timed apart; the rest by difference):")
    print("\n".join(parts_line))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections", default="tud,sim,descriptor,cost")
    parser.add_argument("--scenarios", default="corridor_blue,target_hidden_2s,pass_between_two")
    parser.add_argument("--seeds", default="1")
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per sim run")
    parser.add_argument("--rounds", type=int, default=7, help="cost rounds")
    parser.add_argument("--set", action="append", default=[], help="config override KEY=VALUE (repeatable)")
    parser.add_argument("--cache", type=Path, default=None,
                        help="keep the sim runs' frames here (about 1.4 GB per 30 s run) and replay them next time")
    args = parser.parse_args()
    cfg = load_config(None, overrides=args.set)
    sections = args.sections.split(",")
    have_tud = (TUD / "gt.txt").is_file()
    if "tud" in sections:
        bench_tud(cfg) if have_tud else print(f"(no TUD figures: {TUD} not found; set HEELER_DATA)")
    if "sim" in sections:
        bench_sim(args.set, args.scenarios.split(","), [int(s) for s in args.seeds.split(",")], args.seconds, args.cache)
    if "descriptor" in sections:
        bench_descriptor(cfg) if have_tud else print(f"(no descriptor figures: {TUD} not found)")
    if "cost" in sections:
        bench_cost(cfg, args.rounds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
