"""PNG figures like the paper's Figs. 10–14, from the frame records of one run per shirt color.

Fig. 10 height of the target, its difference from the learnt height, and f2; Fig. 11 the target's
IoU (f4); Fig. 12 its horizontal angle, angle difference and f3; Fig. 13 its color (f1); Fig. 14
the normalised features of the target and of everyone else over the frames of the blue run.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from bench.evaluation import FrameRecord
from common.errors import HeelerError

# Each run's series in its shirt's own colour; a white shirt as light grey with a dark outline, so it shows.
SHIRTS = {"corridor_blue": ("A (blue)", {"color": "tab:blue"}),
          "corridor_white": ("B (white)", {"color": "#dddddd", "markeredgecolor": "#555555", "markeredgewidth": 0.6}),
          "corridor_black": ("C (black)", {"color": "black"})}
# Fig. 14: the target in the page's target green, everyone else a colour of their own (none of them green).
TARGET_STYLE = {"color": "#2ecc40", "markeredgecolor": "#1a7a26", "markeredgewidth": 0.6}
OTHERS = ("tab:red", "tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray", "tab:olive",
          "tab:cyan", "black")
MARKERS = ("o", "s", "^", "D", "v")  # after the colours run out: the next marker shape


class PlotsUnavailable(HeelerError):
    """``--plots`` without matplotlib: said before the bench runs, with what to install."""


def require_pyplot() -> Any:
    """matplotlib.pyplot with a file-only backend; PlotsUnavailable (exit 2) naming the install when it is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotsUnavailable('--plots needs matplotlib: pip install -e ".[test]" (the README\'s install) or '
                               "pip install matplotlib") from None
    return plt


def shirt_style(scenario: str) -> tuple[str, dict[str, Any]]:
    """A run's label and its marker style: its shirt's colour (unknown scenarios: the default cycle)."""
    return SHIRTS.get(scenario, (scenario, {}))


def person_styles(person_ids: Sequence[int]) -> dict[int, dict[str, Any]]:
    """A marker style of its own for each person beside the target (colour, then shape once colours run out)."""
    styles = ({"color": c, "marker": mk} for mk, c in itertools.product(MARKERS, OTHERS))
    return {pid: next(styles) for pid in sorted(set(person_ids))}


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


def _stack(plt: Any, path: Path, title: str, panels: Sequence[tuple[str, dict[str, tuple]]]) -> Path:
    fig = figure(plt, title, panels)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure(plt: Any, title: str, panels: Sequence[tuple[str, dict[str, tuple]]]) -> Any:
    """Panels stacked over one frame axis; each series is (xs, ys, marker style)."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.5, 2.4 * len(panels)), sharex=True, squeeze=False)
    for ax, (ylabel, series) in zip(axes[:, 0], panels):
        for name, (xs, ys, style) in series.items():
            ax.plot(xs, ys, linestyle="none", **{"marker": "o", "ms": 2.5, **style}, label=name)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title)
    axes[0, 0].legend(loc="best", fontsize=8, markerscale=3)
    axes[-1, 0].set_xlabel("frame since selection")
    fig.tight_layout()
    return fig


def features_panels(recs: Sequence[FrameRecord]) -> list[tuple[str, dict[str, tuple]]]:
    """Fig. 14's panels: each normalised feature of the target and of everyone else, a colour per person."""
    target_id = next((p["id"] for r in recs for p in r.people if p["target"]), -1)
    panels = []
    for key, label in (("location", "f3 location"), ("iou", "f4 IoU"), ("height", "f2 height"), ("color", "f1 color")):
        xs, ys = _target_series(recs, key)
        others = _others_series(recs, key, target_id)
        styles = person_styles(list(others))
        series = {"target": (xs, ys, TARGET_STYLE)}
        for pid, (oxs, oys) in sorted(others.items()):
            series[f"person {pid}"] = (oxs, oys, styles[pid])
        panels.append((label, series))
    return panels


def paper_figures(runs: dict[str, Sequence[FrameRecord]], folder: Path) -> list[Path]:
    """Figs. 10–14 from the records (kept with people) of one run per scenario; the paths written."""
    if not runs:
        return []
    plt = require_pyplot()
    folder.mkdir(parents=True, exist_ok=True)
    written = []

    def per_color(key: str, transform=lambda ys: ys) -> dict[str, tuple]:
        out = {}
        for scenario, recs in runs.items():
            name, style = shirt_style(scenario)
            xs, ys = _target_series(recs, key)
            out[name] = (xs, transform(ys), style)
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
    written.append(_stack(plt, folder / "fig14_features.png",
                          f"Normalised features, target and others — {scenario} (Fig. 14)",
                          features_panels(runs[scenario])))
    return written
