"""Write a rosbag2 directory with MCAP storage, the way a live recorder needs it.

The MCAP files are written by the official ``mcap`` writer (profile ``ros2``, ``ros2msg``
schemas, ``cdr`` messages, chunked, optionally zstd); rosbags gives the schema texts (each
``.msg`` with its dependencies, as MCAP's ros2msg encoding expects) and the RIHS01 type
hashes from its typestore; metadata.yaml (rosbag2 version 9) is written here. What a
recorder needs besides plain writing:

* each message keeps its publisher's send time as MCAP ``publish_time`` and its frame
  counter as MCAP ``sequence`` (the Zenoh frame attachment), so a replay reproduces them;
* the open chunk is closed and flushed on demand (every ``flush_interval_s``), so a killed
  recorder leaves a file whose every flushed chunk :mod:`common.recording.repair` recovers;
* files split by size or duration (``<name>_0.mcap``, ``<name>_1.mcap``, ... as rosbag2 does),
  each with every topic's schema and channel;
* chunks close at a configurable size.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Sequence

from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.interfaces import Qos

from common import messages as m
from common.errors import BagError
from common.recording.qos import qos_dicts, qos_text, yaml_text

ROSBAG2_VERSION = 9  # rosbag2 metadata version of ROS 2 Jazzy
ROS_DISTRO = "jazzy"
_COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD}


@dataclass(frozen=True)
class FileEntry:
    """One closed .mcap file of a bag, as metadata.yaml lists it."""

    name: str
    start_ns: int
    duration_ns: int
    messages: int


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag: its ROS name and type, schema text, type hash and offered QoS."""

    id: int
    name: str
    type: str
    msgdef: str
    rihs01: str
    qos: tuple[Qos, ...] = ()
    serialization_format: str = "cdr"


@dataclass
class _Counts:
    messages: int = 0
    start_ns: int = 0
    end_ns: int = 0

    def add(self, log_ns: int) -> None:
        self.start_ns = log_ns if not self.messages else min(self.start_ns, log_ns)
        self.end_ns = log_ns if not self.messages else max(self.end_ns, log_ns)
        self.messages += 1


class _McapFile:
    """One .mcap file of the bag, written by the mcap writer, with its schemas and channels."""

    def __init__(self, path: Path, *, chunk_bytes: int, compression: str) -> None:
        try:
            self._fh: BinaryIO = path.open("xb")
        except FileExistsError:
            raise BagError(f"{path} exists already, not overwriting") from None
        self.path = path
        self._writer = McapWriter(self._fh, chunk_size=chunk_bytes, compression=_COMPRESSION[compression])
        self._writer.start(profile="ros2", library="heeler (mcap)")
        self._schemas: dict[str, int] = {}
        self._channels: dict[int, int] = {}  # BagTopic.id -> channel id
        self.counts = _Counts()
        self._written = self._fh.tell()
        self._pending = 0  # bytes handed to the writer since it last wrote to the file (the open chunk)

    def add(self, topic: BagTopic) -> None:
        schema = self._schemas.get(topic.type)
        if schema is None:
            schema = self._writer.register_schema(topic.type, "ros2msg", topic.msgdef.encode())
            self._schemas[topic.type] = schema
        self._channels[topic.id] = self._writer.register_channel(
            topic.name, topic.serialization_format, schema,
            {"offered_qos_profiles": qos_text(topic.qos), "topic_type_hash": topic.rihs01})

    def write(self, topic: BagTopic, log_ns: int, data: bytes | memoryview, publish_ns: int, sequence: int) -> None:
        self._writer.add_message(self._channels[topic.id], log_time=log_ns, data=bytes(data),
                                 publish_time=publish_ns, sequence=sequence & 0xFFFFFFFF)
        self.counts.add(log_ns)
        now = self._fh.tell()
        self._pending = 0 if now != self._written else self._pending + len(data)
        self._written = now

    def flush(self) -> None:
        self._writer.flush()
        self._written, self._pending = self._fh.tell(), 0

    @property
    def size(self) -> int:
        """Bytes of the file so far, about the open chunk included."""
        return self._written + self._pending

    def entry(self) -> FileEntry:
        c = self.counts
        return FileEntry(self.path.name, c.start_ns if c.messages else 0, c.end_ns - c.start_ns, c.messages)

    def close(self, metadata_text: str) -> None:
        """Write rosbag2's metadata record, the summary and the footer."""
        self._writer.add_metadata("rosbag2", {"serialized_metadata": metadata_text})
        self._writer.finish()
        self._fh.close()

    def abandon(self) -> None:
        self._fh.close()


class BagWriter:
    """A rosbag2 (version 9) MCAP bag that flushes, splits and keeps publish times and sequences.

    :meth:`open`, then :meth:`add_topic` once per topic and :meth:`write_message`; call
    :meth:`flush` periodically and :meth:`close` at the end (writes metadata.yaml).
    """

    def __init__(self, path: Path | str, *, chunk_bytes: int = 1 << 20, split_bytes: int = 0, split_ns: int = 0,
                 compression: str = "none", file_stem: str | None = None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already, not overwriting")
        if compression not in _COMPRESSION:
            raise BagError(f"unknown compression {compression!r} (none, zstd)")
        self.compression = compression
        self.chunk_bytes = chunk_bytes
        self.split_bytes = split_bytes
        self.split_ns = split_ns
        self.file_stem = file_stem or self.path.name
        self.topics: list[BagTopic] = []
        self.counts: dict[int, int] = {}  # BagTopic.id -> messages
        self.custom_data: dict[str, str] = {}
        self.closed_files: list[FileEntry] = []
        self._total = _Counts()
        self._file: _McapFile | None = None

    @property
    def metapath(self) -> Path:
        return self.path / "metadata.yaml"

    def set_custom_data(self, key: str, value: str) -> None:
        """A ``custom_data`` entry of metadata.yaml."""
        self.custom_data[str(key)] = str(value)

    def open(self) -> None:
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except FileExistsError:
            raise BagError(f"{self.path} exists already, not overwriting") from None
        self._file = self._new_file()

    def _new_file(self) -> _McapFile:
        name = f"{self.file_stem}_{len(self.closed_files)}.mcap"
        file = _McapFile(self.path / name, chunk_bytes=self.chunk_bytes, compression=self.compression)
        for topic in self.topics:
            file.add(topic)
        return file

    def _current(self) -> _McapFile:
        if self._file is None:
            raise BagError(f"{self.path}: the bag is not open")
        return self._file

    def add_topic(self, name: str, typename: str, *, qos: Sequence[Qos] = (), msgdef: str | None = None,
                  rihs01: str | None = None, serialization_format: str = "cdr") -> BagTopic:
        """Register a topic; its schema text and type hash come from heeler's typestore unless given."""
        if any(t.name == name and t.type == typename for t in self.topics):
            raise BagError(f"{self.path}: topic {name} ({typename}) added twice")
        if msgdef is None or rihs01 is None:
            store = m.typestore()
            if typename not in store.fielddefs:
                raise BagError(f"{name}: type {typename} is unknown, give its definition and hash")
            msgdef = store.generate_msgdef(typename, ros_version=2)[0] if msgdef is None else msgdef
            rihs01 = store.hash_rihs01(typename) if rihs01 is None else rihs01
        topic = BagTopic(len(self.topics) + 1, name, typename, msgdef, rihs01, tuple(qos), serialization_format)
        self._current().add(topic)
        self.topics.append(topic)
        self.counts[topic.id] = 0
        return topic

    def write_message(self, topic: BagTopic, log_ns: int, data: bytes | memoryview, *,
                      publish_ns: int | None = None, sequence: int = 0) -> None:
        """Write one message received at ``log_ns`` (sent at ``publish_ns``, frame counter ``sequence``)."""
        file = self._current()
        if file.counts.messages and self._split_due(file, log_ns):
            self.split()
            file = self._current()
        file.write(topic, log_ns, data, log_ns if publish_ns is None else publish_ns, sequence)
        self.counts[topic.id] += 1
        self._total.add(log_ns)

    def _split_due(self, file: _McapFile, log_ns: int) -> bool:
        return bool((self.split_bytes and file.size >= self.split_bytes)
                    or (self.split_ns and log_ns - file.counts.start_ns >= self.split_ns))

    def split(self) -> None:
        """Close the current file and go on in the next one."""
        old = self._current()
        self.closed_files.append(old.entry())
        old.close(self._metadata_text(self.closed_files))
        self._file = self._new_file()

    def flush(self) -> None:
        """Close the open chunk and hand everything to the operating system."""
        self._current().flush()

    @property
    def size(self) -> int:
        """Bytes of the current file so far."""
        return self._current().size

    @property
    def files(self) -> list[FileEntry]:
        """Every file of the bag so far, the open one last."""
        return self.closed_files + ([self._file.entry()] if self._file is not None else [])

    def close(self) -> None:
        """Close the last file and write metadata.yaml (atomically)."""
        file = self._current()
        self.closed_files.append(file.entry())
        file.close(self._metadata_text(self.closed_files))
        self._file = None
        tmp = self.metapath.with_suffix(".yaml.tmp")
        tmp.write_text(yaml_text({"rosbag2_bagfile_information": self._metadata(self.closed_files)}), "utf8")
        tmp.replace(self.metapath)

    def abort(self) -> None:
        """Stop writing without closing the file properly (the caller discards the bag)."""
        if self._file is not None:
            self._file.abandon()
            self._file = None

    def _metadata_text(self, files: list[FileEntry]) -> str:
        return yaml_text(self._metadata(files)).strip()

    def _metadata(self, files: list[FileEntry]) -> dict[str, Any]:
        """The rosbag2_bagfile_information of rosbag2 version 9, for every file."""
        total = self._total
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "relative_file_paths": [f.name for f in files],
            "duration": {"nanoseconds": total.end_ns - total.start_ns if total.messages else 0},
            "starting_time": {"nanoseconds_since_epoch": total.start_ns if total.messages else 0},
            "message_count": total.messages,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": t.serialization_format,
                                    "offered_qos_profiles": qos_dicts(t.qos), "type_description_hash": t.rihs01},
                 "message_count": self.counts[t.id]}
                for t in self.topics
            ],
            # Chunk compression is MCAP's own business; rosbag2 calls it no (file/message) compression.
            "compression_format": "",
            "compression_mode": "",
            "files": [{"path": f.name, "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                       "duration": {"nanoseconds": f.duration_ns}, "message_count": f.messages} for f in files],
            "custom_data": {**self.custom_data, "heeler.chunk_compression": self.compression},
            "ros_distro": ROS_DISTRO,
        }

