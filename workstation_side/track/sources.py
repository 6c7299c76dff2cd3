"""What ``heeler track`` reads: a video, a folder of images (with an optional folder of depth PNGs) or a
heeler bag, as camera frames in order with their size, frame rate and stamps.

* **video** (any file OpenCV opens): its own size and frame rate; frame n (1-based) is stamped n / fps.
* **image folder**: the images sorted by name (``.png .jpg .jpeg .bmp``), or those of its ``frames/``,
  ``img1/`` (MOTChallenge), ``color/`` or ``rgb/`` subfolder; depth from ``depth=`` (16-bit PNGs in mm,
  paired by order). A folder has no frame rate: ``seqinfo.ini``'s ``frameRate`` (MOTChallenge) when there
  is one, else the caller's (``--fps``, else ``camera.fps``). A Tsai ``calib.xml`` in the folder (TUD,
  PETS) is the camera that took it (:mod:`workstation_side.track.calibration`): its focal lengths, principal
  point, height and tilt replace the configured camera's.
* **heeler bag** (a rosbag2 folder or one ``.mcap``, :mod:`common.recording`): colour and depth paired by
  stamp as the workstation pairs them (:class:`common.frames.FramePairer`), the recorded stamps, and the
  odometry that came before each frame (the floor tracker puts people in the odometry frame). The camera
  is the one the bag's ``camera_info`` describes; its rate is measured from the colour stamps.
"""

from __future__ import annotations

import configparser
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Collection, Iterator

import cv2
import numpy as np

from common import keys
from common import messages as m
from common.camera import intrinsics_from_camera_info
from common.codecs import ImageCodec
from common.config import HeelerConfig
from common.errors import HeelerError, WireError
from common.frames import CameraFrame, FramePairer
from common.recording.bag import Bag, header_stamp_ns
from common.transport import BadInput
from workstation_side.track.calibration import find_calibration, tsai_camera_settings

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
IMAGE_SUBFOLDERS = ("frames", "img1", "color", "rgb")


class InputError(HeelerError):
    """An input ``heeler track`` cannot read: missing, empty, unreadable, or images of different sizes."""


@dataclass(frozen=True)
class InputFrame:
    """One frame of the input: its 1-based number, the decoded images, and the odometry that came before it."""

    number: int
    frame: CameraFrame
    odometry: tuple[Any, ...] = ()


@dataclass
class Input:
    """An opened input: what it is, its size and rate, how many frames (None: unknown), and its frames."""

    kind: str            # "video", "images" or "bag"
    path: Path
    width: int
    height: int
    fps: float
    frames: int | None
    fps_source: str      # where the rate came from ("the video", "seqinfo.ini", "--fps", "camera.fps", "stamps")
    camera_info: Any = None  # a bag's colour CameraInfo
    calibration: Path | None = None  # an image folder's calib.xml (the camera that took the sequence)
    unpaired: int = 0        # a bag's images that never met their partner (counted once the frames are read)
    # Images that do not decode, of the wrong size, messages that do not deserialise: counted, logged, dropped
    # (an image folder keeps its numbering: the frame after a dropped one is still number n + 1).
    bad: BadInput = field(default_factory=lambda: BadInput(log_period_s=5.0), repr=False)
    _iterate: Any = field(default=None, repr=False)

    def __iter__(self) -> Iterator[InputFrame]:
        return self._iterate()

    def camera_config(self, cfg: HeelerConfig, *, keep: Collection[str] = ()) -> HeelerConfig:
        """``cfg`` with the camera this input was taken with: its size (the field of view kept), and a bag's
        intrinsics from its camera_info, an image folder's calibration (intrinsics, height, tilt);
        ``camera.fps`` is the input's rate.

        ``keep`` names ``[camera]`` settings the user gave explicitly (``--set camera.pitch_deg=3``): a
        calibration or camera_info does not override what someone asked for by name. The size and the rate
        are the input's own and are always taken from it."""
        found: dict[str, Any] = {}
        if self.camera_info is not None:
            intr = intrinsics_from_camera_info(self.camera_info)
            if intr.fx > 0 and intr.fy > 0:
                found.update(fx=intr.fx, fy=intr.fy, cx=intr.cx, cy=intr.cy)
        if self.calibration is not None:
            found.update(tsai_camera_settings(self.calibration))
        changes: dict[str, Any] = {k: v for k, v in found.items() if k not in keep}
        changes.update(width=self.width, height=self.height, fps=self.fps)
        return dataclasses.replace(cfg, camera=dataclasses.replace(cfg.camera, **changes))


def stamp_of(number: int, fps: float) -> int:
    """The stamp (ns) of frame ``number`` (1-based) of an input without stamps of its own."""
    return round(number * 1e9 / fps)


def open_input(path: str | Path, *, depth: str | Path | None = None, fps: float | None = None,
               default_fps: float = 30.0, robot: str | None = None) -> Input:
    """Open ``path`` as a video, an image folder or a heeler bag (told apart by what is there)."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file or folder")
    if depth is not None and not _is_image_folder(p):
        raise InputError(f"--depth goes with an image folder, and {p} is not one")
    if p.suffix == ".mcap" or (p.is_dir() and (any(p.glob("*.mcap")) or (p / "metadata.yaml").exists())):
        return _open_bag(p, robot=robot)
    if p.is_dir():
        return _open_images(p, None if depth is None else Path(depth), fps=fps, default_fps=default_fps)
    return _open_video(p, fps=fps)


# -- videos ----------------------------------------------------------------------------------------

def _open_video(path: Path, *, fps: float | None) -> Input:
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise InputError(f"{path}: OpenCV cannot open this as a video (nor is it an image folder or a bag)")
        ok, first = cap.read()
        if not ok:
            raise InputError(f"{path}: OpenCV reads no frame from this video")
        own_fps = float(cap.get(cv2.CAP_PROP_FPS))
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        cap.release()
    has_rate = np.isfinite(own_fps) and 0.0 < own_fps <= 240.0
    rate, source = (fps, "--fps") if fps is not None else (own_fps, "the video") if has_rate else (30.0, "default")
    h, w = first.shape[:2]

    opened = Input("video", path, w, h, rate, count if count > 0 else None, source)

    def frames() -> Iterator[InputFrame]:
        cap = cv2.VideoCapture(str(path))
        try:
            n = 0
            while True:
                ok, image = cap.read()
                if not ok:
                    return
                n += 1
                if _right_size(opened, path, n, image, w, h):
                    yield InputFrame(n, CameraFrame(stamp_of(n, rate), n, image, None))
        finally:
            cap.release()

    opened._iterate = frames
    return opened


# -- image folders ---------------------------------------------------------------------------------

def _images_in(folder: Path) -> list[Path]:
    return sorted(q for q in folder.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES and q.is_file())


def _is_image_folder(p: Path) -> bool:
    return p.is_dir() and (bool(_images_in(p)) or any((p / s).is_dir() and _images_in(p / s) for s in IMAGE_SUBFOLDERS))


def _seqinfo_fps(folder: Path) -> float | None:
    ini = folder / "seqinfo.ini"
    if not ini.is_file():
        return None
    parser = configparser.ConfigParser()
    try:
        parser.read(ini)
        rate = parser.getfloat("Sequence", "frameRate")
    except (configparser.Error, ValueError):
        return None
    return rate if 0.0 < rate <= 240.0 else None


def _open_images(folder: Path, depth_dir: Path | None, *, fps: float | None, default_fps: float) -> Input:
    files = _images_in(folder)
    if not files:
        sub = next((folder / s for s in IMAGE_SUBFOLDERS if (folder / s).is_dir() and _images_in(folder / s)), None)
        if sub is None:
            raise InputError(f"{folder}: no images in it ({' '.join(IMAGE_SUFFIXES)}), nor in a subfolder "
                             f"{', '.join(IMAGE_SUBFOLDERS)}; no .mcap either")
        files = _images_in(sub)
    depth_files = None
    if depth_dir is not None:
        if not depth_dir.is_dir() or not _images_in(depth_dir):
            raise InputError(f"--depth {depth_dir}: not a folder of depth PNGs")
        depth_files = _images_in(depth_dir)
        if len(depth_files) != len(files):
            raise InputError(f"--depth {depth_dir}: {len(depth_files)} images, but {len(files)} colour images")
    first = _read_color(files[0])
    h, w = first.shape[:2]
    seq = _seqinfo_fps(folder)
    rate, source = ((fps, "--fps") if fps is not None else (seq, "seqinfo.ini") if seq is not None
                    else (default_fps, "camera.fps"))

    opened = Input("images", folder, w, h, rate, len(files), source, calibration=find_calibration(folder))

    def frames() -> Iterator[InputFrame]:
        for n, path in enumerate(files, start=1):
            try:
                image = first if n == 1 else _read_color(path)
                d = None if depth_files is None else _read_depth(depth_files[n - 1], w, h)
            except InputError as exc:
                opened.bad.record(str(folder), str(exc))
                continue
            if _right_size(opened, path, n, image, w, h):
                yield InputFrame(n, CameraFrame(stamp_of(n, rate), n, image, d))

    opened._iterate = frames
    return opened


def _read_color(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"{path}: cannot be read as an image")
    return image


def _read_depth(path: Path, w: int, h: int) -> np.ndarray:
    depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
        raise InputError(f"{path}: not a 16-bit single-channel depth PNG (millimetres, 0 = no depth)")
    if depth.shape != (h, w):
        raise InputError(f"{path}: depth is {depth.shape[1]}x{depth.shape[0]}, the colour images {w}x{h}")
    return depth


def _right_size(opened: Input, path: Path, n: int, image: np.ndarray, w: int, h: int) -> bool:
    """Whether frame ``n`` has the first frame's size (if not, it is counted as bad input)."""
    if image.shape[:2] == (h, w):
        return True
    opened.bad.record(str(opened.path), f"{path}: frame {n} is {image.shape[1]}x{image.shape[0]}, the first {w}x{h}")
    return False


# -- heeler bags -----------------------------------------------------------------------------------

def _robot_of(topic: str, name: str) -> str | None:
    """The namespace of a bag topic ``/<ns>/<name>`` ("" for ``/<name>``; None if it is another topic)."""
    t = topic.strip("/")
    return t[: -len(name) - 1] if t.endswith("/" + name) else ("" if t == name else None)


def _open_bag(path: Path, *, robot: str | None) -> Input:
    bag = Bag(path)
    colours: dict[str, list[Any]] = {}  # namespace → colour messages' (first message, stamps)
    infos: dict[str, Any] = {}
    with_depth: set[str] = set()
    for msg in bag.messages():
        ns = _robot_of(msg.topic, keys.COLOR.name)
        if ns is not None:
            colours.setdefault(ns, [msg]).append(header_stamp_ns(msg.data))
            continue
        ns = _robot_of(msg.topic, keys.CAMERA_INFO.name)
        if ns is not None and ns not in infos:
            try:
                infos[ns] = m.decode(msg.data, msg.type)
            except WireError:
                pass  # the next camera_info then (the frames' own pass counts what is bad)
        ns = _robot_of(msg.topic, keys.DEPTH.name)
        if ns is not None:
            with_depth.add(ns)
    if not colours:
        raise InputError(f"{path}: this recording has no colour images ({keys.COLOR.name})")
    if robot is None and len(colours) > 1:
        raise InputError(f"{path}: images of several robots ({', '.join(sorted(colours))}): choose one with --robot")
    if robot is not None and robot not in colours:
        raise InputError(f"{path}: no images of robot {robot!r}; it has {', '.join(sorted(colours))}")
    ns = robot if robot is not None else next(iter(colours))
    first, *stamps = colours[ns]
    h, w = ImageCodec.color_from_message(m.decode(first.data, first.type)).shape[:2]
    gaps = np.diff(np.sort(np.array(stamps, dtype=np.float64)))
    gaps = gaps[gaps > 0]
    rate = 1e9 / float(np.median(gaps)) if len(gaps) else 30.0
    topics = {_bag_name(ns, t): t for t in (keys.COLOR, keys.DEPTH, keys.ODOM)}
    opened = Input("bag", path, w, h, rate, len(stamps), "stamps", camera_info=infos.get(ns))

    def frames() -> Iterator[InputFrame]:
        pairer = FramePairer(shape=(h, w))
        odometry: list[Any] = []
        held: list[tuple[Any, Any, int]] | None = []  # colour before the first depth of a bag with depth: wait for it
        n = 0
        for msg in bag.messages(topics=lambda name: name in topics):
            topic = topics[msg.topic]
            try:
                decoded = m.decode(msg.data, msg.type)
            except WireError as exc:
                opened.bad.record(msg.topic, str(exc))
                continue
            if topic is keys.ODOM:
                odometry.append(decoded)
                continue
            if topic is keys.COLOR and ns in with_depth and held is not None:
                held.append((topic, decoded, msg.log_ns))
                continue
            arrivals = [(topic, decoded, msg.log_ns)]
            if topic is keys.DEPTH and held is not None:
                arrivals, held = arrivals + held, None
            for arrival in arrivals:
                try:
                    paired = pairer.handle(*arrival)
                except WireError as exc:  # an image that does not decode
                    opened.bad.record(msg.topic, str(exc))
                    continue
                for _, frame in paired:
                    n += 1
                    yield InputFrame(n, _copied(frame), tuple(odometry))
                    odometry.clear()
        opened.unpaired = pairer.unpaired_dropped

    opened._iterate = frames
    return opened


def _bag_name(ns: str, topic: Any) -> str:
    return f"/{ns}/{topic.name}" if ns else f"/{topic.name}"


def _copied(frame: CameraFrame) -> CameraFrame:
    """The frame with images of its own (the pairer reuses its buffers for later frames)."""
    return dataclasses.replace(frame, color=frame.color.copy(), depth=None if frame.depth is None else frame.depth.copy())
