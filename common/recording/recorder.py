"""The recorder: every sample of a robot's keys, bytes as received, into a rosbag2/MCAP bag.

Zenoh's callback only queues the sample (payload, receive time, frame attachment); a
writer thread drains the queue into a :class:`BagWriter` and closes and flushes the open
chunk every ``flush_interval_s``, so the network never waits for the disk and a killed
recorder loses about one interval. A queue beyond ``queue_max_mb`` (a disk that stalls)
drops new samples, counted per key. Keys whose type is unknown are skipped and counted.
Latched topics (camera_info) are fetched once, since they are never published.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import zenoh

from common import messages as m
from common.config.recording import RecordingSection
from common.errors import ConfigError
from common.recording.bagwriter import BagTopic, BagWriter
from common.recording.topics import FETCHED, RecordedTopic, TopicResolver, key_patterns, offered_qos, overlapping, \
    parse_types
from common.status import OK, WARN
from common.transport import BadInput, SampleInfo, Subscription, Wire

log = logging.getLogger(__name__)

_MB = 1_000_000
_Item = tuple[RecordedTopic, bytes, SampleInfo]


@dataclass
class RecordingSummary:
    """What a recording holds when it is closed."""

    path: Path
    messages: int = 0
    bytes: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)  # unknown keys
    dropped: dict[str, int] = field(default_factory=dict)  # queue full
    files: int = 0
    duration_s: float = 0.0
    busy_s: float = 0.0  # the writer thread's time writing and flushing (its capacity: bytes / busy_s)

    def line(self) -> str:
        extra = ""
        if self.skipped:
            extra += f", skipped {sum(self.skipped.values())} of unknown type ({', '.join(sorted(self.skipped))})"
        if self.dropped:
            extra += f", DROPPED {sum(self.dropped.values())} (disk too slow)"
        return (f"{self.path}: {self.messages} messages, {self.bytes / _MB:.1f} MB, {len(self.per_topic)} topics, "
                f"{self.duration_s:.1f} s, {self.files} file(s), writer busy {self.busy_s:.2f} s{extra}")


class Recorder:
    """Records the keys ``patterns`` (relative to each namespace) of a robot, or of several robots
    (``namespaces``, default the wire's), into ``out``: each robot's topics under its own ROS names,
    its tf tree under its own frame prefix."""

    def __init__(self, wire: Wire, out: Path | str, cfg: RecordingSection, *,
                 patterns: Sequence[str] = ("**",), namespaces: Sequence[str] = ()) -> None:
        self.wire = wire
        self.cfg = cfg
        self.namespaces = tuple(namespaces) or (wire.namespace,)
        self.resolver = TopicResolver(self.namespaces[0], parse_types(cfg.types), style=wire.keys,
                                      also=self.namespaces[1:])
        self.key_exprs = list(dict.fromkeys(e for ns in self.namespaces for e in key_patterns(wire.keys, ns, patterns)))
        clash = overlapping(self.key_exprs)
        if clash:
            raise ConfigError("--keys", " ".join(patterns), f"{clash[0]} and {clash[1]} overlap; "
                              "each sample would be recorded twice")
        self.writer = BagWriter(out, chunk_bytes=int(cfg.chunk_size_mb * _MB), split_bytes=int(cfg.split_size_mb * _MB),
                                split_ns=int(cfg.split_duration_s * 1e9), compression=cfg.compression)
        self.writer.set_custom_data("heeler.namespace", " ".join(self.namespaces))
        self.writer.set_custom_data("heeler.keys", " ".join(self.key_exprs))
        self.skipped = BadInput(log_period_s=30.0, logger=log)
        self.dropped = BadInput(log_period_s=5.0, logger=log)
        self.summary = RecordingSummary(Path(out))
        self._topics: dict[str, BagTopic] = {}
        self._queue: collections.deque[_Item] = collections.deque()
        self._queued_bytes = 0
        self._wake = threading.Condition()
        self._stop = threading.Event()
        self._subs: list[Subscription] = []
        self._writer_thread = threading.Thread(target=self._write_loop, name="recorder", daemon=True)
        self._latch_thread = threading.Thread(target=self._fetch_latched, name="recorder-latched", daemon=True)
        self.error: BaseException | None = None

    # -- receiving ------------------------------------------------------------------------

    def start(self) -> "Recorder":
        self.writer.open()
        self._writer_thread.start()
        for expr in self.key_exprs:
            self._subs.append(self.wire.subscribe_raw(expr, self._on_sample))
        self._latch_thread.start()
        log.info("recording %s into %s", " ".join(self.key_exprs), self.writer.path)
        return self

    def _on_sample(self, payload: bytes, info: SampleInfo) -> None:
        recorded = self.resolver.resolve(info.key)
        if recorded is None:
            self.skipped.record(info.key, "type unknown (not in the topic table nor in [recording] types); skipped")
            return
        self._enqueue((recorded, payload, info))

    def _enqueue(self, item: _Item) -> None:
        size = len(item[1])
        with self._wake:
            if self._queued_bytes + size > self.cfg.queue_max_mb * _MB:
                self.dropped.record(item[2].key, f"{self._queued_bytes / _MB:.0f} MB wait for the disk; dropped")
                return
            self._queue.append(item)
            self._queued_bytes += size
            self._wake.notify()

    def _fetch_latched(self) -> None:
        """Latched topics published once (tf_static) went out before the recorder started: ask for each
        until it answers, unless it came in meanwhile. With rmw_zenoh keys the subscription's history has them."""
        if self.wire.rmw_zenoh:
            return
        wires = {ns: self.wire if ns == self.wire.namespace else self.wire.sharing(ns) for ns in self.namespaces}
        wanted = [(w, t) for w in wires.values() for t in FETCHED if self._wanted(w.key(t))]
        try:
            while wanted and not self._stop.is_set():
                for w, topic in list(wanted):
                    payload = w.fetch_raw(topic, timeout_s=2.0)
                    if topic.ros_name(w.namespace) in self.summary.per_topic:
                        wanted.remove((w, topic))  # published while we were asking
                    elif payload is not None:
                        self._on_sample(payload, SampleInfo(w.key(topic), time.time_ns(), len(payload)))
                        wanted.remove((w, topic))
                self._stop.wait(1.0)
        finally:
            for w in wires.values():
                if w is not self.wire:
                    w.close()

    def _wanted(self, key_expr: str) -> bool:
        k = zenoh.KeyExpr(key_expr)
        return any(zenoh.KeyExpr(e).includes(k) for e in self.key_exprs)

    # -- writing --------------------------------------------------------------------------

    def _write_loop(self) -> None:
        interval = self.cfg.flush_interval_s
        next_flush = time.monotonic() + interval
        try:
            while True:
                with self._wake:
                    while not self._queue and not self._stop.is_set():
                        remaining = next_flush - time.monotonic()
                        if remaining <= 0:
                            break
                        self._wake.wait(remaining)
                    batch = list(self._queue)
                    self._queue.clear()
                    self._queued_bytes = 0
                    stopping = self._stop.is_set()
                t0 = time.perf_counter()
                for item in batch:
                    self._write(*item)
                if time.monotonic() >= next_flush:
                    self.writer.flush()
                    next_flush = time.monotonic() + interval
                self.summary.busy_s += time.perf_counter() - t0
                if stopping:
                    with self._wake:
                        if not self._queue:
                            return
        except BaseException as exc:  # a full disk, a bug: stop recording loudly rather than silently
            self.error = exc
            log.exception("recorder stopped writing")

    def _write(self, recorded: RecordedTopic, payload: bytes, info: SampleInfo) -> None:
        topic = self._topics.get(recorded.key)
        if topic is None:
            topic = self.writer.add_topic(recorded.ros_name, recorded.type, qos=[offered_qos(recorded.topic)])
            self._topics[recorded.key] = topic
        sent = info.sent_ns if info.sent_ns is not None and info.sent_ns >= 0 else None  # MCAP times are unsigned
        self.writer.write_message(topic, info.receive_ns, payload, publish_ns=sent, sequence=info.frame or 0)
        s = self.summary
        s.messages += 1
        s.bytes += len(payload)
        s.per_topic[recorded.ros_name] = s.per_topic.get(recorded.ros_name, 0) + 1

    # -- stopping -------------------------------------------------------------------------

    def stop(self) -> RecordingSummary:
        """Stop receiving, write what is queued, close the bag (metadata.yaml); returns the summary."""
        for sub in self._subs:
            sub.close()
        with self._wake:
            self._stop.set()
            self._wake.notify_all()
        self._writer_thread.join()
        self._latch_thread.join(timeout=3.0)
        if self.error is None:
            self.writer.close()
        s = self.summary
        s.skipped, s.dropped = dict(self.skipped.counts), dict(self.dropped.counts)
        files = self.writer.files
        s.files = len(files)
        if s.messages:
            s.duration_s = (max(f.start_ns + f.duration_ns for f in files) - min(f.start_ns for f in files)) / 1e9
        return s

    def status(self) -> Any:
        """DiagnosticStatus of the recorder (for the 1 Hz status)."""
        s = self.summary
        level = WARN if self.dropped.total or self.error else OK
        return m.diagnostic_status("recorder", level, f"{s.messages} messages, {s.bytes / _MB:.1f} MB",
                                   {"messages": s.messages, "bytes": s.bytes, "skipped": self.skipped.total,
                                    "dropped": self.dropped.total, "queued_bytes": self._queued_bytes,
                                    "path": str(self.writer.path)})
