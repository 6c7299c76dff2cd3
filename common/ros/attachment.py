"""The attachment rmw_zenoh_cpp sends with every message, and expects on every message it takes.

Since rmw_zenoh 0.2.4 (Jazzy) and 0.6 (Kilted) it is positional, zenoh-ext serialised:
``int64 sequence_number``, ``int64 source_timestamp`` (ns), ``uint8[16] source_gid`` (a
sequence: its length as LEB128, then the bytes) — 33 bytes. A subscriber of rmw_zenoh drops
a sample without one ("Unable to obtain attachment").
"""

from __future__ import annotations

from dataclasses import dataclass

import zenoh
from zenoh.ext import Int64, ZDeserializeError, z_deserialize, z_serialize

from common.errors import WireError
from common.ros.names import GID_SIZE


@dataclass(frozen=True)
class Attachment:
    """What rmw_zenoh attaches: the publisher's sequence number, its send time and its GID."""

    sequence_number: int
    source_timestamp: int
    source_gid: bytes

    def encode(self) -> bytes:
        if len(self.source_gid) != GID_SIZE:
            raise ValueError(f"a GID has {GID_SIZE} bytes, not {len(self.source_gid)}")
        return z_serialize((Int64(self.sequence_number), Int64(self.source_timestamp), self.source_gid)).to_bytes()

    @classmethod
    def decode(cls, data: bytes) -> "Attachment":
        """The attachment in ``data``; WireError when it is not one."""
        try:
            seq, stamp, gid = z_deserialize(tuple[Int64, Int64, bytes], zenoh.ZBytes(data))
        except (ZDeserializeError, ValueError, TypeError) as exc:
            raise WireError(f"not an rmw_zenoh attachment ({len(data)} bytes): {exc}") from None
        if len(gid) != GID_SIZE:
            raise WireError(f"rmw_zenoh attachment with a {len(gid)}-byte GID (not {GID_SIZE})")
        return cls(int(seq), int(stamp), bytes(gid))
