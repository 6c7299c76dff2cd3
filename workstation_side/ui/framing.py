"""The binary WebSocket message that carries one image to the page.

A fixed little-endian header, then the JPEG bytes the browser decodes natively
(``createImageBitmap``): the robot's own JPEG when passed through, so a frame costs
the server no decoding. ``static/app.js`` reads the same layout with a DataView.

======  =====  ===============================================================
offset  type   field
======  =====  ===============================================================
0       u8     stream: 1 color, 2 depth
4       u32    frame counter of the robot (0 when unknown)
8       f64    header.stamp, ms since the epoch (capture time)
16      f64    when the UI server received it, ms since the epoch
24      f32    scale: image pixels per camera pixel (clicks and boxes are in camera pixels)
28      ...    JPEG
======  =====  ===============================================================
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

HEADER = struct.Struct("<B3xIddf")
STREAMS = {"color": 1, "depth": 2}
_NAMES = {v: k for k, v in STREAMS.items()}


@dataclass(frozen=True)
class ImageFrame:
    """One image ready for the page."""

    stream: str
    frame: int
    stamp_ms: float
    received_ms: float
    scale: float
    jpeg: bytes

    def pack(self) -> bytes:
        return HEADER.pack(STREAMS[self.stream], self.frame & 0xFFFFFFFF, self.stamp_ms, self.received_ms,
                           self.scale) + self.jpeg


def unpack(data: bytes) -> ImageFrame:
    """The frame in a binary message (tests, tools); ValueError when it is not one."""
    if len(data) < HEADER.size:
        raise ValueError(f"{len(data)} bytes is shorter than the {HEADER.size}-byte header")
    kind, frame, stamp, received, scale = HEADER.unpack_from(data)
    if kind not in _NAMES:
        raise ValueError(f"unknown stream {kind}")
    return ImageFrame(_NAMES[kind], frame, stamp, received, scale, bytes(data[HEADER.size:]))
