"""The camera a folder or video source really is: its image size, and a video's own frame rate.

``[camera] width/height`` describe the camera every angle and height downstream is computed for, so a
folder of images or a video of another size must either become the camera (when the configuration did
not state a size) or be refused at start with exit 2 (when it did: the user insists). A video plays at
its own frame rate unless ``camera.fps`` is stated. Both the robot (which streams the files) and a
workstation reading the same configuration on the same host resolve it alike, so they agree without
being told twice.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cv2

from common.config import HeelerConfig
from common.config.loader import with_given
from common.errors import ConfigError

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp"}
MAX_FPS = 240.0  # the camera.fps bound


def image_files(folder: Path, key: str, config_path: str) -> list[Path]:
    """The images of ``folder`` sorted by name; ConfigError (naming ``key``) when there is none."""
    if not folder.is_dir():
        raise ConfigError(config_path, key, f"= \"{folder}\": no such folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise ConfigError(config_path, key, f"= \"{folder}\": contains no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return files


def _image_size(path: Path) -> tuple[int, int]:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ConfigError(str(path), "", "cannot be read as an image")
    return int(img.shape[1]), int(img.shape[0])


def folder_size(cfg: HeelerConfig, config_path: str) -> tuple[int, int]:
    """(width, height) of the first color image; its depth folder must hold images of the same size."""
    cs = cfg.camera_source
    assert cs.color is not None
    first = image_files(cs.color, "camera_source.color", config_path)[0]
    size = _image_size(first)
    if cs.depth is not None:
        depth_first = image_files(cs.depth, "camera_source.depth", config_path)[0]
        if _image_size(depth_first) != size:
            w, h = _image_size(depth_first)
            raise ConfigError(config_path, "camera_source.depth",
                              f"= \"{cs.depth}\": {depth_first.name} is {w}x{h}, the color images {size[0]}x{size[1]}")
    return size


def video_geometry(path: Path, config_path: str) -> tuple[int, int, float | None]:
    """(width, height, frames per second or None when the file does not say) of a video OpenCV reads."""
    if not path.is_file():
        raise ConfigError(config_path, "camera_source.color", f"= \"{path}\": no such video file")
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise ConfigError(str(path), "", "OpenCV cannot open this video")
        w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        if w <= 0 or h <= 0:
            ok, frame = cap.read()
            if not ok:
                raise ConfigError(str(path), "", "OpenCV reads no frames from this video")
            h, w = frame.shape[:2]
    finally:
        cap.release()
    return w, h, (fps if math.isfinite(fps) and 0.0 < fps <= MAX_FPS else None)


def resolve_camera(cfg: HeelerConfig, *, config_path: str = "config", elsewhere_ok: bool = False) -> HeelerConfig:
    """``cfg`` whose camera is the folder's or video's size (and the video's rate unless camera.fps is stated);
    ConfigError when camera.width/height are stated and differ from the files. Other sources: ``cfg``.

    ``elsewhere_ok`` (a workstation): files that are not on this host are the robot's business; ``cfg`` as is."""
    kind = cfg.camera_source.kind
    if kind not in ("folder", "video"):
        return cfg
    assert cfg.camera_source.color is not None
    if elsewhere_ok and not cfg.camera_source.color.exists():
        return cfg
    if kind == "folder":
        (w, h), fps = folder_size(cfg, config_path), None
    else:
        w, h, fps = video_geometry(cfg.camera_source.color, config_path)
    cam = cfg.camera
    stated = [k for k in ("camera.width", "camera.height") if cfg.is_given(k)]
    if stated and (cam.width, cam.height) != (w, h):
        raise ConfigError(config_path, "/".join(stated),
                          f"= {cam.width}x{cam.height}, but {cfg.camera_source.color} is {w}x{h} (leave "
                          "camera.width/height out to take the size from the files)")
    changes = {"width": w, "height": h}
    if fps is not None and not cfg.is_given("camera.fps"):
        changes["fps"] = fps
    if all(getattr(cam, k) == v for k, v in changes.items()):
        return cfg
    return with_given(dataclasses.replace(cfg, camera=dataclasses.replace(cam, **changes)), cfg.given)
