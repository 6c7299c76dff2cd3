"""Per-frame cost of the target identifier, side by side with river.

    python bench/identifier.py [--json out.json] [--frames N]

For 1, 5 and 10 people and 40 (and ``--learners``) weak learners: process CPU µs per frame of heeler's
``TargetIdentifier.update`` (features from a 640 × 480 RGB-D frame + OzaBoost scoring + the
decision + the online update), and of the same work with river's ``AdaBoostClassifier`` (Oza's
algorithm over depth-1 Hoeffding trees) in place of heeler's classifier: heeler's feature
extraction, then ``predict_proba_one`` and ``learn_one`` for every person. Also the classifiers
alone on the same feature frames: heeler's ``predict_proba_many`` + ``learn_many`` against river's
per-person calls. All on the same synthetic frames, their turns interleaved (the best of ``--repeat``
rounds); the ratios are river / heeler.

``--corridor RUNS`` also follows the target through ``synthetic.Corridor`` RUNS times per shirt color
(blue, white, black; 450 frames each, seeds 0..RUNS-1): same-shirt look-alikes of 185 and 173 cm, a
same-shirt person crossing between robot and target, missed detections, jitter, frames without
depth, new track ids after occlusions. A run succeeds with a tracking rate ≥ 0.99 and no wrong pick.

``--ref DIR`` also times another checkout's identifier (e.g. ``/work/main``, the code before a change) on the
same frames, in a worker process whose turns alternate with this one's, round by round: the "ref" columns
and ref / heeler are before ÷ after, measured side by side. The worker writes nothing into DIR (no
bytecode; numba's cache goes to the temporary directory).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

#: River's AdaBoostClassifier stands in for the paper mode's OzaBoost: the bench times that mode, whatever the default.
PAPER_MODE = ('identifier.mode="paper"',)
REF_ROOT = "HEELER_BENCH_ROOT"  # the worker of --ref DIR imports heeler from DIR
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
if os.environ.get(REF_ROOT):  # the --ref worker: this checkout's bench modules (a package: they stay these), DIR's heeler
    import bench  # noqa: F401

    sys.path.insert(0, os.environ[REF_ROOT])

from bench._report import side_by_side_cpu_us, table, write_json  # noqa: E402
from workstation_side.identifier.boosting import OzaBoost  # noqa: E402
from common.camera import CameraModel  # noqa: E402
from common.config import load_config  # noqa: E402
from workstation_side.identifier import Observation, TargetIdentifier  # noqa: E402
from workstation_side.identifier.features import feature_matrix, measure  # noqa: E402
from bench.synthetic_people import BLACK, BLUE, WHITE, Corridor, Person, Scene  # noqa: E402

NAMES = ["color", "height", "location", "iou"]
PEOPLE = (1, 5, 10)

#: Figures this bench reports at 40 learners (bench/all.py checks them; README figures name these keys).
FIGURES = {"identifier.load_avg": "{:.1f}"} | {
    f"identifier.p{n}.{k}": fmt for n in PEOPLE for k, fmt in (
        ("heeler_us", "{:.0f} µs"), ("features_us", "{:.0f} µs"), ("river_us", "{:.0f} µs"), ("ratio", "{:.1f}×"),
        ("model_heeler_us", "{:.0f} µs"), ("model_river_us", "{:.0f} µs"), ("model_ratio", "{:.0f}×"))}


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


def identifier_cases(learners: int, frames: list[Observation], cfg, camera: CameraModel) -> tuple[dict, object]:
    """The timed calls of the identifier, ``{name: (fn, calls per round)}``, and the identifier: ``update``
    (the whole frame) and ``features`` (measure + color + reference + feature matrix), each on the frames in
    turn, after a selection and the training frames."""
    icfg = replace(cfg.identifier, learners=learners)
    ident = TargetIdentifier(icfg, camera)
    ident.select(frames[0], track_id=1)
    for obs in frames[1:]:
        ident.update(obs)                         # past training, into tracking
    turn = {"update": 0, "features": 0}
    # The paper mode's colour model: the identifier's own before identifier.mode, its mode's since (--ref runs
    # this against checkouts of either).
    color = ident.color if hasattr(ident, "color") else ident.mode.color

    def next_index(who: str) -> int:
        turn[who] = (turn[who] + 1) % len(frames)
        return turn[who]

    def features(obs: Observation) -> np.ndarray:
        m = measure(camera, obs.boxes, obs.depth, depth_stride=icfg.depth_stride)
        f1, _ = color.features(obs.color, obs.boxes)
        ref = ident.memory.reference(use_location=True, slack_per_frame_deg=0.0, max_slack_deg=0.0, iou_frames=1)
        return feature_matrix(f1, m, obs.boxes, ref, height_bound_m=icfg.height_bound_m,
                              angle_bound_deg=icfg.angle_bound_deg)

    n = len(frames)
    return {"update": (lambda: ident.update(frames[next_index("update")]), n),
            "features": (lambda: features(frames[next_index("features")]), n)}, (ident, features)


def measure_case(people: int, learners: int, frames: list[Observation], cfg, camera: CameraModel, repeat: int,
                 ref: "RefWorker | None" = None) -> dict:
    from river import ensemble, tree

    cases, (ident, features) = identifier_cases(learners, frames, cfg, camera)
    turn = {"heeler": 0, "river": 0}

    def next_index(who: str) -> int:
        turn[who] = (turn[who] + 1) % len(frames)
        return turn[who]

    feats = [features(obs) for obs in frames]
    labels = [(np.arange(len(f)) == 0).astype(int) for f in feats]
    ours = OzaBoost(feats[0].shape[1], 2, n_models=learners, seed=cfg.identifier.seed)
    theirs = ensemble.AdaBoostClassifier(tree.HoeffdingTreeClassifier(max_depth=1), n_models=learners,
                                         seed=cfg.identifier.seed)

    def heeler_model() -> None:
        i = next_index("heeler")
        ours.predict_proba_many(feats[i])
        ours.learn_many(feats[i], labels[i])

    def river_model() -> None:
        i = next_index("river")
        rows = [dict(zip(NAMES, np.nan_to_num(r, nan=0.0).tolist())) for r in feats[i]]
        for r in rows:
            theirs.predict_proba_one(r)
        for r, y in zip(rows, labels[i].tolist()):
            theirs.learn_one(r, y)

    for _ in range(2):                            # both classifiers warmed up on the same frames
        for _ in frames:
            heeler_model()
            river_model()
    n = len(frames)
    cases |= {"heeler_model": (heeler_model, n), "river_model": (river_model, max(n // 4, 4))}
    if ref is None:
        us = side_by_side_cpu_us(cases, rounds=repeat)
    else:
        us = ref.interleaved(cases, people, learners, frames, rounds=repeat)
    river = us["features"] + us["river_model"]
    row = {"people": people, "learners": learners, "heeler_us_per_frame": us["update"], "features_us": us["features"],
           "river_us_per_frame": river, "ratio": river / us["update"], "model_heeler_us": us["heeler_model"],
           "model_river_us": us["river_model"], "model_ratio": us["river_model"] / us["heeler_model"],
           "state": ident.state_name}
    if ref is not None:
        row |= {"ref_heeler_us_per_frame": us["ref_update"], "ref_features_us": us["ref_features"],
                "ref_ratio": us["ref_update"] / us["update"], "ref_features_ratio": us["ref_features"] / us["features"]}
    return row


class RefWorker:
    """Another checkout's identifier timed in a process of its own (``--ref DIR``), its rounds taking turns
    with this process's: one JSON request and answer per line on the worker's stdin and stdout."""

    def __init__(self, root: Path) -> None:
        if not (root / "workstation_side" / "identifier").is_dir():
            raise SystemExit(f"--ref {root}: not a heeler checkout (no workstation_side/identifier)")
        self.folder = tempfile.TemporaryDirectory(prefix="heeler-bench-ref-")
        env = os.environ | {REF_ROOT: str(root), "PYTHONDONTWRITEBYTECODE": "1",
                            "NUMBA_CACHE_DIR": str(Path(tempfile.gettempdir()) / "heeler-bench-ref-numba")}
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--serve"], cwd=root, env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ask(self, request: dict) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        for line in self.proc.stdout:
            if line.startswith("{"):
                return json.loads(line)
        raise RuntimeError(f"the --ref worker exited ({self.proc.wait()})")

    def interleaved(self, cases: dict, people: int, learners: int, frames: list[Observation], *,
                    rounds: int) -> dict[str, float]:
        """Best µs per call of each local case and of the worker's (``ref_`` + name), rounds alternating."""
        path = Path(self.folder.name) / f"frames_{people}.npz"
        np.savez(path, color=np.stack([f.color for f in frames]), depth=np.stack([f.depth for f in frames]),
                 ids=np.stack([f.track_ids for f in frames]), boxes=np.stack([f.boxes for f in frames]))
        self.ask({"frames": str(path), "learners": learners})
        best: dict[str, float] = {}
        names = list(cases)
        for r in range(rounds):
            order = names if r % 2 == 0 else names[::-1]
            mine = lambda: side_by_side_cpu_us({k: cases[k] for k in order}, rounds=1)  # noqa: E731
            theirs = lambda: {f"ref_{k}": v for k, v in self.ask({"round": r}).items()}  # noqa: E731
            for got in ((mine(), theirs()) if r % 2 == 0 else (theirs(), mine())):
                for k, v in got.items():
                    best[k] = min(best.get(k, float("inf")), v)
        return best

    def close(self) -> None:
        if self.proc.stdin is not None:
            try:
                self.proc.stdin.close()
            except BrokenPipeError:  # the worker is gone already (its error is on stderr)
                pass
        self.proc.wait(timeout=60)
        self.folder.cleanup()


def serve() -> None:
    """The ``--ref`` worker: set up the identifier on the frames it is sent, then time a round on request."""
    cfg = load_config(None, overrides=list(PAPER_MODE))
    camera = CameraModel.from_config(cfg.camera)
    cases: dict = {}
    for line in sys.stdin:
        request = json.loads(line)
        if "frames" in request:
            z = np.load(request["frames"])
            frames = [Observation(c, d, i, b) for c, d, i, b in zip(z["color"], z["depth"], z["ids"], z["boxes"])]
            cases = identifier_cases(request["learners"], frames, cfg, camera)[0]
            answer: dict = {"ready": True}
        else:
            answer = side_by_side_cpu_us(cases, rounds=1)
        print(json.dumps(answer), flush=True)


#: The calls ``--split`` times inside ``TargetIdentifier.update`` (module or class, attribute, label).
SPLIT = (("workstation_side.identifier.identifier:TargetIdentifier", "update", "whole frame"),
         ("workstation_side.identifier.paper.model", "paper_look", "look + colour + features (one call)"),
         ("workstation_side.identifier.memory:TargetMemory", "reference", "target reference"),
         ("workstation_side.identifier.boosting.ozaboost:OzaBoost", "predict_proba_many", "scoring"),
         ("workstation_side.identifier.paper.evidence:TrackEvidence", "update", "per-track evidence"),
         ("workstation_side.identifier.paper.states:Tracking", "update", "decision (state) incl. learning"),
         ("workstation_side.identifier.boosting.ozaboost:OzaBoost", "learn_many", "learning the frame"),
         ("workstation_side.identifier.color:HsvColorModel", "learn_bins", "learning the colour"),
         ("workstation_side.identifier.memory:TargetMemory", "observe", "memory: observe"),
         ("workstation_side.identifier.memory:TargetMemory", "confirm_height", "memory: height"),
         ("workstation_side.identifier.identifier:TargetIdentifier", "_verdict", "the verdict"))


def time_split(people: int, learners: int, cfg, camera: CameraModel, frames_n: int, calls: int = 3000) -> dict:
    """CPU µs per frame inside ``update`` (:data:`SPLIT`), each call wrapped in a thread-CPU timer (≈ 1 µs of its
    own, so the parts are inflated a little): where a frame's time goes."""
    import functools
    import importlib
    import time

    frames = frames_of(people, frames_n, camera, seed=people)
    cases, _ = identifier_cases(learners, frames, cfg, camera)
    spent = dict.fromkeys((label for *_, label in SPLIT), 0)
    undo = []
    for where, name, label in SPLIT:
        module, _, cls = where.partition(":")
        owner = importlib.import_module(module)
        owner = getattr(owner, cls) if cls else owner
        fn = getattr(owner, name)

        def timed(*args, _fn=fn, _label=label, **kwargs):
            t0 = time.thread_time_ns()
            try:
                return _fn(*args, **kwargs)
            finally:
                spent[_label] += time.thread_time_ns() - t0
        setattr(owner, name, functools.wraps(fn)(timed))
        undo.append((owner, name, fn))
    try:
        update = cases["update"][0]
        for _ in range(200):
            update()
        spent.update(dict.fromkeys(spent, 0))
        for _ in range(calls):
            update()
    finally:
        for owner, name, fn in reversed(undo):
            setattr(owner, name, fn)
    return {k: v / calls / 1e3 for k, v in spent.items()}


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
    ap.add_argument("--people", type=int, nargs="+", default=list(PEOPLE))
    ap.add_argument("--learners", type=int, nargs="+", default=[40, 100])
    ap.add_argument("--repeat", type=int, default=5, help="best of this many interleaved timing rounds")
    ap.add_argument("--corridor", type=int, default=0, metavar="RUNS",
                    help="also follow through the synthetic corridor RUNS times per shirt color")
    ap.add_argument("--ref", type=Path, metavar="DIR",
                    help="also time the identifier of the heeler checkout DIR (e.g. /work/main), turns interleaved")
    ap.add_argument("--split", action="store_true",
                    help="also time the parts of a frame (wrapped calls inside update) at each --people")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve()
        return {}
    cfg = load_config(None, overrides=list(PAPER_MODE))
    camera = CameraModel.from_config(cfg.camera)
    load0 = os.getloadavg()[0]
    rows = []
    ref = RefWorker(args.ref.resolve()) if args.ref else None
    try:
        for people in args.people:
            frames = frames_of(people, args.frames, camera, seed=people)
            for learners in args.learners:
                rows.append(measure_case(people, learners, frames, cfg, camera, args.repeat, ref))
    finally:
        if ref is not None:
            ref.close()
    load = (load0 + os.getloadavg()[0]) / 2
    print(f"CPU µs per frame, same frames, turns interleaved, best of {args.repeat} rounds (load average {load:.1f})")
    print("identifier: features + predict + update (+ decision for heeler); classifier: predict + learn alone")
    print(table(["people", "learners", "heeler us", "of which features", "river us", "river / heeler",
                 "classifier: heeler us", "river us", "river / heeler"],
                [[r["people"], r["learners"], r["heeler_us_per_frame"], r["features_us"], r["river_us_per_frame"],
                  r["ratio"], r["model_heeler_us"], r["model_river_us"], r["model_ratio"]] for r in rows]))
    if args.ref:
        print(f"\n{args.ref} (ref) side by side, its turns interleaved with these: ref / heeler = before / after")
        print(table(["people", "learners", "ref us", "heeler us", "ref / heeler", "ref features us",
                     "heeler features us", "ref / heeler"],
                    [[r["people"], r["learners"], r["ref_heeler_us_per_frame"], r["heeler_us_per_frame"],
                      r["ref_ratio"], r["ref_features_us"], r["features_us"], r["ref_features_ratio"]] for r in rows]))
    out: dict = {"cases": rows, "load_avg": load, "figures": {"identifier.load_avg": load}}
    for r in rows:
        if r["learners"] == 40:
            out["figures"].update({f"identifier.p{r['people']}.{k}": r[v] for k, v in (
                ("heeler_us", "heeler_us_per_frame"), ("features_us", "features_us"), ("river_us", "river_us_per_frame"),
                ("ratio", "ratio"), ("model_heeler_us", "model_heeler_us"), ("model_river_us", "model_river_us"),
                ("model_ratio", "model_ratio"))})
    if args.split:
        out["split"] = {p: time_split(p, args.learners[0], cfg, camera, args.frames) for p in args.people}
        print(f"\nwhere a frame's CPU µs go ({args.learners[0]} learners; each call timed inside update)")
        print(table(["part", *(f"{p} people" for p in args.people)],
                    [[k, *(out["split"][p][k] for p in args.people)] for k in out["split"][args.people[0]]]))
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
