"""Simulated depth against a real Kinect frame: how the codecs compress it, its holes, steps and patches.

    python bench/sim_depth.py [--scenario corridor_blue] [--frames 12] [--trail 2.0]

The real frame is ../shared/data/pcl_five_people/depth_mm.png (a Kinect looking down a corridor at five
people walking away: the following viewpoint). The simulated frames are ``--frames`` moments of the
scenario with the robot ``--trail`` m behind the target. Ratios: raw bytes over PNG at the codec's
``png_level`` (as sent on the wire), zstd level 3, and RVL (Wilson 2017: zero runs and zig-zag deltas in
4-bit variable-length nibbles, the depth codec of Azure Kinect/ROS compressed_depth's "rvl"; sized here,
not written). Also: invalid share, the step between neighbouring depth values near 2 and 4 m, and the
share of adjacent valid pixels that read the same value (flat patches, a structured-light sensor's mark).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from common.codecs import ImageCodec  # noqa: E402
from common.config import load_config  # noqa: E402
from robot_side.sim.rig import TrailRig  # noqa: E402
from robot_side.sim.world import SimWorld  # noqa: E402

DATA = Path(os.environ.get("HEELER_DATA", REPO.parent / "shared" / "data"))
REAL = DATA / "pcl_five_people" / "depth_mm.png"


def rvl_bytes(depth_mm: np.ndarray) -> int:
    """Size of the RVL encoding of a uint16 depth image (bytes, packed in 32-bit words)."""
    flat = depth_mm.ravel().astype(np.int64)
    nz = flat != 0
    edges = np.flatnonzero(np.diff(np.r_[0, nz.astype(np.int8), 0]))
    starts, ends = edges[::2], edges[1::2]
    zeros = starts - np.r_[0, ends[:-1]]
    counts = [zeros, ends - starts]
    if len(flat) > (ends[-1] if len(ends) else 0):  # trailing zeros: one more (zeros, 0) pair
        counts = [np.r_[zeros, len(flat) - (ends[-1] if len(ends) else 0)], np.r_[ends - starts, 0]]
    values = flat[nz]
    delta = values - np.r_[0, values[:-1]]
    zigzag = (delta << 1) ^ (delta >> 63)
    nibbles = sum(int(_nibbles(c).sum()) for c in counts) + int(_nibbles(zigzag).sum())
    return 4 * -(-nibbles // 8)


def _nibbles(x: np.ndarray) -> np.ndarray:
    """4-bit groups (3 data bits and a continuation bit each) to write non-negative integers."""
    bits = np.where(x > 0, np.floor(np.log2(np.maximum(x, 1))).astype(np.int64) + 1, 1)
    return (bits + 2) // 3


def stats(depth_mm: np.ndarray, codec: ImageCodec) -> dict[str, float]:
    import zstandard

    raw = depth_mm.nbytes
    d = depth_mm.astype(np.int64)
    both = (d[:, 1:] > 0) & (d[:, :-1] > 0)
    out = {"png": raw / len(codec.encode_depth(depth_mm)),
           "zstd": raw / len(zstandard.ZstdCompressor(level=3).compress(depth_mm.tobytes())),
           "rvl": raw / rvl_bytes(depth_mm), "invalid": float((d == 0).mean()),
           "equal_neighbours": float((d[:, 1:] == d[:, :-1])[both].mean())}
    for z in (2000, 4000):
        u = np.unique(d[(d > z - 150) & (d < z + 150)])
        out[f"step_{z // 1000}m_mm"] = float(np.median(np.diff(u))) if len(u) > 2 else float("nan")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="corridor_blue")
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--trail", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    cfg = load_config(None)
    codec = ImageCodec.from_config(cfg.codecs)
    rows = {}
    if REAL.is_file():
        rows["real Kinect (pcl_five_people)"] = stats(cv2.imread(str(REAL), cv2.IMREAD_UNCHANGED), codec)
    else:
        print(f"({REAL} not found: simulated figures only; set HEELER_DATA)")
    world = SimWorld.from_config(cfg, scenario=args.scenario, seed=args.seed)
    rig = TrailRig(world, distance_m=args.trail)
    end = world.walks[world.scenario.target_index].end_s
    sims = []
    for t in np.linspace(2.0, end, args.frames):
        world.advance(float(t) - world.time_s)
        rig.place()
        sims.append(stats(world.render(0).depth_mm, codec))
    keys = list(sims[0])
    rows[f"simulated ({args.scenario} seed {args.seed}, mean of {args.frames})"] = {
        k: float(np.nanmean([s[k] for s in sims])) for k in keys}
    rows["  min over the frames"] = {k: float(np.nanmin([s[k] for s in sims])) for k in keys}
    rows["  max over the frames"] = {k: float(np.nanmax([s[k] for s in sims])) for k in keys}
    print(f"{'':48s}" + "".join(f"{k:>17s}" for k in keys))
    for name, r in rows.items():
        print(f"{name:48s}" + "".join(f"{r[k]:17.3f}" for k in keys))
    return 0


if __name__ == "__main__":
    sys.exit(main())
