"""Quick looks at a scenario: rendered streams to PNGs or a video, and the contact sheet.

Both use the scripted :class:`TrailRig` (the robot placed behind the target on its path),
so a reader sees what a follower would see, without any controller.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterator, Sequence

import cv2
import numpy as np

from common import messages as m
from common.config import HeelerConfig
from common.depth_colors import depth_colormap
from common.errors import ConfigError
from robot_side.sim.rig import TrailRig
from robot_side.sim.world import SimFrame, SimWorld

log = logging.getLogger(__name__)
VIDEO_SUFFIXES = {".mp4": "mp4v", ".avi": "MJPG"}


def depth_view(depth_mm: np.ndarray, *, max_mm: int = 8000) -> np.ndarray:
    """A depth image in heeler's one depth colour map (the page's: near red, far blue, invalid black)."""
    return depth_colormap(depth_mm, max_m=max_mm / 1000.0)


def side_by_side(f: SimFrame) -> np.ndarray:
    return np.hstack([f.color, depth_view(f.depth_mm)])


def trail_frames(world: SimWorld, *, frames: int | None = None, fps: float = 30.0) -> Iterator[SimFrame]:
    """Frames of the scenario with the robot trailing the target."""
    rig = TrailRig(world)
    n = frames if frames is not None else int(world.scenario.spec.duration_s * fps)
    for _ in range(n):
        world.advance(1.0 / fps)
        rig.place()
        yield world.render(m.now_ns())


def write_look(world: SimWorld, out: Path, *, frames: int | None, every: int = 1, fps: float = 30.0) -> int:
    """Write color|depth frames as PNGs into a folder, or as a video when ``out`` ends in .mp4/.avi."""
    writer = None
    if out.suffix.lower() in VIDEO_SUFFIXES:
        out.parent.mkdir(parents=True, exist_ok=True)
    else:
        out.mkdir(parents=True, exist_ok=True)
    written = 0
    try:
        for i, f in enumerate(trail_frames(world, frames=frames, fps=fps)):
            if i % every:
                continue
            img = side_by_side(f)
            if out.suffix.lower() in VIDEO_SUFFIXES:
                if writer is None:
                    writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*VIDEO_SUFFIXES[out.suffix.lower()]),
                                             fps / every, (img.shape[1], img.shape[0]))
                    if not writer.isOpened():
                        raise ConfigError("--look", str(out), "OpenCV cannot write this video; write PNGs to a folder")
                writer.write(img)
            else:
                cv2.imwrite(str(out / f"{f.frame:05d}_color.png"), f.color)
                cv2.imwrite(str(out / f"{f.frame:05d}_depth.png"), f.depth_mm)
            written += 1
    finally:
        if writer is not None:
            writer.release()
    return written


def sheet_times(world: SimWorld) -> list[float]:
    """Moments worth a look: the start, and three points of the target's walk."""
    end = world.walks[world.scenario.target_index].end_s
    return [2.0, 0.5 * end, 0.62 * end, 0.86 * end]


def contact_sheet(cfg: HeelerConfig, scenarios: Sequence[str], out: Path, *, scale: float = 0.3,
                  trail_m: float = 2.6, times: Sequence[float] | None = None) -> Path:
    """One row per scenario: its moments (``times`` in seconds, else :func:`sheet_times`), color and depth
    side by side, the robot ``trail_m`` behind the target. A time past a scenario's end is a ConfigError."""
    rows = []
    for name in scenarios:
        world = SimWorld.from_config(cfg, scenario=name)
        rig = TrailRig(world, distance_m=trail_m)
        duration = world.scenario.spec.duration_s
        late = [t for t in times or () if t > duration]
        if late:
            raise ConfigError("--at", ",".join(f"{t:g}" for t in late),
                              f"{name} lasts {duration:g} s: give times from 0 to {duration:g}")
        tiles = []
        for t in sorted(times) if times else sheet_times(world):
            world.advance(t - world.time_s)
            rig.place()
            f = world.render(m.now_ns())
            tile = cv2.resize(side_by_side(f), None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
            cv2.putText(tile, f"t={t:.3g}s", (4, tile.shape[0] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1)
            tiles.append(tile)
        row = np.hstack(tiles)
        label = np.zeros((18, row.shape[1], 3), dtype=np.uint8)
        cv2.putText(label, f"{name} (seed {world.scenario.seed}): {world.scenario.spec.description}"[:150], (4, 13),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1)
        rows.append(np.vstack([label, row]))
    out.parent.mkdir(parents=True, exist_ok=True)
    params = [cv2.IMWRITE_JPEG_QUALITY, 75] if out.suffix.lower() in (".jpg", ".jpeg") else [cv2.IMWRITE_PNG_COMPRESSION, 9]
    cv2.imwrite(str(out), np.vstack(rows), params)
    return out
