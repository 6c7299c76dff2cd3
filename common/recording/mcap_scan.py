"""Read an MCAP file record by record, from the start, as far as it is intact.

Indexed readers need the summary at the end of a file; a recorder that was killed never
wrote one. This scanner needs nothing but the records themselves: it yields every message
(with MCAP ``sequence`` and ``publish_time``, which carry heeler's frame attachment), learns
schemas and channels wherever they are (the mcap writer puts them inside chunks), and stops
cleanly at the first truncated or corrupt record, saying where and why (the mcap library's
stream reader raises on the first bad byte and cannot say how much before it was whole).
Replay, ``bag info`` and ``bag repair`` all read through it.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterator

import lz4.frame
import zstandard

MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x02, 0x03, 0x04, 0x05, 0x06
_KNOWN_OPS = set(range(0x01, 0x10))
_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")
_CHUNK = struct.Struct("<QQQI")
_U16, _U32 = struct.Struct("<H"), struct.Struct("<I")
_MAX_RECORD = 1 << 34  # 16 GiB: a length beyond this is garbage, not a record


@dataclass(frozen=True)
class McapMessage:
    """One message record: channel, MCAP sequence, log time, publish time and the payload."""

    channel_id: int
    sequence: int
    log_ns: int
    publish_ns: int
    data: bytes


@dataclass(frozen=True)
class McapChannel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class McapSchema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class McapScan:
    """What a scan found besides the messages: definitions, and whether the file is whole."""

    path: Path
    schemas: dict[int, McapSchema] = field(default_factory=dict)
    channels: dict[int, McapChannel] = field(default_factory=dict)
    complete: bool = False  # footer and closing magic seen
    valid_bytes: int = 0  # the file is intact up to here
    file_bytes: int = 0
    problem: str = ""  # why the scan stopped early ("" when complete)

    def messages(self) -> Iterator[McapMessage]:
        """Every message of the file in file order, filling in this object as it goes."""
        with self.path.open("rb") as fh:
            fh.seek(0, 2)
            self.file_bytes = fh.tell()
            fh.seek(0)
            if fh.read(len(MAGIC)) != MAGIC:
                self.problem = "not an MCAP file (bad magic)"
                return
            self.valid_bytes = len(MAGIC)
            yield from self._records(fh)

    def _records(self, fh: BinaryIO) -> Iterator[McapMessage]:
        while True:
            head = fh.read(_RECORD.size)
            if not head:
                self.problem = "file ends without a footer (recorder stopped without closing)"
                return
            if len(head) < _RECORD.size:
                self.problem = f"truncated record header at byte {self.valid_bytes}"
                return
            op, length = _RECORD.unpack(head)
            if op not in _KNOWN_OPS or length > _MAX_RECORD:
                self.problem = f"not a record at byte {self.valid_bytes} (opcode 0x{op:02x}, length {length})"
                return
            body = fh.read(length)
            if len(body) < length:
                self.problem = f"truncated record (opcode 0x{op:02x}) at byte {self.valid_bytes}"
                return
            try:
                found = list(self._chunk(body)) if op == _OP_CHUNK else list(self._record(op, body))
            except (struct.error, ValueError) as exc:
                self.problem = f"corrupt record (opcode 0x{op:02x}) at byte {self.valid_bytes}: {exc}"
                return
            self.valid_bytes += _RECORD.size + length
            yield from found
            if op == _OP_FOOTER:
                self.complete = fh.read(len(MAGIC)) == MAGIC
                if self.complete:
                    self.valid_bytes += len(MAGIC)
                else:
                    self.problem = "footer without the closing magic"
                return

    def _chunk(self, body: bytes) -> Iterator[McapMessage]:
        _start, _end, size, crc = _CHUNK.unpack_from(body, 0)
        compression, pos = _string(body, _CHUNK.size)
        (n,) = struct.unpack_from("<Q", body, pos)
        records = _decompress(body[pos + 8:pos + 8 + n], compression, size, crc)
        i = 0
        while i < len(records):
            op, length = _RECORD.unpack_from(records, i)
            i += _RECORD.size
            if i + length > len(records):
                raise ValueError("record runs past the end of its chunk")
            yield from self._record(op, records[i:i + length])
            i += length

    def _record(self, op: int, body: bytes) -> Iterator[McapMessage]:
        if op == _OP_MESSAGE:
            channel_id, sequence, log_ns, publish_ns = _MESSAGE.unpack_from(body, 0)
            yield McapMessage(channel_id, sequence, log_ns, publish_ns, body[_MESSAGE.size:])
        elif op == _OP_SCHEMA:
            (sid,) = _U16.unpack_from(body, 0)
            name, pos = _string(body, 2)
            encoding, pos = _string(body, pos)
            (n,) = _U32.unpack_from(body, pos)
            self.schemas.setdefault(sid, McapSchema(sid, name, encoding, body[pos + 4:pos + 4 + n]))
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, pos = _string(body, 4)
            encoding, pos = _string(body, pos)
            self.channels.setdefault(cid, McapChannel(cid, sid, topic, encoding, _string_map(body, pos)))


def _decompress(data: bytes, compression: str, size: int, crc: int) -> bytes:
    """A chunk's records, checked against its uncompressed size and (when the writer set one) CRC."""
    try:
        if compression == "zstd":
            records = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4":
            records = lz4.frame.decompress(data)
        elif compression == "":
            records = data
        else:
            raise ValueError(f"unknown compression {compression!r}")
    except (zstandard.ZstdError, RuntimeError) as exc:  # lz4 raises RuntimeError
        raise ValueError(f"chunk does not decompress ({type(exc).__name__}: {exc})") from None
    if len(records) != size:
        raise ValueError(f"chunk decompresses to {len(records)} bytes, not {size}")
    if crc and zlib.crc32(records) != crc:
        raise ValueError("chunk CRC mismatch")
    return records


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise ValueError("string runs past the end of its record")
    return buf[pos + 4:end].decode(), end


def _string_map(buf: bytes, pos: int) -> dict[str, str]:
    (n,) = _U32.unpack_from(buf, pos)
    pos += 4
    end = pos + n
    out: dict[str, str] = {}
    while pos < end:
        k, pos = _string(buf, pos)
        v, pos = _string(buf, pos)
        out[k] = v
    return out
