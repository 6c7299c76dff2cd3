"""Reproduce the paper's §4.1 evaluation of online weak learners and boosting on iris.

    python bench/boosting.py [--json out.json] [--plots DIR] [--quick]

Iris (scikit-learn's bundled copy): 105 training samples fed one at a time, and after every
one of them all 45 test samples are scored (4725 tests). Prints and writes:

* Fig. 4/5 — cumulative mean accuracy and time per training sample of the weak learners
  P (perceptron), DS (decision stump), DT (Hoeffding tree), NB (Gaussian naive Bayes);
* Fig. 6/7 — time and accuracy against the number of weak learners for OzaBoost, online
  GradientBoost (K = 1 selector size), OSBoost, OSBoost.OCP and OSBoost.EXP (decision stumps);
* Fig. 8 — accuracy against training samples with 40 learners;
* precision, recall and F1 of OzaBoost with 40 learners on the test set after training.
  Iris has three classes: the stumps are multi-class themselves, OzaBoost uses Oza's
  multi-class rule, OSBoost* count "right/wrong" instead of y·h (identical for two classes), and
  online GradientBoost, binary by its loss, runs one-vs-rest. Precision/recall/F1 are macro averages
  over the three classes (their micro averages equal the accuracy, which is what makes the
  paper's three figures identical, 0.978 = 44/45);
* river's ``AdaBoostClassifier`` (Oza's algorithm) over depth-1 Hoeffding trees on the same
  stream: accuracy and time per learn+predict;
* speed, heeler's OzaBoost and river's side by side (their turns interleaved, process CPU time, the best
  of ``--rounds``): one identifier frame of 5 people and 40 learners (score everyone, then learn that frame),
  learning one sample, and the paper's 200 initial samples (§4.1).

``--quick`` is the smoke run (learner sweep 1 and 5, fewer frames); ``bench/all.py`` runs
``--quick --rounds 7`` and reads the figures of ``FIGURES``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import os  # noqa: E402

from bench._report import line_plot, pyplot, side_by_side_cpu_us, table, write_json  # noqa: E402
from workstation_side.identifier.boosting import (OneVsRest, OnlineGradientBoost, OnlineSmoothBoost,  # noqa: E402
                                                  OzaBoost)
from workstation_side.identifier.learners import (DecisionStump, GaussianNB, HoeffdingTree,  # noqa: E402
                                                  OnlineClassifier, Perceptron)

#: Figures this bench reports (bench/all.py checks them; README figures name these keys).
FIGURES = {
    "boosting.load_avg": "{:.1f}",
    "boosting.frame.heeler_us": "{:.0f} µs",
    "boosting.frame.river_us": "{:.0f} µs",
    "boosting.frame.ratio": "{:.0f}×",
    "boosting.learn_one.heeler_us": "{:.0f} µs",
    "boosting.learn_one.river_us": "{:.0f} µs",
    "boosting.initial.heeler_ms": "{:.1f} ms",
    "boosting.initial.river_ms": "{:.0f} ms",
    "boosting.iris.ozaboost_mean_acc": "{:.3f}",
    "boosting.iris.river_mean_acc": "{:.3f}",
    "boosting.iris.ozaboost_f1": "{:.3f}",
}

N_FEATURES, N_CLASSES = 4, 3
LEARNER_COUNTS = [1, 5] + list(range(10, 151, 10))
WEAK: dict[str, Callable[[], OnlineClassifier]] = {
    "P": lambda: Perceptron(N_FEATURES, N_CLASSES),
    "DS": lambda: DecisionStump(N_FEATURES, N_CLASSES),
    "DT": lambda: HoeffdingTree(N_FEATURES, N_CLASSES, grace_period=10, delta=1e-3),
    "NB": lambda: GaussianNB(N_FEATURES, N_CLASSES),
}


def boosters(n: int, seed: int) -> dict[str, Callable[[], OnlineClassifier]]:
    """The five boosting algorithms over decision stumps, as 3-class classifiers."""
    def ovr(make: Callable[[], OnlineClassifier]) -> Callable[[], OnlineClassifier]:
        return lambda: OneVsRest(N_FEATURES, N_CLASSES, make)
    return {
        "OzaBoost": lambda: OzaBoost(N_FEATURES, N_CLASSES, n_models=n, seed=seed),
        "OGB": ovr(lambda: OnlineGradientBoost(N_FEATURES, 2, n_models=n)),
        "OSB": lambda: OnlineSmoothBoost(N_FEATURES, N_CLASSES, n_models=n),
        "OSB.OCP": lambda: OnlineSmoothBoost(N_FEATURES, N_CLASSES, n_models=n, combiner="ocp"),
        "OSB.EXP": lambda: OnlineSmoothBoost(N_FEATURES, N_CLASSES, n_models=n, combiner="exp"),
    }


def iris_split(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    from sklearn.datasets import load_iris
    from sklearn.model_selection import train_test_split

    X, y = load_iris(return_X_y=True)
    Xtr, Xte, ytr, yte = train_test_split(X, y, test_size=45, random_state=seed, stratify=y)
    return Xtr, ytr, Xte, yte


def prequential(model: OnlineClassifier, data: tuple) -> dict:
    """Feed the training samples one by one, scoring the whole test set after each (process CPU time)."""
    import time

    Xtr, ytr, Xte, yte = data
    correct, learn_s, predict_s, per_sample = [], 0.0, 0.0, []
    for x, y in zip(Xtr, ytr):
        t0 = time.process_time()
        model.learn_one(x, int(y))
        t1 = time.process_time()
        pred = model.predict_many(Xte)
        t2 = time.process_time()
        learn_s += t1 - t0
        predict_s += t2 - t1
        per_sample.append((t2 - t0) * 1e6)
        correct.append(float(np.mean(pred == yte)))
    acc = np.array(correct)
    n = len(Xtr)
    return {
        "cumulative_accuracy": (np.cumsum(acc) / np.arange(1, n + 1)).tolist(),
        "accuracy_after_each": acc.tolist(),
        "cumulative_us": (np.cumsum(per_sample) / np.arange(1, n + 1)).tolist(),
        "mean_accuracy": float(acc.mean()),          # over all 4725 tests
        "final_accuracy": float(acc[-1]),
        "learn_us": learn_s / n * 1e6,
        "predict_us_per_test": predict_s / (n * len(Xte)) * 1e6,
        "us_per_training_sample": (learn_s + predict_s) / n * 1e6,
        "final_predictions": pred.tolist(),
    }


def precision_recall_f1(y_true: np.ndarray, y_pred: np.ndarray, n_classes: int) -> dict:
    """Macro-averaged precision, recall, F1 (eq. 11–13 per class) and the micro averages."""
    p, r, f = [], [], []
    for c in range(n_classes):
        tp = float(np.sum((y_pred == c) & (y_true == c)))
        fp = float(np.sum((y_pred == c) & (y_true != c)))
        fn = float(np.sum((y_pred != c) & (y_true == c)))
        pc = tp / (tp + fp) if tp + fp else 0.0
        rc = tp / (tp + fn) if tp + fn else 0.0
        p.append(pc)
        r.append(rc)
        f.append(2 * pc * rc / (pc + rc) if pc + rc else 0.0)
    micro = float(np.mean(y_true == y_pred))
    return {"precision": float(np.mean(p)), "recall": float(np.mean(r)), "f1": float(np.mean(f)),
            "micro": {"precision": micro, "recall": micro, "f1": micro}, "averaging": "macro over 3 classes"}


def river_prequential(data: tuple, n_models: int, seed: int) -> dict:
    """river's AdaBoostClassifier (Oza) over depth-1 Hoeffding trees, the same protocol."""
    import time

    from river import ensemble, tree

    names = [f"x{i}" for i in range(N_FEATURES)]
    model = ensemble.AdaBoostClassifier(tree.HoeffdingTreeClassifier(max_depth=1), n_models=n_models, seed=seed)
    Xtr, ytr, Xte, yte = data
    test = [dict(zip(names, x.tolist())) for x in Xte]
    correct, learn_s, predict_s = [], 0.0, 0.0
    for x, y in zip(Xtr, ytr):
        t0 = time.process_time()
        model.learn_one(dict(zip(names, x.tolist())), int(y))
        t1 = time.process_time()
        pred = np.array([-1 if p is None else p for p in (model.predict_one(d) for d in test)])
        t2 = time.process_time()
        learn_s += t1 - t0
        predict_s += t2 - t1
        correct.append(float(np.mean(pred == yte)))
    acc = np.array(correct)
    return {"mean_accuracy": float(acc.mean()), "final_accuracy": float(acc[-1]),
            "cumulative_accuracy": (np.cumsum(acc) / np.arange(1, len(acc) + 1)).tolist(),
            "learn_us": learn_s / len(Xtr) * 1e6, "predict_us_per_test": predict_s / (len(Xtr) * len(Xte)) * 1e6}


def identifier_frames(n_frames: int, people: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Identifier-like feature frames: one target near [1, 1, 1, 1] and look-alike others."""
    rng = np.random.default_rng(seed)
    X = rng.random((n_frames, people, 4))
    X[:, :, 0] = 0.7 + 0.3 * rng.random((n_frames, people))         # same shirt color for everyone
    X[:, 0, :] = 0.8 + 0.2 * rng.random((n_frames, 4))               # the target
    Y = np.zeros((n_frames, people), dtype=int)
    Y[:, 0] = 1
    return X, Y


NAMES = ["color", "height", "location", "iou"]


def _river(learners: int, seed: int):
    from river import ensemble, tree

    return ensemble.AdaBoostClassifier(tree.HoeffdingTreeClassifier(max_depth=1), n_models=learners, seed=seed)


def speed(people: int, learners: int, seed: int, *, frames: int, rounds: int) -> dict:
    """CPU µs, heeler against river side by side: a frame (score everyone, then learn the frame, as the identifier
    does), learning one sample, and the paper's initial training (200 random samples, §4.1)."""
    X, Y = identifier_frames(frames + 100, people, seed)
    ours, theirs = OzaBoost(4, 2, n_models=learners, seed=seed), _river(learners, seed)
    for t in range(100):  # both warmed up on the same frames
        ours.learn_many(X[t], Y[t])
        for x, y in zip(X[t], Y[t]):
            theirs.learn_one(dict(zip(NAMES, x.tolist())), int(y))
    frame = {"heeler": 0, "river": 0}

    def heeler_frame() -> None:
        t = 100 + frame["heeler"] % frames
        frame["heeler"] += 1
        x = X[t]                       # the identifier scores a frame's feature array, then learns that array
        ours.predict_proba_many(x)
        ours.learn_many(x, Y[t])

    def river_frame() -> None:
        t = 100 + frame["river"] % frames
        frame["river"] += 1
        rows = [dict(zip(NAMES, x.tolist())) for x in X[t]]
        for r in rows:
            theirs.predict_proba_one(r)
        for r, y in zip(rows, Y[t]):
            theirs.learn_one(r, int(y))

    one = {"heeler": 0, "river": 0}

    def heeler_one() -> None:
        s = one["heeler"] = (one["heeler"] + 1) % (frames * people)
        ours.learn_one(X[100 + s // people, s % people], int(Y[100 + s // people, s % people]))

    def river_one() -> None:
        s = one["river"] = (one["river"] + 1) % (frames * people)
        theirs.learn_one(dict(zip(NAMES, X[100 + s // people, s % people].tolist())), int(Y[100 + s // people,
                                                                                           s % people]))

    from workstation_side.identifier.identifier import initial_samples

    Xi, Yi = initial_samples(np.array([0.3, 0.7, 0.85, 0.5]), 100, 100, np.random.default_rng(seed))
    rows_i = [dict(zip(NAMES, x.tolist())) for x in Xi]

    def heeler_initial() -> None:
        OzaBoost(4, 2, n_models=learners, seed=seed).learn_stream(Xi, Yi)

    def river_initial() -> None:
        model = _river(learners, seed)
        for r, y in zip(rows_i, Yi.tolist()):
            model.learn_one(r, y)

    us = side_by_side_cpu_us({"heeler_frame": (heeler_frame, frames), "river_frame": (river_frame, max(frames // 4, 5)),
                              "heeler_one": (heeler_one, 4 * frames), "river_one": (river_one, frames),
                              "heeler_initial": (heeler_initial, 3), "river_initial": (river_initial, 1)},
                             rounds=rounds)
    return {"people": people, "learners": learners, "rounds": rounds,
            "heeler_us_per_frame": us["heeler_frame"], "river_us_per_frame": us["river_frame"],
            "ratio": us["river_frame"] / us["heeler_frame"],
            "heeler_learn_one_us": us["heeler_one"], "river_learn_one_us": us["river_one"],
            "heeler_initial_ms": us["heeler_initial"] / 1e3, "river_initial_ms": us["river_initial"] / 1e3}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", help="write every figure to this JSON file")
    ap.add_argument("--plots", help="write PNG plots into this folder (needs matplotlib)")
    ap.add_argument("--seed", type=int, default=0, help="train/test split and Poisson seed")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: learner counts 1 and 5 only, 20 timed frames")
    ap.add_argument("--rounds", type=int, default=5, help="speed: best of this many interleaved rounds")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    data = iris_split(args.seed)
    counts = [1, 5] if args.quick else LEARNER_COUNTS
    out: dict = {"dataset": {"name": "iris", "train": len(data[0]), "test": len(data[2]),
                             "tests": len(data[0]) * len(data[2]), "seed": args.seed}}

    weak = {name: prequential(make(), data) for name, make in WEAK.items()}
    out["weak_learners"] = weak
    print("\nWeak learners (Fig. 4/5): cumulative mean accuracy over 4725 tests, time per training sample")
    print(table(["learner", "acc@10", "acc@30", "final acc", "mean acc", "learn us", "predict us/test"],
                [[n, r["accuracy_after_each"][9], r["accuracy_after_each"][29], r["final_accuracy"],
                  r["mean_accuracy"], r["learn_us"], r["predict_us_per_test"]] for n, r in weak.items()]))

    sweep: dict[str, dict[str, list]] = {}
    for n in counts:
        for name, make in boosters(n, args.seed).items():
            r = prequential(make(), data)
            s = sweep.setdefault(name, {"learners": [], "mean_accuracy": [], "us_per_training_sample": []})
            s["learners"].append(n)
            s["mean_accuracy"].append(r["mean_accuracy"])
            s["us_per_training_sample"].append(r["us_per_training_sample"])
    out["boosting_vs_learners"] = sweep
    print("\nBoosting over decision stumps (Fig. 6/7): mean accuracy | µs per training sample (learn + 45 tests)")
    print(table(["learners"] + list(sweep),
                [[n] + [f"{sweep[a]['mean_accuracy'][i]:.3f} | {sweep[a]['us_per_training_sample'][i]:.0f}"
                        for a in sweep] for i, n in enumerate(counts)]))

    n_fixed = 40
    at40 = {name: prequential(make(), data) for name, make in boosters(n_fixed, args.seed).items()}
    out["boosting_fixed"] = {"learners": n_fixed, "results": {
        k: {kk: v[kk] for kk in ("cumulative_accuracy", "mean_accuracy", "final_accuracy", "learn_us",
                                 "predict_us_per_test")} for k, v in at40.items()}}
    print(f"\n{n_fixed} learners (Fig. 8): accuracy against training samples")
    print(table(["algorithm", "acc@10", "acc@30", "acc@105", "mean acc"],
                [[k, v["accuracy_after_each"][9], v["accuracy_after_each"][29], v["final_accuracy"], v["mean_accuracy"]]
                 for k, v in at40.items()]))

    prf = precision_recall_f1(data[3], np.asarray(at40["OzaBoost"]["final_predictions"]), N_CLASSES)
    out["ozaboost"] = dict(prf, learners=n_fixed)
    print(f"\nOzaBoost ({n_fixed} stumps) on the 45 test samples: precision {prf['precision']:.3f}, recall "
          f"{prf['recall']:.3f}, F1 {prf['f1']:.3f} (macro); micro {prf['micro']['f1']:.3f} (paper: 0.978 each)")

    riv = river_prequential(data, n_fixed, args.seed)
    ours = at40["OzaBoost"]
    keep = ("mean_accuracy", "final_accuracy", "learn_us", "predict_us_per_test", "cumulative_accuracy")
    out["river_adaboost"] = {"learners": n_fixed} | {k: riv[k] for k in keep}
    fast = speed(5, 40, args.seed, frames=20 if args.quick else 60, rounds=args.rounds)
    out["speed"] = fast
    print(f"\nPeer comparison, same iris stream, {n_fixed} weak learners")
    print(table(["model", "mean acc", "final acc", "learn us", "predict us/test"],
                [["heeler OzaBoost", ours["mean_accuracy"], ours["final_accuracy"], ours["learn_us"],
                  ours["predict_us_per_test"]],
                 ["river AdaBoost", riv["mean_accuracy"], riv["final_accuracy"], riv["learn_us"],
                  riv["predict_us_per_test"]]]))
    load = (load0 + os.getloadavg()[0]) / 2
    print(f"\nSpeed, side by side, process CPU time, best of {args.rounds} interleaved rounds (load average {load:.1f}):")
    print(table(["", "heeler", "river", "river / heeler"],
                [[f"frame of {fast['people']} people, {fast['learners']} learners (score + learn), µs",
                  fast["heeler_us_per_frame"], fast["river_us_per_frame"], fast["ratio"]],
                 ["learn one sample, µs", fast["heeler_learn_one_us"], fast["river_learn_one_us"],
                  fast["river_learn_one_us"] / fast["heeler_learn_one_us"]],
                 ["the 200 initial samples (paper §4.1), ms", fast["heeler_initial_ms"], fast["river_initial_ms"],
                  fast["river_initial_ms"] / fast["heeler_initial_ms"]]]))
    out["load_avg"] = load
    out["figures"] = {
        "boosting.load_avg": load,
        "boosting.frame.heeler_us": fast["heeler_us_per_frame"], "boosting.frame.river_us": fast["river_us_per_frame"],
        "boosting.frame.ratio": fast["ratio"],
        "boosting.learn_one.heeler_us": fast["heeler_learn_one_us"],
        "boosting.learn_one.river_us": fast["river_learn_one_us"],
        "boosting.initial.heeler_ms": fast["heeler_initial_ms"], "boosting.initial.river_ms": fast["river_initial_ms"],
        "boosting.iris.ozaboost_mean_acc": ours["mean_accuracy"], "boosting.iris.river_mean_acc": riv["mean_accuracy"],
        "boosting.iris.ozaboost_f1": prf["f1"],
    }

    write_json(args.json, out)
    if args.plots:
        plt = pyplot()
        if plt is not None:
            _plots(plt, Path(args.plots), weak, sweep, at40)
    return out


def _plots(plt, folder: Path, weak: dict, sweep: dict, at40: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    xs = list(range(1, 106))
    line_plot(plt, folder / "fig4_weak_accuracy.png", {k: (xs, v["cumulative_accuracy"]) for k, v in weak.items()},
              title="Weak learners: cumulative mean accuracy", xlabel="training samples", ylabel="accuracy")
    line_plot(plt, folder / "fig5_weak_time.png", {k: (xs, v["cumulative_us"]) for k, v in weak.items()},
              title="Weak learners: cumulative mean µs per training sample (learn + 45 tests)",
              xlabel="training samples", ylabel="µs", logy=True)
    line_plot(plt, folder / "fig6_boosting_time.png",
              {k: (v["learners"], v["us_per_training_sample"]) for k, v in sweep.items()},
              title="Boosting: µs per training sample", xlabel="weak learners", ylabel="µs", logy=True)
    line_plot(plt, folder / "fig7_boosting_accuracy.png",
              {k: (v["learners"], v["mean_accuracy"]) for k, v in sweep.items()},
              title="Boosting: mean accuracy over 4725 tests", xlabel="weak learners", ylabel="accuracy")
    line_plot(plt, folder / "fig8_boosting_fixed.png", {k: (xs, v["cumulative_accuracy"]) for k, v in at40.items()},
              title="Fixed number of learners: cumulative mean accuracy", xlabel="training samples", ylabel="accuracy")


if __name__ == "__main__":
    main()
