"""Are two checkouts' simulator frames the same to the bit? (speed work must not change what is drawn)

    python bench/sim_frames.py --against OLD_CHECKOUT [--frames 8]
    python bench/sim_frames.py --write digests.json      # this checkout's digests only

Renders ``--frames`` poses along the target's walk in five scenarios × two seeds (robot trailing by
2.4 m, or 1.6 m: near people are shaded on 2 × 2 cells), each pose three ways: the full frame (color,
depth, ids, the views and the truth message), ids only, and color and depth in the boxes of two people
(regions). A SHA-256 per pose of all of it, in this checkout and (``--against``) in a fresh process of the
other, and the poses whose digests differ.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

SCENARIOS = ("corridor_blue", "corridor_white", "pass_between_two", "target_hidden_2s", "side_by_side_opposite")
SEEDS = (0, 3)


def digests(frames: int) -> dict[str, str]:
    """Pose label → SHA-256 of what the renderer made there (this process's code)."""
    import cv2

    from common.config import load_config
    from robot_side.sim.rig import TrailRig
    from robot_side.sim.world import SimWorld

    cv2.setNumThreads(1)
    out = {}
    for scenario in SCENARIOS:
        for seed in SEEDS:
            world = SimWorld.from_config(load_config(None), scenario=scenario, seed=seed)
            rig = TrailRig(world, distance_m=1.6 if seed else 2.4)
            end = world.walks[world.scenario.target_index].end_s
            for i in range(frames):
                world.advance(end / (frames + 1))
                rig.place()
                f = world.render(1000 + i)
                h = hashlib.sha256()
                for image in (f.color, f.depth_mm, f.ids):
                    h.update(image.tobytes())
                h.update(repr(f.rendered.views).encode())
                h.update(repr(f.truth).encode())
                r = world.renderer
                ids = r.render(world.pose(), world.looks, world.states(), 77 + i, color=False, depth=False)
                h.update(ids.ids.tobytes())
                h.update(repr(ids.views).encode())
                boxes = [(int(v.box[0]), int(v.box[1]), int(v.box[2]) + 1, int(v.box[3]) + 1)
                         for v in ids.views if v.visible_px][:2]
                part = r.render(world.pose(), world.looks, world.states(), 99 + i, color_regions=boxes,
                                depth_regions=boxes)
                for image in (part.color, part.depth_mm, part.ids):
                    h.update(image.tobytes())
                out[f"{scenario} seed {seed} pose {i}"] = h.hexdigest()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=8, help="poses per scenario and seed (default 8)")
    ap.add_argument("--against", type=Path, metavar="DIR", help="compare with the checkout in DIR")
    ap.add_argument("--write", type=Path, metavar="FILE", help="write this checkout's digests (JSON)")
    args = ap.parse_args()
    here = digests(args.frames)
    if args.write is not None:
        args.write.write_text(json.dumps(here, indent=1))
    if args.against is None:
        print(f"{len(here)} poses digested")
        return
    code = f"import json, sys; sys.path.insert(0, '.'); from bench.sim_frames import digests; " \
           f"print(json.dumps(digests({args.frames})))"
    if not (args.against / "bench" / "sim_frames.py").exists():  # an older checkout: run this file's code there
        code = Path(__file__).read_text().split("\n\ndef main()")[0] + \
            f"\nimport json\nprint(json.dumps(digests({args.frames})))\n"
    out = subprocess.run([sys.executable, "-c", code], cwd=args.against, capture_output=True, text=True, check=True)
    there = json.loads(out.stdout.strip().splitlines()[-1])
    differ = [k for k in here if there.get(k) != here[k]]
    print(f"{len(here)} poses ({len(SCENARIOS)} scenarios x {len(SEEDS)} seeds x {args.frames}): "
          f"{len(here) - len(differ)} identical to the bit with {args.against}, {len(differ)} differ")
    for k in differ:
        print(f"  differs: {k}")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
