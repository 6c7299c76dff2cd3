"""Depth codecs: RVL byte for byte as compressed_depth_image_transport writes it, zstd, the fast PNG."""

from __future__ import annotations

import struct
import threading

import cv2
import numpy as np
import pytest

from common import keys
from common import messages as m
from common import png16, rvl
from common.buffers import BufferPool
from common.codecs import DEPTH_FORMATS, ImageCodec, depth_compression
from common.errors import CodecError
from common.frames import FramePairer
from conftest import data_path


def ros_compress_rvl(pixels: list[int]) -> bytes:
    """RvlCodec::CompressRVL (compressed_depth_image_transport/src/rvl_codec.cpp), one pixel at a time."""
    words: list[int] = []
    word = nibbles = 0

    def vle(value: int) -> None:
        nonlocal word, nibbles
        while True:
            nibble, value = value & 7, value >> 3
            if value:
                nibble |= 8
            word, nibbles = ((word << 4) | nibble) & 0xFFFFFFFF, nibbles + 1
            if nibbles == 8:
                words.append(word)
                word = nibbles = 0
            if not value:
                return

    i, previous = 0, 0
    while i < len(pixels):
        zeros = 0
        while i < len(pixels) and pixels[i] == 0:
            i, zeros = i + 1, zeros + 1
        vle(zeros)
        run = 0
        while i + run < len(pixels) and pixels[i + run] != 0:
            run += 1
        vle(run)
        for _ in range(run):
            delta = pixels[i] - previous
            vle(((delta << 1) ^ (delta >> 31)) & 0xFFFFFFFF)
            previous, i = pixels[i], i + 1
    if nibbles:
        words.append((word << 4 * (8 - nibbles)) & 0xFFFFFFFF)
    return struct.pack(f"<{len(words)}I", *words)


def test_rvl_bytes_of_a_hand_worked_example() -> None:
    # zeros 2, non-zeros 2, zigzag(5) = 10 → nibbles A 1, zigzag(7 - 5) = 4, zeros 1, non-zeros 0:
    # nibbles 2 2 A 1 4 1 0 (+ one of padding) = word 0x22A14100, stored little-endian.
    assert rvl.encode(np.array([0, 0, 5, 7, 0], np.uint16)) == bytes([0x00, 0x41, 0xA1, 0x22])
    assert rvl.decode(bytes([0x00, 0x41, 0xA1, 0x22]), 5).tolist() == [0, 0, 5, 7, 0]


@pytest.mark.parametrize("kind", ["random", "sparse", "steps", "zeros", "starts_nonzero", "wraps"])
def test_rvl_matches_the_ros_algorithm_and_round_trips(kind: str) -> None:
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(1, 90))
        x = {"random": lambda: rng.integers(0, 2 ** 16, n),
             "sparse": lambda: rng.integers(0, 2 ** 16, n) * (rng.random(n) < 0.4),
             "steps": lambda: np.repeat(rng.integers(0, 4, n // 3 + 1) * 1000, 3)[:n],
             "zeros": lambda: np.zeros(n),
             "starts_nonzero": lambda: np.r_[rng.integers(1, 9, 1), rng.integers(0, 3, n - 1)],
             "wraps": lambda: rng.choice([1, 65535], n)}[kind]().astype(np.uint16)
        data = rvl.encode(x)
        assert data == ros_compress_rvl(x.tolist())
        assert np.array_equal(rvl.decode(data, n), x)


def test_rvl_of_the_real_kinect_frame_is_the_ros_bytes() -> None:
    depth = cv2.imread(str(data_path("pcl_five_people") / "depth_mm.png"), cv2.IMREAD_UNCHANGED)
    data = rvl.encode(depth)
    assert data == ros_compress_rvl(depth.reshape(-1).tolist())
    assert np.array_equal(rvl.decode(data, depth.size).reshape(depth.shape), depth)


@pytest.mark.parametrize("fmt", sorted(DEPTH_FORMATS))
def test_every_format_is_lossless_with_the_ros_framing(fmt: str) -> None:
    rng = np.random.default_rng(3)
    depth = (800 + 20 * (rng.integers(0, 200, (48, 64)) // 20)).astype(np.uint16)
    depth[rng.random(depth.shape) < 0.2] = 0
    depth[0, 0] = 20000                                    # beyond depth_max_m: sent as 0
    codec = ImageCodec(depth_format=fmt, depth_max_m=10.0)
    msg = codec.depth_message(depth, 5, "cam")
    assert msg.format == DEPTH_FORMATS[fmt] == f"16UC1; compressedDepth {fmt}"
    data = bytes(msg.data)
    assert struct.unpack("<iff", data[:12]) == (0, 0.0, 0.0)   # ConfigHeader: INV_DEPTH, no quantisation
    expected = depth.copy()
    expected[0, 0] = 0
    if fmt == "rvl":  # uint32 cols, uint32 rows, then the RVL words: what the ROS 2 Jazzy plugin reads
        assert struct.unpack("<II", data[12:20]) == (64, 48)
        assert data[20:] == ros_compress_rvl(expected.reshape(-1).tolist())
    if fmt == "png":  # what every ROS plugin reads: cv::imdecode of the bytes after the header
        assert np.array_equal(cv2.imdecode(np.frombuffer(data[12:], np.uint8), cv2.IMREAD_UNCHANGED), expected)
    back = ImageCodec.depth_from_message(msg, shape=(48, 64))
    assert back.dtype == np.uint16 and np.array_equal(back, expected)
    out = np.full((48, 64), 7, np.uint16)
    assert ImageCodec.depth_from_message(msg, out=out) is out and np.array_equal(out, expected)


def test_a_png_filtered_as_libpng_filters_still_decodes() -> None:
    rng = np.random.default_rng(1)
    depth = rng.integers(0, 5000, (30, 40)).astype(np.uint16)
    for filt in (cv2.IMWRITE_PNG_FILTER_SUB, cv2.IMWRITE_PNG_FILTER_PAETH, cv2.IMWRITE_PNG_ALL_FILTERS):
        ok, buf = cv2.imencode(".png", depth, [cv2.IMWRITE_PNG_COMPRESSION, 9, cv2.IMWRITE_PNG_FILTER, filt])
        assert np.array_equal(png16.decode(buf.tobytes()), depth)


@pytest.mark.parametrize("fmt,expected", [
    ("16UC1; compressedDepth png", "png"), ("16UC1; compressedDepth rvl", "rvl"),
    ("16UC1; compressedDepth zstd", "zstd"), ("16UC1; compressedDepth", "png"), ("16UC1", "png"),
    ("mono16; compressedDepth rvl", "rvl"),
])
def test_format_strings_read_as_the_ros_plugin_reads_them(fmt: str, expected: str) -> None:
    assert depth_compression(fmt) == expected


@pytest.mark.parametrize("fmt", ["32FC1; compressedDepth png", "16UC1; compressedDepth jpeg", "jpeg"])
def test_formats_heeler_cannot_read_are_refused(fmt: str) -> None:
    with pytest.raises(CodecError, match="expected"):
        depth_compression(fmt)


@pytest.mark.parametrize("fmt", ["rvl", "zstd", "png"])
def test_corrupt_payloads_raise_codec_error_only(fmt: str) -> None:
    rng = np.random.default_rng(11)
    depth = rng.integers(500, 600, (40, 50)).astype(np.uint16)
    data = ImageCodec(depth_format=fmt).encode_depth(depth)
    mutants = [data[: len(data) // 2], data[:20], data[:16] + bytes(len(data) - 16),
               data[:12] + struct.pack("<II", 5000, 5000) + data[20:]]
    for _ in range(30):
        noisy = bytearray(data)
        noisy[int(rng.integers(12, len(data)))] ^= 0xFF
        noisy[int(rng.integers(12, len(data)))] = int(rng.integers(0, 256))
        mutants.append(bytes(noisy))
    for mutant in mutants:
        try:
            back = ImageCodec.decode_depth(mutant, shape=(40, 50), compression=fmt)
        except CodecError:
            continue
        assert back.shape == (40, 50) and back.dtype == np.uint16   # a flipped RVL delta may still decode


def test_pairs_stay_right_when_color_and_depth_arrive_on_two_threads() -> None:
    codec = ImageCodec()
    rng = np.random.default_rng(5)
    frames = []
    for i in range(40):
        color = np.full((24, 32, 3), i * 5, np.uint8)
        depth = np.full((24, 32), 1000 + i, np.uint16)
        depth[rng.random(depth.shape) < 0.1] = 0
        stamp = 1_000_000_000 + i * 33_000_000
        frames.append((codec.color_message(color, stamp, "c"), codec.depth_message(depth, stamp, "c")))
    pairer = FramePairer(shape=(24, 32), window=64)
    out, lock = [], threading.Lock()

    def deliver(topic, index, first=1):
        for i in range(first, len(frames)):
            for _topic, frame in pairer.handle(topic, frames[i][index], i):
                with lock:
                    out.append(frame)

    pairer.handle(keys.DEPTH, frames[0][1], 0)  # until a depth image is seen, color passes alone
    out.extend(f for _t, f in pairer.handle(keys.COLOR, frames[0][0], 0))  # (not what this test is about)
    threads = [threading.Thread(target=deliver, args=(keys.COLOR, 0)), threading.Thread(target=deliver, args=(keys.DEPTH, 1))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert pairer.paired == len(out) == 40
    for frame in out:
        i = (frame.stamp_ns - 1_000_000_000) // 33_000_000
        assert frame.color[0, 0, 0] == pytest.approx(i * 5, abs=3)          # JPEG
        assert int(frame.depth.max()) == 1000 + i
    assert sorted(f.frame for f in out) == list(range(1, 41))


def test_a_corrupt_image_is_refused_on_arrival_and_its_partner_waits() -> None:
    codec = ImageCodec()
    color, depth = np.zeros((24, 32, 3), np.uint8), np.full((24, 32), 900, np.uint16)
    pairer = FramePairer(shape=(24, 32))
    bad = m.compressed_image(5, "c", DEPTH_FORMATS["rvl"], bytes(codec.depth_message(depth, 5, "c").data))
    with pytest.raises(CodecError):
        pairer.handle(keys.DEPTH, bad, 0)
    assert pairer.handle(keys.DEPTH, codec.depth_message(depth, 5, "c"), 0) == ()
    (_topic, frame), = pairer.handle(keys.COLOR, codec.color_message(color, 5, "c"), 0)
    assert frame.depth is not None and int(frame.depth[3, 3]) == 900


def test_a_buffer_is_lent_again_only_when_nobody_holds_it() -> None:
    pool = BufferPool((4, 5), np.uint16, limit=2)
    a = pool.take()
    b = pool.take()
    assert a is not b and pool.allocated == 2
    view = a[1:3]
    del a
    c = pool.take()                       # a view keeps its base: a new one (beyond the limit, not kept)
    assert c is not b and c.base is None and pool.allocated == 3
    del view, c
    assert pool.take() is pool._buffers[0]


def test_frames_the_pairer_handed_out_are_never_overwritten() -> None:
    codec = ImageCodec()
    pairer = FramePairer(shape=(24, 32), window=2)
    kept = []
    for i in range(12):
        stamp = 1_000_000_000 + i * 33_000_000
        pairer.handle(keys.DEPTH, codec.depth_message(np.full((24, 32), 500 + i, np.uint16), stamp, "c"), 0)
        (_t, frame), = pairer.handle(keys.COLOR, codec.color_message(np.full((24, 32, 3), 10 * i, np.uint8),
                                                                     stamp, "c"), 0)
        if i % 3 == 0:
            kept.append((i, frame))                 # some frames kept, the others dropped at once
    for i, frame in kept:
        assert int(frame.depth[0, 0]) == 500 + i and abs(int(frame.color[0, 0, 0]) - 10 * i) <= 3
    assert pairer._depth_pool.allocated < 12     # the dropped frames' buffers were reused
