"""Pace a frame source, stamp each color/depth pair once, compress and publish both."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Iterator

from common import keys
from common import messages as m
from common.camera import Intrinsics, camera_info
from common.codecs import ImageCodec
from common.errors import ConfigError
from common.status import OK, WARN
from common.transport import Wire
from robot_side.camera.sources import Frame, FrameSource

log = logging.getLogger(__name__)


class CameraStreamer:
    """Publishes ``color`` and ``depth`` at ``fps`` with a shared stamp and frame counter.

    Each image goes with its ``camera_info`` (colour, depth) at the image's stamp and in its frame
    (``frame_id``; ``depth_frame_id``, registered to colour so the same intrinsics); both are latched,
    so a late joiner gets the last one.
    A frame whose size differs from the configured camera stops the stream with an error
    naming the setting, since every angle and height downstream depends on it.
    """

    def __init__(self, wire: Wire, source: FrameSource, intrinsics: Intrinsics, codec: ImageCodec, *,
                 fps: float, frame_id: str, depth_frame_id: str | None = None, max_frames: int = 0) -> None:
        self._wire = wire
        self._source = source
        self._intr = intrinsics
        self._codec = codec
        self._period = 1.0 / fps
        self._frame_id = frame_id
        self._depth_frame_id = depth_frame_id or frame_id
        self._max_frames = max_frames
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="camera", daemon=True)
        self.frames_sent = 0
        self.encode_s = 0.0
        self.error: Exception | None = None
        self.finished = threading.Event()

    def start(self) -> "CameraStreamer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def publish_frame(self, color: Any, depth: Any, stamp_ns: int, frame: int) -> None:
        """Compress and publish one pair (also used by the simulator's lockstep-free mode)."""
        h, w = color.shape[:2]
        if (w, h) != (self._intr.width, self._intr.height):
            raise ConfigError("config", "camera.width/camera.height",
                              f"= {self._intr.width}x{self._intr.height} but the source delivers {w}x{h} frames")
        t0 = time.perf_counter()
        color_msg = self._codec.color_message(color, stamp_ns, self._frame_id)
        depth_msg = self._codec.depth_message(depth, stamp_ns, self._depth_frame_id) if depth is not None else None
        self.encode_s += time.perf_counter() - t0
        self._wire.publish(keys.CAMERA_INFO, camera_info(self._intr, stamp_ns, self._frame_id))
        self._wire.publish(keys.COLOR, color_msg, frame=frame)
        if depth_msg is not None:
            self._wire.publish(keys.DEPTH_CAMERA_INFO, camera_info(self._intr, stamp_ns, self._depth_frame_id))
            self._wire.publish(keys.DEPTH, depth_msg, frame=frame)
        self.frames_sent += 1

    def _run(self) -> None:
        frames: Iterator[Frame] = iter(self._source.frames())
        next_t = time.monotonic()
        try:
            for item in frames:
                if self._stop.is_set():
                    break
                color, depth = item[0], item[1]
                stamp = item[2] if len(item) > 2 else m.now_ns()
                self.publish_frame(color, depth, stamp, self.frames_sent + 1)
                if self._max_frames and self.frames_sent >= self._max_frames:
                    break
                next_t += self._period
                delay = next_t - time.monotonic()
                if delay < -self._period:  # fell behind by more than a frame: do not burst
                    next_t = time.monotonic()
                self._stop.wait(max(0.0, delay))
        except Exception as exc:  # report and stop the stream; the rest of the robot keeps running
            self.error = exc
            log.error("camera stream stopped: %s", exc)
        finally:
            self.finished.set()

    def status(self) -> Any:
        level = WARN if self.error else OK
        msg = f"stopped: {self.error}" if self.error else ("finished" if self.finished.is_set() else "streaming")
        mean_ms = 1000.0 * self.encode_s / self.frames_sent if self.frames_sent else 0.0
        return m.diagnostic_status("robot/camera", level, msg,
                                   {"frames_sent": self.frames_sent, "encode_ms_mean": mean_ms})
