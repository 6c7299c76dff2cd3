"""The packaged person detector on simulator frames: precision and recall against the truth, and the oracle beside it.

    python bench/sim_detector.py [--frames 40] [--seeds 0] [--scenarios a,b,...] [--trail 2.0]
                                 [--picture docs/sim_detector_boxes.jpg] [--fit] [--json OUT]

Every shipped scenario (or ``--scenarios``) is rendered with the robot trailing the target by
``--trail`` metres (the scripted TrailRig, as a follower sees it), at ``--frames`` moments over the
target's walk, for each seed. On each frame the packaged SSDLite (default ``[detector]``) runs on the
colour image and the oracle detector (``[oracle]``) on the frame's truth. A detection is matched one to
one to the truth's visible boxes at IoU ≥ 0.5. The people counted are those the evaluator counts as
detectable (bench.evaluation.detectable) within ``--max-distance`` (6 m); a detection of a person not
counted (too far, too hidden, a sliver at the side) is neither right nor wrong; any other is a false
positive. Recall and precision are printed overall, per scenario, by distance band and by visible share,
for both detectors side by side, so the oracle's miss model can be checked against the real detector's.

``--fit`` re-fits the oracle's miss model to the detector's hits and misses on these frames (maximum
likelihood over the oracle's own form: miss_rate + miss_occlusion·(1 − unoccluded)² + miss_per_m·(d − ref)⁺
+ border_miss·truncated, times the side-cut recall calibrated on TUD by bench/truncation.py), and its box
jitter and false-positive rate, and prints the values with the oracle's recall under them.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Iterator, Sequence

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.evaluation import box_iou, detectable  # noqa: E402
from common.config import HeelerConfig, load_config  # noqa: E402
from common.config.sim import OracleSection  # noqa: E402
from robot_side.sim.rig import TrailRig  # noqa: E402
from robot_side.sim.scenario import scenario_names  # noqa: E402
from robot_side.sim.world import SimFrame, SimWorld  # noqa: E402
from workstation_side.detection import make_detector  # noqa: E402
from workstation_side.detection.oracle import OracleDetector, side_cut_recall, width_share  # noqa: E402

MATCH_IOU = 0.5
DISTANCE_BANDS = ((0.0, 2.0), (2.0, 3.0), (3.0, 4.0), (4.0, 6.0))
SHARE_BANDS = ((0.0, 0.5), (0.5, 0.8), (0.8, 1.01))


@dataclass
class Person:
    """One person in one frame, as judged for one detector."""

    scenario: str
    seed: int
    frame: int
    distance_m: float
    unoccluded: float
    in_image: float
    width_share: float
    truncated: bool
    counted: bool
    detectable: bool
    found: bool = False
    score: float = 0.0
    edge_error: tuple[float, float, float, float] | None = None  # (det - truth) / truth height per edge


@dataclass
class Tally:
    """Hits and misses of one detector over the frames."""

    people: list[Person] = field(default_factory=list)
    false_positives: int = 0
    frames: int = 0

    def counted(self) -> list[Person]:
        return [p for p in self.people if p.counted]

    @property
    def true_positives(self) -> int:
        return sum(p.found for p in self.counted())

    @property
    def recall(self) -> float:
        c = self.counted()
        return self.true_positives / len(c) if c else float("nan")

    @property
    def precision(self) -> float:
        tp = self.true_positives
        return tp / (tp + self.false_positives) if tp + self.false_positives else float("nan")


def trail_frames(cfg: HeelerConfig, scenario: str, seed: int, frames: int, trail_m: float) -> Iterator[SimFrame]:
    """``frames`` frames spread over the target's walk, the robot ``trail_m`` behind the target."""
    world = SimWorld.from_config(cfg, scenario=scenario, seed=seed)
    rig = TrailRig(world, distance_m=trail_m)
    walk = world.walks[world.scenario.target_index]
    start = min(1.0, walk.end_s)
    for t in np.linspace(start, walk.end_s, frames):
        world.advance(float(t) - world.time_s)
        rig.place()
        yield world.render(int(t * 1e9))


def truncated_like_oracle(p: Any, oracle: OracleSection, height: int) -> bool:
    """The oracle's 'truncated' rule: cut at the top, or cut at the bottom with under half of the person in view."""
    return p.v_min <= oracle.border_px or (p.v_max >= height - oracle.border_px and p.in_image < 0.5)


def judge(truth: Any, boxes: np.ndarray, cfg: HeelerConfig, scenario: str, seed: int, max_distance_m: float,
          tally: Tally) -> None:
    """Match ``boxes`` to the truth's visible people one to one (greedy on IoU) and add them to ``tally``."""
    width, height = cfg.camera.width, cfg.camera.height
    visible = [p for p in truth.people if p.u_max > p.u_min]
    tb = np.array([[p.u_min, p.v_min, p.u_max, p.v_max] for p in visible], dtype=np.float64).reshape(-1, 4)
    pairs = []
    for j, b in enumerate(boxes):
        if len(tb):
            iou = box_iou(np.asarray(b, dtype=np.float64), tb)
            pairs += [(float(iou[i]), j, i) for i in np.flatnonzero(iou >= MATCH_IOU)]
    used_det, match = set(), {}
    for _, j, i in sorted(pairs, reverse=True):
        if j not in used_det and i not in match:
            used_det.add(j)
            match[i] = j
    people = []
    for i, p in enumerate(visible):
        can = detectable(p, cfg.oracle, width=width)
        person = Person(scenario, seed, int(truth.frame), float(p.distance_m),
                        p.visibility / p.in_image if p.in_image > 0 else 0.0, float(p.in_image),
                        width_share(p, width), truncated_like_oracle(p, cfg.oracle, height),
                        can and p.distance_m <= max_distance_m, can)
        if i in match:
            b, h = np.asarray(boxes[match[i]], dtype=np.float64), max(tb[i, 3] - tb[i, 1], 1.0)
            person.found = True
            person.edge_error = tuple(float(x) for x in (b - tb[i]) / h)
        people.append(person)
    tally.people += people
    tally.false_positives += sum(1 for j in range(len(boxes)) if j not in used_det)
    tally.frames += 1


def band_rows(tallies: dict[str, Tally], key: str, bands: Sequence[tuple[float, float]]) -> list[list[str]]:
    rows = []
    for lo, hi in bands:
        row = [f"{lo:g}–{hi:g}" if hi < 1.01 or key == "distance_m" else f"{lo:g}–1"]
        for t in tallies.values():
            sel = [p for p in t.counted() if lo <= getattr(p, key) < hi]
            row.append(f"{sum(p.found for p in sel) / len(sel):.3f} ({len(sel)})" if sel else "–")
        rows.append(row)
    return rows


def print_table(title: str, names: Sequence[str], rows: list[list[str]]) -> None:
    print(f"\n{title}")
    widths = [max(len(r[i]) for r in rows + [[""] + list(names)]) for i in range(len(names) + 1)]
    header = [""] + list(names)
    print("  ".join(h.rjust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths)))


# miss_rate, miss_occlusion, miss_per_m, border_miss, distance_ref_m, miss_near_per_m, near_ref_m: as the config allows
FIT_BOUNDS = ((0.0, 1.0), (0.0, 4.0), (0.0, 1.0), (0.0, 1.0), (0.0, 9.0), (0.0, 1.0), (0.0, 4.0))


def miss_model(params: np.ndarray, people: list[Person], base: OracleSection) -> np.ndarray:
    """The oracle's probability of finding each person under ``params`` (as FIT_BOUNDS names them)."""
    rate, occ, per_m, border, ref, near_per_m, near_ref = params
    u = np.array([p.unoccluded for p in people])
    d = np.array([p.distance_m for p in people])
    far, near = np.maximum(0.0, d - ref), np.maximum(0.0, near_ref - d)
    trunc = np.array([p.truncated for p in people], dtype=float)
    p_miss = np.clip(rate + occ * (1.0 - u) ** 2 + per_m * far + near_per_m * near + border * trunc, 0.0, 1.0)
    side = np.array([side_cut_recall(p.width_share, base) for p in people])
    return (1.0 - p_miss) * side


def fit_oracle(tally: Tally, base: OracleSection) -> OracleSection:
    """The oracle's miss model, jitter and false-positive rate fitted to a detector's tally (maximum likelihood)."""
    from scipy.optimize import minimize

    people = [p for p in tally.people if p.detectable]
    found = np.array([p.found for p in people], dtype=float)

    def nll(x: np.ndarray) -> float:
        q = np.clip(miss_model(x, people, base), 1e-4, 1 - 1e-4)
        return float(-(found * np.log(q) + (1 - found) * np.log(1 - q)).sum())

    best = None
    for ref in (3.0, 4.0, 5.0, 6.0):  # the likelihood is not convex in the reference distances: start from several
        for near_ref in (1.5, 2.0, 2.5):
            x0 = np.array([base.miss_rate, base.miss_occlusion, base.miss_per_m, base.border_miss, ref,
                           base.miss_near_per_m, near_ref])
            res = minimize(nll, x0, method="L-BFGS-B", bounds=FIT_BOUNDS)
            best = res if best is None or res.fun < best.fun else best
    res = best
    errors = np.array([p.edge_error for p in people if p.edge_error is not None])
    jitter = float(np.clip(errors.std(), 0.0, 0.5)) if len(errors) > 10 else base.jitter
    fp_rate = tally.false_positives / max(tally.frames, 1)
    rate, occ, per_m, border, ref, near_per_m, near_ref = (float(round(v, 4)) for v in res.x)
    return replace(base, miss_rate=rate, miss_occlusion=occ, miss_per_m=per_m, border_miss=border, distance_ref_m=ref,
                   miss_near_per_m=near_per_m, near_ref_m=near_ref,
                   jitter=round(jitter, 4), false_positive_rate=round(min(fp_rate, 5.0), 4))


def draw(frame: SimFrame, boxes: np.ndarray, scores: np.ndarray, cfg: HeelerConfig, max_distance_m: float) -> np.ndarray:
    """The colour frame with the counted truth boxes (green) and the detector's boxes with scores (red)."""
    img = frame.color.copy()
    for p in frame.truth.people:
        if p.u_max > p.u_min and detectable(p, cfg.oracle, width=cfg.camera.width) and p.distance_m <= max_distance_m:
            cv2.rectangle(img, (int(p.u_min), int(p.v_min)), (int(p.u_max), int(p.v_max)), (60, 220, 60), 1)
    for b, s in zip(boxes, scores):
        cv2.rectangle(img, (int(b[0]), int(b[1])), (int(b[2]), int(b[3])), (40, 40, 235), 2)
        cv2.putText(img, f"{s:.2f}", (int(b[0]) + 3, int(b[1]) + 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (40, 40, 235), 1)
    return img


def picture(tiles: list[np.ndarray], path: Path, *, columns: int = 3, scale: float = 0.5) -> None:
    small = [cv2.resize(t, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) for t in tiles]
    while len(small) % columns:
        small.append(np.zeros_like(small[0]))
    rows = [np.hstack(small[i:i + columns]) for i in range(0, len(small), columns)]
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 80])
    print(f"wrote {path}")


def run(cfg: HeelerConfig, scenarios: Sequence[str], seeds: Sequence[int], frames: int, trail_m: float,
        max_distance_m: float, picture_every: int = 0) -> tuple[Tally, list[tuple[str, int, Any]], list[np.ndarray]]:
    """The packaged detector over the frames: its tally, the frames' truths (for the oracle) and picture tiles."""
    detector = make_detector(cfg.detector)
    tally, truths, tiles, k = Tally(), [], [], 0
    for scenario in scenarios:
        for seed in seeds:
            for f in trail_frames(cfg, scenario, seed, frames, trail_m):
                found = detector.detect(f.color)
                judge(f.truth, found.boxes, cfg, scenario, seed, max_distance_m, tally)
                truths.append((scenario, seed, f.truth))
                if picture_every and k % picture_every == picture_every // 2:
                    tiles.append(draw(f, found.boxes, found.scores, cfg, max_distance_m))
                k += 1
        print(f"  {scenario}: ssdlite recall {recall_of(tally, scenario):.3f}", flush=True)
    return tally, truths, tiles


def oracle_tally(cfg: HeelerConfig, oracle: OracleSection, truths: list[tuple[str, int, Any]],
                 max_distance_m: float) -> Tally:
    """The oracle detector with these settings on the same frames' truths."""
    od = OracleDetector(oracle, width=cfg.camera.width, height=cfg.camera.height)
    tally = Tally()
    for scenario, seed, truth in truths:
        judge(truth, od.detect(truth).boxes, cfg, scenario, seed, max_distance_m, tally)
    return tally


def recall_of(t: Tally, scenario: str) -> float:
    sel = [p for p in t.counted() if p.scenario == scenario]
    return sum(p.found for p in sel) / len(sel) if sel else float("nan")


def report(tallies: dict[str, Tally], scenarios: Sequence[str]) -> None:
    names = list(tallies)
    print_table("overall", names, [
        ["recall"] + [f"{t.recall:.3f} ({t.true_positives}/{len(t.counted())})" for t in tallies.values()],
        ["precision"] + [f"{t.precision:.3f} ({t.false_positives} FP)" for t in tallies.values()],
        ["FP per frame"] + [f"{t.false_positives / max(t.frames, 1):.3f}" for t in tallies.values()]])
    print_table("recall by scenario", names, [[s] + [f"{recall_of(t, s):.3f}" for t in tallies.values()]
                                              for s in scenarios])
    print_table("recall by distance (m)", names, band_rows(tallies, "distance_m", DISTANCE_BANDS))
    print_table("recall by unoccluded share", names, band_rows(tallies, "unoccluded", SHARE_BANDS))
    print_table("recall by share inside the image", names, band_rows(tallies, "in_image", SHARE_BANDS))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40, help="frames per scenario and seed (default 40)")
    ap.add_argument("--seeds", default="0", help="comma-separated seeds (default 0)")
    ap.add_argument("--scenarios", default="", help="comma-separated scenarios (default: all shipped)")
    ap.add_argument("--trail", type=float, default=2.0, help="robot distance behind the target, m (default 2.0)")
    ap.add_argument("--max-distance", type=float, default=6.0, help="people counted up to this distance (m)")
    ap.add_argument("--picture", default="", help="write a JPEG of boxes drawn on frames here")
    ap.add_argument("--fit", action="store_true", help="re-fit the oracle's miss model to the detector")
    ap.add_argument("--json", default="", help="write the per-person records and figures as JSON")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override (repeatable)")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    cfg = load_config(None, overrides=args.set)
    scenarios = [s for s in args.scenarios.split(",") if s] or scenario_names()
    seeds = [int(s) for s in args.seeds.split(",") if s]
    print(f"packaged SSDLite (threshold {cfg.detector.score_threshold}) and the oracle on simulator frames: "
          f"{len(scenarios)} scenarios x seeds {seeds} x {args.frames} frames, robot {args.trail} m behind the target; "
          f"people counted: detectable within {args.max_distance} m; match IoU {MATCH_IOU}")
    n_frames = len(scenarios) * len(seeds) * args.frames
    ssd, truths, tiles = run(cfg, scenarios, seeds, args.frames, args.trail, args.max_distance,
                             picture_every=max(1, n_frames // 6) if args.picture else 0)
    tallies = {"ssdlite": ssd, "oracle": oracle_tally(cfg, cfg.oracle, truths, args.max_distance)}
    report(tallies, scenarios)
    out: dict[str, Any] = {name: {"recall": t.recall, "precision": t.precision, "frames": t.frames,
                                  "false_positives": t.false_positives} for name, t in tallies.items()}
    if args.fit:
        fitted = fit_oracle(tallies["ssdlite"], cfg.oracle)
        changed = {k: (getattr(cfg.oracle, k), v) for k, v in asdict(fitted).items() if getattr(cfg.oracle, k) != v}
        print("\noracle fitted to the detector on these frames (configured -> fitted):")
        for k, (was, now) in changed.items():
            print(f"  oracle.{k}: {was} -> {now}")
        tallies["oracle fitted"] = oracle_tally(cfg, fitted, truths, args.max_distance)
        report(tallies, scenarios)
        out["fitted"] = asdict(fitted)
    if args.picture:
        picture(tiles, Path(args.picture))
    if args.json:
        out["people"] = {name: [asdict(p) for p in t.people] for name, t in tallies.items()}
        Path(args.json).write_text(json.dumps(out, indent=1, default=lambda o: o.item()))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
