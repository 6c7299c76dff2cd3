"""Per-frame cost of the target identifier, side by side with river.

    python bench/identifier.py [--json out.json] [--frames N]

For 1, 5 and 10 people and 40 and 100 weak learners: microseconds per frame of heeler's
``TargetIdentifier.update`` (features from a 640 × 480 RGB-D frame + OzaBoost scoring + the
online update + the decision), and of the same work with river's ``AdaBoostClassifier`` (Oza's
algorithm over depth-1 Hoeffding trees) in place of heeler's classifier: heeler's feature
extraction, then ``predict_proba_one`` and ``learn_one`` for every person. Both are measured
in this run on the same synthetic frames; the ratio is river / heeler.

``--corridor RUNS`` also follows the target through ``synthetic.Corridor`` RUNS times per shirt color
(blue, white, black; 450 frames each, seeds 0..RUNS-1): same-shirt look-alikes of 185 and 173 cm, a
same-shirt person crossing between robot and target, missed detections, jitter, frames without
depth, new track ids after occlusions. A run succeeds with a tracking rate ≥ 0.99 and no wrong pick.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench._report import best_time_us, table, write_json  # noqa: E402
from common.camera import CameraModel  # noqa: E402
from common.config import load_config  # noqa: E402
from workstation_side.identifier import Observation, TargetIdentifier  # noqa: E402
from workstation_side.identifier.features import feature_matrix, measure  # noqa: E402
from bench.synthetic_people import BLACK, BLUE, WHITE, Corridor, Person, Scene  # noqa: E402

NAMES = ["color", "height", "location", "iou"]


def frames_of(people: int, n: int, camera: CameraModel, seed: int) -> list[Observation]:
    """``n`` frames of ``people`` people in a row across the view, walking slowly."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(-1.6, 1.6, people) if people > 1 else np.zeros(1)
    scene = Scene(camera, [Person(i + 1, float(x), 3.0 + 0.4 * (i % 3), 1.70 + 0.03 * (i % 4))
                           for i, x in enumerate(xs)])
    out = []
    for t in range(n):
        for p in scene.people:
            p.x += 0.01 * np.sin(t / 5.0)
        color, depth, ids, boxes, _ = scene.render(rng)
        out.append(Observation(color, depth, ids, boxes))
    return out


def measure_case(people: int, learners: int, frames: list[Observation], cfg, camera: CameraModel, repeat: int) -> dict:
    from river import ensemble, tree

    icfg = replace(cfg.identifier, learners=learners)
    ident = TargetIdentifier(icfg, camera)
    ident.select(frames[0], track_id=1)
    for obs in frames[1:]:
        ident.update(obs)                         # past training, into tracking
    state = {"i": 0}

    def next_frame() -> Observation:
        state["i"] = (state["i"] + 1) % len(frames)
        return frames[state["i"]]

    heeler = best_time_us(lambda: ident.update(next_frame()), number=len(frames), repeat=repeat)

    def features(obs: Observation) -> np.ndarray:
        m = measure(camera, obs.boxes, obs.depth, depth_stride=icfg.depth_stride)
        f1, _ = ident.color.features(obs.color, obs.boxes)
        ref = ident.memory.reference(use_location=True, slack_per_frame_deg=0.0, max_slack_deg=0.0, iou_frames=1)
        return feature_matrix(f1, m, obs.boxes, ref, height_bound_m=icfg.height_bound_m,
                              angle_bound_deg=icfg.angle_bound_deg)

    feature_us = best_time_us(lambda: features(next_frame()), number=len(frames), repeat=repeat)
    model = ensemble.AdaBoostClassifier(tree.HoeffdingTreeClassifier(max_depth=1), n_models=learners, seed=icfg.seed)
    feats = [features(obs) for obs in frames]

    def river_model() -> None:
        f = feats[state["i"]]
        state["i"] = (state["i"] + 1) % len(frames)
        rows = [dict(zip(NAMES, np.nan_to_num(r, nan=0.0).tolist())) for r in f]
        for r in rows:
            model.predict_proba_one(r)
        for k, r in enumerate(rows):
            model.learn_one(r, int(k == 0))

    for _ in range(2):                            # warm river up on the same frames
        for _ in frames:
            river_model()
    river = feature_us + best_time_us(river_model, number=max(len(frames) // 4, 4), repeat=repeat)
    return {"people": people, "learners": learners, "heeler_us_per_frame": heeler, "features_us": feature_us,
            "river_us_per_frame": river, "ratio": river / heeler, "state": ident.state_name}


def corridor_runs(runs: int, cfg, camera: CameraModel) -> dict:
    """Tracking rate (target chosen / target detected) and wrong picks per run, per shirt color."""
    out = {}
    for name, shirt in (("blue", BLUE), ("white", WHITE), ("black", BLACK)):
        results = []
        for seed in range(runs):
            ident = TargetIdentifier(cfg.identifier, camera)
            tracked = correct = wrong = 0
            for t, f in enumerate(Corridor(camera, shirt=shirt, frames=450, seed=seed)):
                obs = Observation(f.color, f.depth, f.track_ids, f.boxes)
                v = ident.select(obs, track_id=1) if t == 0 else ident.update(obs)
                tracked += f.target_track_id is not None
                correct += f.target_track_id is not None and v.target_track_id == f.target_track_id
                wrong += v.target_track_id is not None and v.target_track_id != f.target_track_id
            results.append({"seed": seed, "rate": correct / tracked, "wrong_frames": wrong,
                            "success": correct / tracked >= 0.99 and wrong == 0})
        out[name] = {"runs": results, "successes": sum(r["success"] for r in results),
                     "mean_rate": float(np.mean([r["rate"] for r in results])),
                     "min_rate": float(min(r["rate"] for r in results))}
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", help="write the figures to this JSON file")
    ap.add_argument("--frames", type=int, default=40, help="distinct frames per case (timed in a loop)")
    ap.add_argument("--people", type=int, nargs="+", default=[1, 5, 10])
    ap.add_argument("--learners", type=int, nargs="+", default=[40, 100])
    ap.add_argument("--repeat", type=int, default=3, help="best of this many timing runs")
    ap.add_argument("--corridor", type=int, default=0, metavar="RUNS",
                    help="also follow through the synthetic corridor RUNS times per shirt color")
    args = ap.parse_args(argv)
    cfg = load_config(None)
    camera = CameraModel.from_config(cfg.camera)
    rows = []
    for people in args.people:
        frames = frames_of(people, args.frames, camera, seed=people)
        for learners in args.learners:
            rows.append(measure_case(people, learners, frames, cfg, camera, args.repeat))
    print("µs per frame: features + predict + update (+ decision for heeler), same frames, this run")
    print(table(["people", "learners", "heeler us", "of which features", "river us", "river / heeler"],
                [[r["people"], r["learners"], r["heeler_us_per_frame"], r["features_us"], r["river_us_per_frame"],
                  r["ratio"]] for r in rows]))
    out: dict = {"cases": rows}
    if args.corridor:
        out["corridor"] = corridor_runs(args.corridor, cfg, camera)
        print("\nsynthetic corridor: successful runs (rate ≥ 0.99, no wrong pick), mean and lowest tracking rate")
        print(table(["shirt", "successes", "mean rate", "min rate"],
                    [[k, f"{v['successes']}/{args.corridor}", v["mean_rate"], v["min_rate"]]
                     for k, v in out["corridor"].items()]))
    write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
