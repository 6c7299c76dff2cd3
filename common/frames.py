"""Camera frames as stages see them: color and depth decoded and paired by stamp."""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from common import keys
from common import messages as m
from common.buffers import BufferPool
from common.codecs import ImageCodec
from common.errors import CodecError
from common.stage import Output, local_topic

FRAME = local_topic("camera/frame")


@dataclass(frozen=True)
class CameraFrame:
    """One decoded color image with its depth (None for a color-only camera)."""

    stamp_ns: int
    frame: int
    color: np.ndarray
    depth: np.ndarray | None
    frame_id: str = ""


class FramePairer:
    """Stage: decodes compressed color and depth as they arrive and pairs them by ``header.stamp``.

    Each message is checked for framing (format, markers, ConfigHeader) and decoded on the thread
    that delivers it, outside any lock (``concurrent``: the bus does not serialise this stage):
    the workstation's color and depth subscriptions each drain on a thread of their own, so on two
    cores the color image decodes while the depth image is still arriving or decoding, and a pair
    is ready when the slower of the two is, with no hand-off between threads. libjpeg-turbo
    (simplejpeg), libdeflate and zstd release the GIL. With ``shape`` known, images are decoded into
    reused buffers (:class:`~common.buffers.BufferPool`). Only the pairing itself is locked. Decoded
    images wait (at most ``window`` per stream) until their partner comes; a stream whose partner
    never comes (a color-only camera) is passed on alone once no depth has been seen for
    ``depth_absent_s``. A payload that does not decode raises CodecError, which the bus counts as
    bad input. With one delivering thread (lockstep replay) the same code decodes one after the other.
    """

    name = "pairer"
    inputs = (keys.COLOR, keys.DEPTH)
    outputs = (FRAME,)
    concurrent = True  # handle() may run on several threads at once; it locks what it shares

    def __init__(self, *, tolerance_s: float = 0.002, window: int = 8, depth_absent_s: float = 1.0,
                 shape: tuple[int, int] | None = None) -> None:
        self._tol = int(tolerance_s * 1e9)
        self._color: collections.deque[tuple[int, Any]] = collections.deque(maxlen=window)
        self._depth: collections.deque[tuple[int, Any]] = collections.deque(maxlen=window)
        self._absent_ns = int(depth_absent_s * 1e9)
        self._last_depth_ns: int | None = None
        self._shape = shape
        # Decoded images go into reused buffers (common.buffers): enough for the images waiting here,
        # the frame downstream stages are working on and a few that a consumer keeps.
        self._color_pool = BufferPool((*shape, 3), np.uint8, limit=window + 4) if shape else None
        self._depth_pool = BufferPool(shape, np.uint16, limit=window + 4) if shape else None
        self._lock = threading.Lock()
        self._frames = 0
        self.paired = 0
        self.unpaired_dropped = 0

    def handle(self, topic: Any, msg: Any, now_ns: int) -> Iterable[Output]:
        st = m.stamp_ns(msg.header.stamp)
        if topic.name == keys.DEPTH.name:
            depth = ImageCodec.depth_from_message(msg, shape=self._shape, out=self._buffer(self._depth_pool))
            with self._lock:
                self._last_depth_ns = now_ns
                partner = self._take(self._color, st)
                if partner is None:
                    self._keep(self._depth, st, depth)
                    return ()
                return self._emit(partner, depth)
        color = ImageCodec.color_from_message(msg, shape=self._shape, out=self._buffer(self._color_pool))
        with self._lock:
            partner = self._take(self._depth, st)
            if partner is not None:
                return self._emit((msg, color), partner)
            if self._last_depth_ns is None or now_ns - self._last_depth_ns > self._absent_ns:
                return self._emit((msg, color), None)
            self._keep(self._color, st, (msg, color))
            return ()

    @staticmethod
    def _buffer(pool: BufferPool | None) -> np.ndarray | None:
        return pool.take() if pool is not None else None

    def _keep(self, q: collections.deque, st: int, item: Any) -> None:
        if len(q) == q.maxlen:
            self.unpaired_dropped += 1
        q.append((st, item))

    def _take(self, q: collections.deque, st: int) -> Any | None:
        for i, (other, item) in enumerate(q):
            if abs(other - st) <= self._tol:
                # Anything older than the match will never pair: drop it.
                for _ in range(i + 1):
                    q.popleft()
                self.unpaired_dropped += i
                return item
        return None

    def _emit(self, color_item: tuple[Any, np.ndarray], depth: np.ndarray | None) -> list[Output]:
        color_msg, color = color_item
        if depth is not None:
            if depth.shape != color.shape[:2]:
                raise CodecError(f"depth is {depth.shape[1]}x{depth.shape[0]} but color "
                                 f"{color.shape[1]}x{color.shape[0]}")
            self.paired += 1
        self._frames += 1
        frame = CameraFrame(m.stamp_ns(color_msg.header.stamp), self._frames, color, depth,
                            color_msg.header.frame_id)
        return [(FRAME, frame)]
