"""Image codecs of the camera streams.

Color travels as JPEG (``format = "jpeg"``). Depth travels as ROS
``compressed_depth_image_transport`` sends 16-bit depth: data = a 12-byte ConfigHeader (int32
compression format INV_DEPTH = 0, two float32 quantisation parameters, zero for 16-bit,
little-endian) followed by the compressed image, in one of three formats
(``codecs.depth_format``):

* ``"16UC1; compressedDepth png"`` — a 16-bit greyscale PNG (:mod:`common.png16`). Every ROS
  distribution's plugin decodes it.
* ``"16UC1; compressedDepth rvl"`` — uint32 cols, uint32 rows, then the RVL word stream
  (:mod:`common.rvl`). The plugin decodes it from image_transport_plugins 4.0 (ROS 2 Jazzy) on, and
  in ROS 1 Noetic; Humble's and Iron's do not.
* ``"16UC1; compressedDepth zstd"`` — uint32 cols, uint32 rows, then one Zstandard frame of the
  little-endian pixels. heeler's own: no ROS plugin decodes it (a ROS subscriber reports an
  unsupported format rather than showing garbage).

heeler decodes all three, and the plugin's own older spelling ``"16UC1; compressedDepth"`` (PNG).
docs/network.md has the measurements that chose the default.
"""

from __future__ import annotations

import struct
import sys
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import simplejpeg

from common import messages as m
from common import png16, rvl
from common.errors import CodecError

if sys.version_info >= (3, 14):
    from compression import zstd
else:  # the standard library's module, backported (pyproject.toml)
    from backports import zstd

JPEG_FORMAT = "jpeg"
DEPTH_FORMATS = {"png": "16UC1; compressedDepth png", "rvl": "16UC1; compressedDepth rvl",
                 "zstd": "16UC1; compressedDepth zstd"}
DEPTH_FORMAT = DEPTH_FORMATS["png"]
_EXPECTED = " or ".join(repr(f) for f in DEPTH_FORMATS.values())
_CONFIG_HEADER = struct.Struct("<iff")  # compressionFormat, depthParam[2]
_SIZE = struct.Struct("<II")            # cols, rows (RVL and zstd payloads)
_INV_DEPTH = 0
_ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"
_JPEG_SOI = b"\xff\xd8"
_JPEG_EOI = b"\xff\xd9"


def depth_compression(fmt: str) -> str:
    """"png", "rvl" or "zstd" for a depth message's format string, read as the ROS plugin reads it.

    CodecError for anything but 16-bit depth (``16UC1``/``mono16``): heeler never quantises to
    inverse depth, so a 32-bit ``32FC1`` stream is refused rather than misread.
    """
    encoding, sep, rest = fmt.partition(";")
    if encoding.strip() not in ("16UC1", "mono16"):
        raise CodecError(f"depth message has format {fmt!r}, expected {_EXPECTED}")
    if not sep:
        return "png"  # the plugin's oldest messages carry no compression suffix
    for name in DEPTH_FORMATS:
        if f"compressedDepth {name}" in rest:
            return name
    if "compressedDepth" in rest and "compressedDepth " not in rest:
        return "png"
    raise CodecError(f"depth message has format {fmt!r}, expected {_EXPECTED}")


@dataclass(frozen=True)
class ImageCodec:
    """Encode and decode the two camera streams with the configured quality."""

    jpeg_quality: int = 80
    png_level: int = 2
    depth_max_m: float = 10.0
    depth_format: str = "png"
    zstd_level: int = 1

    def __post_init__(self) -> None:
        if self.depth_format not in DEPTH_FORMATS:
            raise ValueError(f"depth_format {self.depth_format!r} is not one of {sorted(DEPTH_FORMATS)}")

    @classmethod
    def from_config(cls, codecs: Any) -> "ImageCodec":
        return cls(codecs.jpeg_quality, codecs.png_level, codecs.depth_max_m, codecs.depth_format, codecs.zstd_level)

    # -- color ------------------------------------------------------------------------------
    def encode_color(self, bgr: np.ndarray) -> bytes:
        """JPEG bytes of an 8-bit BGR image."""
        if bgr.dtype != np.uint8 or bgr.ndim != 3 or bgr.shape[2] != 3:
            raise CodecError(f"color must be uint8 HxWx3 BGR, got {bgr.dtype} {bgr.shape}")
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            raise CodecError("JPEG encoding failed")
        return buf.tobytes()

    @staticmethod
    def decode_color(data: bytes | np.ndarray, *, shape: tuple[int, int] | None = None,
                     out: np.ndarray | None = None) -> np.ndarray:
        """BGR image from JPEG (or PNG) bytes (a JPEG into ``out`` when it is big enough); CodecError
        when corrupt or of the wrong size.

        JPEG goes through libjpeg-turbo's TurboJPEG API (simplejpeg): the same pixels as OpenCV's
        decoder, written into a buffer the caller keeps. OpenCV's ``imdecode`` allocates a new image
        every call, and on the development machines took 1.1 to 10 ms for the same 640 x 480 JPEG
        depending on the process's allocation history; into a reused buffer it is about 1 ms (bench/wire.py).
        """
        buf = _as_u8(data)
        _check_color_bytes(buf)
        if bytes(buf[:2]) == _JPEG_SOI:
            try:
                img = simplejpeg.decode_jpeg(buf, colorspace="BGR", buffer=out)
            except ValueError as exc:
                if out is None or "too small" not in str(exc):
                    raise CodecError(f"corrupt color image ({exc})") from None
                return ImageCodec.decode_color(buf, shape=shape)  # larger than the buffer: its own array
        else:
            img = _imdecode(buf, cv2.IMREAD_COLOR)
            if img is None:
                raise CodecError("corrupt color image")
        _check_shape(img, shape, "color")
        return img

    # -- depth ------------------------------------------------------------------------------
    def encode_depth(self, depth_mm: np.ndarray) -> bytes:
        """ConfigHeader + the compressed image of a uint16 depth image in mm (beyond depth_max_m → 0)."""
        if depth_mm.dtype != np.uint16 or depth_mm.ndim != 2:
            raise CodecError(f"depth must be uint16 HxW in mm, got {depth_mm.dtype} {depth_mm.shape}")
        limit = int(self.depth_max_m * 1000.0)
        img = depth_mm if int(depth_mm.max(initial=0)) <= limit else np.where(depth_mm > limit, 0, depth_mm).astype(np.uint16)
        header = _CONFIG_HEADER.pack(_INV_DEPTH, 0.0, 0.0)
        if self.depth_format == "png":
            return header + png16.encode(img, self.png_level)
        size = _SIZE.pack(img.shape[1], img.shape[0])
        if self.depth_format == "rvl":
            return header + size + rvl.encode(img)
        return header + size + zstd.compress(np.ascontiguousarray(img, dtype="<u2").data, level=self.zstd_level)

    def depth_format_string(self) -> str:
        """The ``format`` field of this codec's depth messages."""
        return DEPTH_FORMATS[self.depth_format]

    @staticmethod
    def decode_depth(data: bytes | np.ndarray, *, shape: tuple[int, int] | None = None, compression: str = "png",
                     out: np.ndarray | None = None) -> np.ndarray:
        """uint16 depth (mm) from compressedDepth bytes (into ``out`` when it fits); CodecError when corrupt or mismatched."""
        buf = memoryview(_as_u8(data))
        _check_depth_bytes(buf, compression)
        body = buf[_CONFIG_HEADER.size:]
        if compression == "png":
            img = png16.decode(body, out=out)
        else:
            cols, rows = _SIZE.unpack_from(body)
            _check_shape_of(rows, cols, shape)
            target = out if out is not None and out.shape == (rows, cols) and out.dtype == np.uint16 \
                else np.empty((rows, cols), dtype=np.uint16)
            if compression == "rvl":
                img = rvl.decode(body[_SIZE.size:], rows * cols, out=target)
            else:
                img = _zstd_pixels(body[_SIZE.size:], target)
        _check_shape(img, shape, "depth")
        return img

    # -- cheap structural checks (no decoding) ----------------------------------------------
    @staticmethod
    def check_color_message(msg: Any) -> None:
        """Refuse a color message whose format or framing is wrong, without decoding it."""
        fmt = msg.format.lower()
        if "compresseddepth" in fmt or not ("jpeg" in fmt or "jpg" in fmt or "png" in fmt):
            raise CodecError(f"color message has format {msg.format!r}, expected jpeg")
        _check_color_bytes(_as_u8(msg.data))

    @staticmethod
    def check_depth_message(msg: Any) -> str:
        """Refuse a depth message whose format, ConfigHeader or framing is wrong, without decoding; its compression."""
        compression = depth_compression(msg.format)
        _check_depth_bytes(memoryview(_as_u8(msg.data)), compression)
        return compression

    # -- messages ---------------------------------------------------------------------------
    def color_message(self, bgr: np.ndarray, ns: int, frame_id: str) -> Any:
        return m.compressed_image(ns, frame_id, JPEG_FORMAT, self.encode_color(bgr))

    def depth_message(self, depth_mm: np.ndarray, ns: int, frame_id: str) -> Any:
        return m.compressed_image(ns, frame_id, self.depth_format_string(), self.encode_depth(depth_mm))

    @classmethod
    def color_from_message(cls, msg: Any, *, shape: tuple[int, int] | None = None,
                           out: np.ndarray | None = None) -> np.ndarray:
        cls.check_color_message(msg)
        return cls.decode_color(msg.data, shape=shape, out=out)

    @classmethod
    def depth_from_message(cls, msg: Any, *, shape: tuple[int, int] | None = None,
                           out: np.ndarray | None = None) -> np.ndarray:
        return cls.decode_depth(msg.data, shape=shape, compression=depth_compression(msg.format), out=out)


def _check_color_bytes(buf: np.ndarray) -> None:
    if buf.size < 4:
        raise CodecError(f"color payload of {buf.size} bytes is too short to be an image")
    if bytes(buf[:2]) == _JPEG_SOI:
        if bytes(buf[-2:]) != _JPEG_EOI:
            # libjpeg "decodes" a truncated file into a grey-filled image; refuse it instead.
            raise CodecError("truncated JPEG (no end-of-image marker)")
    elif bytes(buf[:8]) != png16.SIGNATURE:
        raise CodecError("color payload is neither JPEG nor PNG")


def _check_depth_bytes(buf: memoryview, compression: str) -> None:
    if len(buf) <= _CONFIG_HEADER.size:
        raise CodecError(f"depth payload of {len(buf)} bytes has no room for the 12-byte ConfigHeader")
    fmt, _a, _b = _CONFIG_HEADER.unpack_from(buf)
    if fmt != _INV_DEPTH:
        raise CodecError(f"depth ConfigHeader format {fmt} is not INV_DEPTH (0)")
    body = buf[_CONFIG_HEADER.size:]
    if compression == "png":
        if bytes(body[:8]) != png16.SIGNATURE:
            raise CodecError("depth payload after the ConfigHeader is not a PNG")
        return
    if len(body) < _SIZE.size + 4:
        raise CodecError(f"{compression} depth payload of {len(body)} bytes is too short")
    cols, rows = _SIZE.unpack_from(body)
    if not cols or not rows or cols * rows > png16.MAX_PIXELS:
        raise CodecError(f"{compression} depth payload claims {cols}x{rows} pixels")
    if compression == "rvl" and (len(body) - _SIZE.size) % 4:
        raise CodecError("RVL depth payload is not whole 32-bit words")
    if compression == "zstd" and bytes(body[_SIZE.size:_SIZE.size + 4]) != _ZSTD_MAGIC:
        raise CodecError("zstd depth payload does not start with a Zstandard frame")


def _zstd_pixels(data: memoryview, target: np.ndarray) -> np.ndarray:
    try:
        raw = zstd.decompress(data)
    except zstd.ZstdError as exc:
        raise CodecError(f"corrupt zstd depth ({exc})") from None
    if len(raw) != target.nbytes:
        raise CodecError(f"zstd depth holds {len(raw)} bytes, expected {target.nbytes}")
    target[:] = np.frombuffer(raw, dtype="<u2").reshape(target.shape)
    return target


def _check_shape_of(rows: int, cols: int, shape: tuple[int, int] | None) -> None:
    if shape is not None and (rows, cols) != tuple(shape):
        raise CodecError(f"depth image is {cols}x{rows}, expected {shape[1]}x{shape[0]}")


def _as_u8(data: bytes | np.ndarray) -> np.ndarray:
    if isinstance(data, np.ndarray):
        return data.reshape(-1).view(np.uint8) if data.dtype != np.uint8 else data.reshape(-1)
    return np.frombuffer(data, dtype=np.uint8)


def _imdecode(buf: np.ndarray, flags: int) -> np.ndarray | None:
    try:
        return cv2.imdecode(buf, flags)
    except cv2.error:
        return None


def _check_shape(img: np.ndarray, shape: tuple[int, int] | None, what: str) -> None:
    if shape is not None and img.shape[:2] != tuple(shape):
        raise CodecError(f"{what} image is {img.shape[1]}x{img.shape[0]}, expected {shape[1]}x{shape[0]}")
