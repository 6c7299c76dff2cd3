"""RVL, the lossless depth codec of ROS's compressed_depth_image_transport, in vectorised numpy.

RVL (A. D. Wilson, "Fast Lossless Depth Image Compression", ISS 2017) as
``compressed_depth_image_transport/src/rvl_codec.cpp`` writes it (ROS 1 Noetic; ROS 2 from
image_transport_plugins 4.0, i.e. Jazzy): the pixels are read in row-major order as
alternating runs, (number of zeros, number of non-zeros, then each non-zero as the zigzag
``(d << 1) ^ (d >> 31)`` of its difference from the previous non-zero pixel, which starts at
0). Every number is written as variable-length nibbles, 3 bits of value each, lowest first,
with bit 3 set on all but the last. Eight nibbles fill a 32-bit word from its most significant
nibble down; words are stored little-endian and the last one is padded with zero nibbles.

Encoding is a handful of whole-array passes. Decoding is too, except for one Python loop over
the runs (one iteration per zero/non-zero pair, not per pixel): where a run header sits in the
stream depends on the length of the run before it.
"""

from __future__ import annotations

import numpy as np

from common.errors import CodecError

#: A value is at most this many nibbles (30 bits): more than any valid 16-bit image needs.
MAX_NIBBLES = 10
_THRESHOLDS = np.array([8 ** k for k in range(1, MAX_NIBBLES)], dtype=np.int32)
_SHIFTS = 3 * np.arange(MAX_NIBBLES, dtype=np.int32)


def encode(depth: np.ndarray) -> bytes:
    """The RVL word stream of a uint16 image (any shape; row-major order)."""
    x = np.ascontiguousarray(depth, dtype=np.uint16).reshape(-1)
    if x.size == 0:
        return b""
    values = _value_stream(x)
    return _pack(values)


def decode(data: bytes | memoryview | np.ndarray, pixels: int, *, out: np.ndarray | None = None) -> np.ndarray:
    """``pixels`` uint16 values from an RVL word stream (into ``out`` when given); CodecError when corrupt."""
    if out is None:
        out = np.empty(pixels, dtype=np.uint16)
    elif out.dtype != np.uint16 or out.size != pixels or not out.flags.c_contiguous:
        raise ValueError(f"out must be a contiguous uint16 array of {pixels} pixels")
    flat = out.reshape(-1)
    values = _unpack(data)
    heads = _run_heads(values, pixels)
    zeros, nonzeros = values[heads], values[heads + 1]
    flat[:] = 0
    count = int(nonzeros.sum())
    if count:
        is_delta = np.ones(values.size, dtype=bool)
        is_delta[heads] = False
        is_delta[heads + 1] = False
        is_delta[heads[-1] + 2 + int(nonzeros[-1]):] = False  # the padding after the last run
        zz = values[is_delta]
        deltas = (zz >> 1) ^ -(zz & 1)
        pixels_nz = np.cumsum(deltas).astype(np.uint16)  # wraps modulo 2^16 as the C decoder's uint16 does
        runs = np.empty(2 * heads.size, dtype=np.int64)
        runs[0::2], runs[1::2] = zeros, nonzeros
        mask = np.repeat(np.tile(np.array([False, True]), heads.size), runs)
        flat[mask] = pixels_nz
    return out


# -- encoding ------------------------------------------------------------------------------------

def _value_stream(x: np.ndarray) -> np.ndarray:
    """The numbers RVL writes, in order: per run pair, zeros, non-zeros, then the zigzag deltas."""
    n = x.size
    nz = x != 0
    # Run boundaries: where the pixel flips between zero and non-zero.
    flips = np.flatnonzero(nz[1:] != nz[:-1]) + 1
    bounds = np.concatenate(([0], flips, [n]))
    lengths = np.diff(bounds)
    if nz[0]:
        lengths = np.concatenate(([0], lengths))      # RVL always starts with a count of zeros
    if lengths.size % 2:
        lengths = np.concatenate((lengths, [0]))      # ends on zeros: a final empty run of non-zeros
    zeros, nonzeros = lengths[0::2], lengths[1::2]
    v = x[nz].astype(np.int32)
    deltas = np.diff(v, prepend=np.int32(0))
    zigzag = (deltas << 1) ^ (deltas >> 31)
    heads = 2 * np.arange(zeros.size) + np.concatenate(([0], np.cumsum(nonzeros)[:-1]))
    values = np.empty(2 * zeros.size + v.size, dtype=np.int32)
    is_delta = np.ones(values.size, dtype=bool)
    is_delta[heads] = False
    is_delta[heads + 1] = False
    values[heads] = zeros
    values[heads + 1] = nonzeros
    values[is_delta] = zigzag
    return values


def _pack(values: np.ndarray) -> bytes:
    """Variable-length nibbles of ``values`` packed into little-endian 32-bit words."""
    counts = 1 + np.searchsorted(_THRESHOLDS, values, side="right")
    ends = np.cumsum(counts)
    total = int(ends[-1]) if ends.size else 0
    nib = np.zeros(-(-total // 8) * 8, dtype=np.uint8)
    pos, rest, left = ends - counts, values, counts
    for shift in _SHIFTS:                                     # nibble j of every value at least j + 1 long
        nib[pos] = (rest & 7) | ((left > 1) << 3)             # bit 3: more to come
        more = left > 1
        if not more.any():
            break
        pos, rest, left = pos[more] + 1, rest[more] >> 3, left[more] - 1
    pairs = (nib[0::2] << 4) | nib[1::2]                      # first nibble in the high half
    return pairs.reshape(-1, 4)[:, ::-1].tobytes()             # a word's first byte pair is its top byte


# -- decoding ------------------------------------------------------------------------------------

def _unpack(data: bytes | memoryview | np.ndarray) -> np.ndarray:
    """The numbers of an RVL word stream (trailing padding decodes as zeros)."""
    raw = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data.reshape(-1)
    if raw.size % 4:
        raise CodecError(f"RVL stream of {raw.size} bytes is not whole 32-bit words")
    pairs = raw.reshape(-1, 4)[:, ::-1]
    nib = np.stack((pairs >> 4, pairs & 15), axis=-1).reshape(-1)
    last = np.flatnonzero(nib < 8)                             # the last nibble of each value
    first = np.empty_like(last)
    first[0:1] = 0
    first[1:] = last[:-1] + 1
    values = (nib[first] & 7).astype(np.int32)
    idx, pos = np.arange(values.size), first
    for shift in _SHIFTS[1:]:                                  # nibble j of the values at least j + 1 long
        more = pos < last[idx]
        if not more.any():
            return values
        idx, pos = idx[more], pos[more] + 1
        values[idx] |= (nib[pos] & 7).astype(np.int32) << shift
    if (pos < last[idx]).any():
        raise CodecError(f"RVL value longer than {MAX_NIBBLES} nibbles: corrupt stream")
    return values


def _run_heads(values: np.ndarray, pixels: int) -> np.ndarray:
    """Stream positions of every run pair's zero count; CodecError unless the runs cover exactly ``pixels``."""
    view = memoryview(values)
    size = len(view)
    heads = []
    h = covered = 0
    while covered < pixels:
        if h + 1 >= size:
            raise CodecError(f"RVL stream ends after {covered} of {pixels} pixels")
        n = view[h + 1]
        covered += view[h] + n
        heads.append(h)
        h += 2 + n
    if covered != pixels or h > size:
        raise CodecError(f"RVL runs cover {covered} pixels (stream of {size} values), expected {pixels}")
    return np.array(heads, dtype=np.int64)
