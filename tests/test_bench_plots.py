"""bench/plots.py: the paper's Figs. 10–14 with a colour per person and each shirt in its own colour, and
``heeler bench paper --plots`` refused at start (exit 2, naming the install) when matplotlib is missing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from matplotlib.colors import to_rgb

from bench import plots
from bench.evaluation import FrameRecord
from tests.conftest import REPO


def records(n: int = 20, others: tuple[int, ...] = (1, 2, 3)) -> list[FrameRecord]:
    """A run's frames: the target (id 0) and ``others`` beside it, each with features of their own."""
    out = []
    for k in range(n):
        people = [{"id": pid, "target": pid == 0, "color": 0.9 - 0.1 * pid, "height": 0.8, "location": 0.5,
                   "iou": 0.4, "height_m": 1.7 + 0.05 * pid, "angle_deg": 3.0 * pid, "score": 0.5}
                  for pid in (0, *others)]
        out.append(FrameRecord(k, k / 30, "tracking", 0, True, True, True, (0.0, 0.0), (1.0, 0.0), people))
    return out


def luminance(colour: str) -> float:
    r, g, b = to_rgb(colour)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def test_every_person_has_a_colour_of_their_own_and_none_is_the_targets() -> None:
    ids = list(range(1, 40))
    styles = plots.person_styles(ids)
    looks = {(to_rgb(s["color"]), s["marker"]) for s in styles.values()}
    assert len(looks) == len(ids)
    assert to_rgb(plots.TARGET_STYLE["color"]) not in {to_rgb(s["color"]) for s in styles.values()}


def test_fig14_draws_the_target_and_each_person_in_distinct_colours() -> None:
    plt = plots.require_pyplot()
    fig = plots.figure(plt, "fig14", plots.features_panels(records(others=(1, 2, 3, 4))))
    try:
        for ax in fig.axes:
            lines = {line.get_label(): line for line in ax.get_lines()}
            assert set(lines) == {"target", "person 1", "person 2", "person 3", "person 4"}
            colours = [to_rgb(line.get_color()) for line in lines.values()]
            assert len(set(colours)) == len(colours)  # "target" and "person 1" were one blue
            assert to_rgb(lines["target"].get_color()) == to_rgb(plots.TARGET_STYLE["color"])
    finally:
        plt.close(fig)


def test_shirts_are_drawn_in_their_own_colour_white_as_light_grey_with_an_outline(tmp_path: Path) -> None:
    runs = {s: records() for s in ("corridor_blue", "corridor_white", "corridor_black")}
    written = plots.paper_figures(runs, tmp_path)
    assert [p.name for p in written] == ["fig10_height.png", "fig11_iou.png", "fig12_location.png",
                                         "fig13_color.png", "fig14_features.png"]
    assert all(p.stat().st_size > 5000 for p in written)
    plt = plots.require_pyplot()
    name, white = plots.shirt_style("corridor_white")
    fig = plots.figure(plt, "fig13", [("f1", {name: ([0, 1], [0.5, 0.6], white)})])
    try:
        line = fig.axes[0].get_lines()[0]
        assert luminance(line.get_markerfacecolor()) > 0.8  # white shows as white, not green
        assert luminance(line.get_markeredgecolor()) < 0.5  # ... with an outline that shows on a white page
    finally:
        plt.close(fig)
    assert luminance(plots.shirt_style("corridor_black")[1]["color"]) < 0.1
    assert to_rgb(plots.shirt_style("corridor_blue")[1]["color"])[2] > 0.5


def test_plots_without_matplotlib_are_refused_before_the_bench_runs(tmp_path: Path) -> None:
    out = tmp_path / "runs.json"
    hide = ("import sys; sys.modules['matplotlib'] = None; from common.cli import main; "
            f"sys.exit(main(['bench', 'paper', '--runs', '1', '--jobs', '1', '--json', {str(out)!r}, "
            f"'--plots', {str(tmp_path / 'plots')!r}]))")
    proc = subprocess.run([sys.executable, "-c", hide], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert 'pip install -e ".[test]"' in proc.stderr
    assert not out.exists() and not (tmp_path / "plots").exists()  # nothing ran

