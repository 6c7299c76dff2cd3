"""``heeler bag repair``: make a recording whole after its recorder was killed.

A killed recorder leaves .mcap files without their summary and footer, and no
metadata.yaml, so rosbags, ros2 bag and Foxglove refuse them. Every chunk flushed before
the kill is intact, though: the scanner reads them up to the first damaged record, and the
same :class:`BagWriter` that records rewrites them (same file boundaries, same schemas,
QoS, publish times and sequences) with a summary, a footer and metadata.yaml. The damaged
original is kept beside it as ``<name>.damaged`` unless asked not to.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

from common import messages as m
from common.config.recording import RecordingSection
from common.errors import BagError
from common.recording.bag import Bag
from common.recording.bagwriter import BagTopic, BagWriter
from common.recording.mcap_scan import MAGIC, McapChannel, McapScan
from common.recording.qos import parse_qos


@dataclass
class RepairReport:
    path: Path
    repaired: bool = False
    messages: int = 0
    damaged_files: dict[str, str] = field(default_factory=dict)  # name -> what was wrong
    bytes_lost: int = 0  # unreadable tail bytes
    skipped: dict[str, int] = field(default_factory=dict)  # topic -> messages of a type heeler cannot hash
    backup: Path | None = None

    def line(self) -> str:
        if not self.repaired:
            return f"{self.path}: intact, nothing to repair"
        lost = f", {self.bytes_lost} unreadable byte(s) dropped" if self.bytes_lost else ""
        skipped = f", skipped {sum(self.skipped.values())} of unknown type" if self.skipped else ""
        kept = f"; original kept as {self.backup}" if self.backup else ""
        return f"{self.path}: repaired, {self.messages} messages kept{lost}{skipped}{kept}"


def needs_repair(bag: Bag) -> bool:
    """Cheap check: metadata.yaml present and every file ends with MCAP's closing magic."""
    if bag.metadata is None:
        return True
    for path in bag.files:
        with path.open("rb") as fh:
            fh.seek(0, 2)
            if fh.tell() < 2 * len(MAGIC):
                return True
            fh.seek(-len(MAGIC), 2)
            if fh.read() != MAGIC:
                return True
    return False


def repair_bag(path: Path | str, cfg: RecordingSection = RecordingSection(), *, backup: bool = True,
               force: bool = False) -> RepairReport:
    """Rewrite the recording at ``path`` from what is intact; returns what was kept and lost."""
    bag = Bag(path)
    if not bag.path.is_dir():
        raise BagError(f"{bag.path}: repair works on a recording directory (the one holding the .mcap files)")
    report = RepairReport(bag.path)
    if not force and not needs_repair(bag):
        return report
    tmp = bag.path.with_name(bag.path.name + ".repairing")
    keep = bag.path.with_name(bag.path.name + ".damaged")
    if backup and keep.exists():
        raise BagError(f"{keep} exists already (an earlier repair's original); move it away first")
    if tmp.exists():
        shutil.rmtree(tmp)  # the leftover of an interrupted repair
    writer = BagWriter(tmp, chunk_bytes=int(cfg.chunk_size_mb * 1e6), compression=cfg.compression,
                       file_stem=bag.path.name)
    for k, v in ((bag.metadata or {}).get("custom_data") or {}).items():
        writer.set_custom_data(str(k), str(v))
    writer.set_custom_data("heeler.repaired", "true")
    hashes = _recorded_hashes(bag)
    writer.open()
    try:
        for index, file in enumerate(bag.files):
            if index:
                writer.split()
            _copy_file(McapScan(file), writer, hashes, report)
        writer.close()
    except BaseException:
        writer.abort()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if backup:
        bag.path.rename(keep)
        report.backup = keep
    else:
        shutil.rmtree(bag.path)
    tmp.rename(bag.path)
    report.repaired = True
    return report


def _copy_file(scan: McapScan, writer: BagWriter, hashes: dict[str, str], report: RepairReport) -> None:
    topics: dict[int, BagTopic | None] = {}
    for msg in scan.messages():
        if msg.channel_id not in topics:
            channel = scan.channels.get(msg.channel_id)
            topics[msg.channel_id] = _topic(writer, scan, channel, hashes) if channel else None
        topic = topics[msg.channel_id]
        if topic is None:
            channel = scan.channels.get(msg.channel_id)
            name = channel.topic if channel else f"channel {msg.channel_id}"
            report.skipped[name] = report.skipped.get(name, 0) + 1
            continue
        writer.write_message(topic, msg.log_ns, msg.data, publish_ns=msg.publish_ns, sequence=msg.sequence)
        report.messages += 1
    if not scan.complete:
        report.damaged_files[scan.path.name] = scan.problem
        report.bytes_lost += scan.file_bytes - scan.valid_bytes


def _topic(writer: BagWriter, scan: McapScan, channel: McapChannel, hashes: dict[str, str]) -> BagTopic | None:
    """The writer's topic for a scanned channel (its schema text kept), added on first use."""
    schema = scan.schemas.get(channel.schema_id)
    if schema is None:
        return None
    for topic in writer.topics:
        if topic.name == channel.topic and topic.type == schema.name:
            return topic
    rihs01 = channel.metadata.get("topic_type_hash") or _hash_of(schema.name, hashes)
    if rihs01 is None:
        return None
    return writer.add_topic(channel.topic, schema.name, msgdef=schema.data.decode(), rihs01=rihs01,
                            serialization_format=channel.message_encoding,
                            qos=parse_qos(channel.metadata.get("offered_qos_profiles")))


def _recorded_hashes(bag: Bag) -> dict[str, str]:
    """The RIHS01 type hashes metadata.yaml recorded, if it is there."""
    hashes: dict[str, str] = {}
    for entry in (bag.metadata or {}).get("topics_with_message_count") or []:
        meta = entry["topic_metadata"]
        if meta.get("type_description_hash"):
            hashes[meta["type"]] = meta["type_description_hash"]
    return hashes


def _hash_of(typename: str, recorded: dict[str, str]) -> str | None:
    """The RIHS01 hash of a type: as recorded, else from heeler's typestore, else unknown."""
    if typename in recorded:
        return recorded[typename]
    store = m.typestore()
    return store.hash_rihs01(typename) if typename in store.fielddefs else None
