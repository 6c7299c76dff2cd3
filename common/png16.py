"""16-bit greyscale PNG, written and read fast: libdeflate behind a minimal PNG container.

Any PNG reader decodes what :func:`encode` writes (a ROS subscriber's OpenCV among them):
signature, IHDR (16-bit greyscale, no interlace), one IDAT, IEND, every chunk with its CRC.
Each row carries filter type 0 (None): depth from a structured-light or time-of-flight camera
takes few distinct values (Kinect-style disparity steps), which the deflate match finder
exploits directly, while PNG's per-row filters cost time and here save nothing (measured in
bench/wire.py). The deflate stream is libdeflate's (the ``deflate`` package), several times
faster than zlib at the same or a better ratio.

:func:`decode` reads that layout with one libdeflate call and a byte swap; any other PNG
(rows filtered or interlaced) goes to OpenCV, so every valid 16-bit greyscale PNG decodes; other bit
depths and colour types are refused.
"""

from __future__ import annotations

import struct
import zlib

import cv2
import deflate
import numpy as np

from common.errors import CodecError

SIGNATURE = b"\x89PNG\r\n\x1a\n"
_IHDR = struct.Struct(">IIBBBBB")  # width, height, bit depth, colour type, compression, filter, interlace
_CHUNK_HEAD = struct.Struct(">I4s")
_GREY, _DEPTH16 = 0, 16
#: The largest image :func:`decode` accepts (a corrupt header must not allocate gigabytes).
MAX_PIXELS = 8192 * 8192


def encode(image: np.ndarray, level: int) -> bytes:
    """PNG bytes of a 2-D uint16 image, deflated by libdeflate at ``level`` (0 = stored … 12 = smallest)."""
    if image.dtype != np.uint16 or image.ndim != 2:
        raise CodecError(f"png16 encodes uint16 HxW images, got {image.dtype} {image.shape}")
    h, w = image.shape
    rows = np.zeros((h, 2 * w + 1), dtype=np.uint8)          # column 0: filter type 0 (None)
    rows[:, 1:].view(">u2")[:] = image                         # PNG stores samples big-endian
    idat = deflate.zlib_compress(rows, level)
    return b"".join((SIGNATURE, _chunk(b"IHDR", _IHDR.pack(w, h, _DEPTH16, _GREY, 0, 0, 0)),
                     _chunk(b"IDAT", idat), _chunk(b"IEND", b"")))


def decode(data: bytes | memoryview, *, out: np.ndarray | None = None) -> np.ndarray:
    """A uint16 image from PNG bytes (into ``out`` when its shape fits); CodecError when corrupt or not 16-bit grey."""
    buf = memoryview(data)
    if bytes(buf[:8]) != SIGNATURE:
        raise CodecError("not a PNG (bad signature)")
    header, idat, plain = _read_chunks(buf)
    w, h, depth, colour, _comp, filt, interlace = header
    if depth != _DEPTH16 or colour != _GREY:
        raise CodecError(f"depth PNG is {depth}-bit colour type {colour}, expected 16-bit single channel")
    if w * h > MAX_PIXELS or not w or not h:
        raise CodecError(f"depth PNG claims {w}x{h} pixels")
    row_bytes = 2 * w + 1
    if not plain or filt != 0 or interlace != 0 or _first_filter(idat) != 0:
        return _with_opencv(buf, out)
    try:
        raw = deflate.zlib_decompress(idat, h * row_bytes)
    except deflate.DeflateError:
        raise CodecError("corrupt depth PNG (bad deflate stream)") from None
    if len(raw) != h * row_bytes:
        raise CodecError(f"corrupt depth PNG ({len(raw)} bytes of pixel data, expected {h * row_bytes})")
    rows = np.frombuffer(raw, dtype=np.uint8).reshape(h, row_bytes)
    if rows[:, 0].any():                                       # rows filtered (Sub, Up, Paeth...): libpng's job
        return _with_opencv(buf, out)
    target = out if out is not None and out.shape == (h, w) and out.dtype == np.uint16 else np.empty((h, w), np.uint16)
    target[:] = rows[:, 1:].view(">u2")
    return target


def _first_filter(idat: bytes | memoryview) -> int:
    """The filter type of the first row, inflated from the stream's first bytes (a PNG writer that
    filters, as libpng does, is handed to OpenCV without inflating the image twice)."""
    try:
        head = zlib.decompressobj().decompress(idat[:4096], 1)
    except zlib.error:
        raise CodecError("corrupt depth PNG (bad deflate stream)") from None
    return head[0] if head else -1


def _chunk(kind: bytes, body: bytes | bytearray) -> bytes:
    return b"".join((_CHUNK_HEAD.pack(len(body), kind), body, struct.pack(">I", deflate.crc32(body, deflate.crc32(kind)))))


def _read_chunks(buf: memoryview) -> tuple[tuple, bytes | memoryview, bool]:
    """(IHDR fields, the IDAT data joined, whether only IHDR/IDAT/IEND and ancillary chunks are there)."""
    pos, header, parts, plain = 8, None, [], True
    while pos + 12 <= len(buf):
        length, kind = _CHUNK_HEAD.unpack_from(buf, pos)
        body_end = pos + 8 + length
        if body_end + 4 > len(buf):
            raise CodecError("corrupt depth PNG (truncated chunk)")
        if kind == b"IHDR":
            if length != _IHDR.size or _crc_of(buf, pos, length) != struct.unpack_from(">I", buf, body_end)[0]:
                raise CodecError("corrupt depth PNG (bad IHDR)")
            header = _IHDR.unpack_from(buf, pos + 8)
        elif kind == b"IDAT":
            parts.append(buf[pos + 8:body_end])
        elif kind == b"IEND":
            break
        elif kind[0:1].isupper():                              # a critical chunk this reader does not know
            plain = False
        pos = body_end + 4
    else:
        raise CodecError("corrupt depth PNG (no IEND)")
    if header is None or not parts:
        raise CodecError("corrupt depth PNG (no IHDR or no IDAT)")
    return header, (parts[0] if len(parts) == 1 else b"".join(parts)), plain


def _crc_of(buf: memoryview, pos: int, length: int) -> int:
    return deflate.crc32(buf[pos + 4:pos + 8 + length])


def _with_opencv(buf: memoryview, out: np.ndarray | None) -> np.ndarray:
    try:
        img = cv2.imdecode(np.frombuffer(buf, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        img = None
    if img is None:
        raise CodecError("corrupt depth PNG")
    if img.dtype != np.uint16 or img.ndim != 2:
        raise CodecError(f"depth PNG is {img.dtype} with shape {img.shape}, expected 16-bit single channel")
    if out is not None and out.shape == img.shape:
        out[:] = img
        return out
    return img
