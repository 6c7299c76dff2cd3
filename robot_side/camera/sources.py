"""Where the robot's frames come from when no RGB-D driver is in use.

A source yields ``(color_bgr, depth_mm_or_None)`` pairs — or ``(color, depth, stamp_ns)``
when the source itself knows when the frame was taken (the simulator stamps its truth with
the same time) — and the streamer paces, stamps, compresses and publishes them. Sources: a generated moving scene (no files needed), a
folder of images with an optional folder of 16-bit depth PNGs, a video file. A folder's or video's
size (and a video's frame rate) becomes the camera's unless the configuration states another
(:func:`common.source_camera.resolve_camera`, called by ``heeler robot`` before the devices are built).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator, Protocol

import cv2
import numpy as np

from common.config import HeelerConfig
from common.errors import ConfigError
from common.source_camera import image_files

Frame = tuple  # (color, depth | None) or (color, depth | None, stamp_ns)


class FrameSource(Protocol):
    def frames(self) -> Iterator[Frame]: ...


class GeneratedSource:
    """A synthetic scene: a textured background and walking boxes with matching depth.

    Deterministic for a frame index, so a test can regenerate exactly what was sent.
    """

    def __init__(self, width: int, height: int, *, loop: bool = True, length: int = 300) -> None:
        self.width, self.height, self.loop, self.length = width, height, loop, length
        yy, xx = np.mgrid[0:height, 0:width]
        self._base = np.stack([(xx * 255 // max(1, width - 1)), (yy * 255 // max(1, height - 1)),
                               ((xx + yy) * 127 // max(1, width + height))], axis=-1).astype(np.uint8)
        self._floor_mm = (3000 + 2000 * (yy / max(1, height - 1))).astype(np.uint16)

    def frame(self, i: int) -> Frame:
        color = np.roll(self._base, shift=(i * 3) % self.width, axis=1).copy()
        depth = self._floor_mm.copy()
        for k, shade in enumerate(((40, 40, 200), (200, 60, 40), (60, 180, 60))):
            cx = int((0.2 + 0.3 * k) * self.width + 40 * np.sin(0.05 * i + k))
            w, h = self.width // 8, self.height // 2
            x0, y0 = max(0, cx - w // 2), self.height // 4
            color[y0:y0 + h, x0:x0 + w] = shade
            depth[y0:y0 + h, x0:x0 + w] = 1500 + 700 * k
        depth[::37, ::41] = 0  # holes, as a real depth camera has
        return color, depth

    def frames(self) -> Iterator[Frame]:
        i = 0
        while self.loop or i < self.length:
            yield self.frame(i)
            i += 1


class FolderSource:
    """Color images from a folder (sorted by name), depth PNGs from another, paired by order."""

    def __init__(self, color_dir: Path, depth_dir: Path | None = None, *, loop: bool = True,
                 size: tuple[int, int] | None = None, config_path: str = "config") -> None:
        self.color_files = image_files(color_dir, "camera_source.color", config_path)
        self.depth_files = image_files(depth_dir, "camera_source.depth", config_path) if depth_dir else None
        if self.depth_files is not None and len(self.depth_files) != len(self.color_files):
            raise ConfigError(config_path, "camera_source.depth",
                              f"= \"{depth_dir}\": has {len(self.depth_files)} images, color has {len(self.color_files)}")
        self.loop = loop
        self.size = size

    def frames(self) -> Iterator[Frame]:
        while True:
            for i, path in enumerate(self.color_files):
                color = cv2.imread(str(path), cv2.IMREAD_COLOR)
                if color is None:
                    raise ConfigError(str(path), "", "cannot be read as an image")
                depth = None
                if self.depth_files is not None:
                    depth = cv2.imread(str(self.depth_files[i]), cv2.IMREAD_UNCHANGED)
                    if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
                        raise ConfigError(str(self.depth_files[i]), "", "is not a 16-bit single-channel PNG")
                yield color, depth
            if not self.loop:
                return


class VideoSource:
    """Frames of a video file through OpenCV (no depth)."""

    def __init__(self, path: Path, *, loop: bool = True, config_path: str = "config") -> None:
        if not path.is_file():
            raise ConfigError(config_path, "camera_source.color", f"= \"{path}\": no such video file")
        self.path, self.loop = path, loop

    def frames(self) -> Iterator[Frame]:
        while True:
            cap = cv2.VideoCapture(str(self.path))
            n = 0
            while True:
                ok, frame = cap.read()
                if not ok:
                    break
                n += 1
                yield frame, None
            cap.release()
            if n == 0:
                raise ConfigError(str(self.path), "", "OpenCV reads no frames from this video")
            if not self.loop:
                return


def make_source(cfg: HeelerConfig, *, config_path: str = "config") -> FrameSource:
    """The frame source the [camera_source] section asks for."""
    cs = cfg.camera_source
    if cs.kind == "generated":
        return GeneratedSource(cfg.camera.width, cfg.camera.height, loop=cs.loop)
    if cs.kind == "folder":
        assert cs.color is not None
        return FolderSource(cs.color, cs.depth, loop=cs.loop, config_path=config_path)
    assert cs.color is not None
    return VideoSource(cs.color, loop=cs.loop, config_path=config_path)
