"""The floor tracker's per-frame CPU time against another version of its module, side by side in one run.

    git show main:workstation_side/tracking/floor.py > /tmp/floor_base.py
    python bench/tracker_ab.py /tmp/floor_base.py [--rounds 21]

The other ``floor.py`` is loaded under its own name and imports everything else from this tree, so it
compares a change to that one file (the rest must still offer what it uses). Both run the cost scenes of
``bench/tracker.py --sections cost`` (5 and 10 people, 30 frames), interleaved round by round; medians of
``thread_time`` per frame.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.tracker import cost_scene  # noqa: E402
from common.config import load_config  # noqa: E402
from workstation_side.tracking import FrameContext  # noqa: E402
from workstation_side.tracking import floor as this_floor  # noqa: E402


def load_module(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location("floor_base", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"{path}: not a Python module")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", type=Path, help="the other version of workstation_side/tracking/floor.py")
    parser.add_argument("--rounds", type=int, default=21)
    args = parser.parse_args()
    base = load_module(args.base)
    cfg = load_config(None)
    for n in (5, 10):
        color, depth, frames = cost_scene(n)

        def run(module: ModuleType) -> None:
            tracker = module.FloorTracker.from_config(cfg)
            for k, d in enumerate(frames):
                tracker.update(d, FrameContext(k * 33_000_000, color, depth))

        times: dict[str, list[float]] = {"base": [], "this": []}
        for _ in range(args.rounds):
            for name, module in (("base", base), ("this", this_floor)):
                t0 = time.thread_time()
                run(module)
                times[name].append((time.thread_time() - t0) / len(frames) * 1e3)
        b, t = float(np.median(times["base"])), float(np.median(times["this"]))
        print(f"{n:>3} people: base {b:.2f} ms, this tree {t:.2f} ms a frame, base/this {b / t:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
