"""PNG figures like the paper's Figs. 10–14, from the frame records of one run per shirt color.

Fig. 10 height of the target, its difference from the learnt height, and f2; Fig. 11 the target's
IoU (f4); Fig. 12 its horizontal angle, angle difference and f3; Fig. 13 its color (f1); Fig. 14
the normalised features of the target and of everyone else over the frames of the blue run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from bench._report import pyplot
from bench.evaluation import FrameRecord

COLORS = {"corridor_blue": ("A (blue)", "tab:blue"), "corridor_white": ("B (white)", "tab:green"),
          "corridor_black": ("C (black)", "black")}


def _target_series(recs: Sequence[FrameRecord], key: str) -> tuple[np.ndarray, np.ndarray]:
    """Frame index and the value of ``key`` for the identifier's true target in each frame where it was seen."""
    xs, ys = [], []
    target = None
    for k, r in enumerate(recs):
        for p in r.people:
            if p["target"] and (target is None or p["id"] == target):
                target = p["id"] if target is None else target
                xs.append(k)
                ys.append(p[key])
    return np.asarray(xs), np.asarray(ys, dtype=np.float64)


def _others_series(recs: Sequence[FrameRecord], key: str, target_id: int) -> dict[int, tuple[list, list]]:
    out: dict[int, tuple[list, list]] = {}
    for k, r in enumerate(recs):
        for p in r.people:
            if p["id"] != target_id and p["id"] >= 0:
                xs, ys = out.setdefault(p["id"], ([], []))
                xs.append(k)
                ys.append(p[key])
    return out


def _stack(plt, path: Path, title: str, panels: Sequence[tuple[str, dict[str, tuple]]]) -> Path:
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.5, 2.4 * len(panels)), sharex=True, squeeze=False)
    for ax, (ylabel, series) in zip(axes[:, 0], panels):
        for name, (xs, ys, color) in series.items():
            ax.plot(xs, ys, ".", ms=2, label=name, color=color)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title)
    axes[0, 0].legend(loc="best", fontsize=8, markerscale=4)
    axes[-1, 0].set_xlabel("frame since selection")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def paper_figures(runs: dict[str, Sequence[FrameRecord]], folder: Path) -> list[Path]:
    """Figs. 10–14 from the records (kept with people) of one run per scenario; the paths written."""
    plt = pyplot()
    if plt is None or not runs:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    written = []

    def per_color(key: str, transform=lambda ys: ys) -> dict[str, tuple]:
        out = {}
        for scenario, recs in runs.items():
            name, color = COLORS.get(scenario, (scenario, None))
            xs, ys = _target_series(recs, key)
            out[name] = (xs, transform(ys), color)
        return out

    written.append(_stack(plt, folder / "fig10_height.png", "Height feature (Fig. 10)", [
        ("height (m)", per_color("height_m")),
        ("|h_tl − h| (cm)", per_color("height", lambda f: (1.0 - f) * 20.0)),
        ("f2 (normalised)", per_color("height"))]))
    written.append(_stack(plt, folder / "fig11_iou.png", "IoU feature (Fig. 11)", [("modified IoU f4", per_color("iou"))]))
    written.append(_stack(plt, folder / "fig12_location.png", "Localization feature (Fig. 12)", [
        ("θh (deg)", per_color("angle_deg")),
        ("|θh_tl − θh| (deg)", per_color("location", lambda f: (1.0 - f) * 30.0)),
        ("f3 (normalised)", per_color("location"))]))
    written.append(_stack(plt, folder / "fig13_color.png", "Color feature (Fig. 13)", [("area ratio f1", per_color("color"))]))
    scenario = "corridor_blue" if "corridor_blue" in runs else next(iter(runs))
    recs = runs[scenario]
    target_id = next((p["id"] for r in recs for p in r.people if p["target"]), -1)
    panels = []
    for key, label in (("location", "f3 location"), ("iou", "f4 IoU"), ("height", "f2 height"), ("color", "f1 color")):
        xs, ys = _target_series(recs, key)
        series = {"target": (xs, ys, "tab:blue")}
        for pid, (oxs, oys) in sorted(_others_series(recs, key, target_id).items()):
            series[f"person {pid}"] = (oxs, oys, None)
        panels.append((label, series))
    written.append(_stack(plt, folder / "fig14_features.png", f"Normalised features, target and others — {scenario} (Fig. 14)",
                          panels))
    return written
