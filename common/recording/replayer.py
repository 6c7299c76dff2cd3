"""The replayer: a recording's messages back on their keys, timed as recorded or in lockstep.

Timed: message i goes out at ``(log_i - log_0) / rate`` after the start, with each
topic's own delivery (QoS). Lockstep: see :mod:`common.recording.lockstep`. In both, the
bytes are the recorded ones, frame attachments are reproduced (the frame counter; the
send time is the replay's), and latched topics (camera_info) are also answered on query,
as the robot does.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator

from common import keys
from common.config.recording import RecordingSection
from common.errors import BagError
from common.keys import BridgeKeys, Topic
from common.recording.bag import Bag, BagMessage, header_stamp_ns
from common.recording.lockstep import AckGate
from common.recording.topics import LATCHED, KeyFilter, TopicResolver, key_patterns, lockstep_topic
from common.transport import TopicPublisher, Wire

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class ReplayOptions:
    """How to replay: speed, range, topics, and whom to wait for."""

    rate: float = 1.0
    loop: bool = False
    start_s: float | None = None  # from the recording's first message
    end_s: float | None = None
    keys: tuple[str, ...] = ()  # key patterns relative to the namespace ("/..." absolute); () = all
    exclude: tuple[str, ...] = ()
    lockstep: bool = False
    wait_for: str | None = None  # a role (liveliness) to wait for before starting


@dataclass
class ReplaySummary:
    messages: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    ack_timeouts: int = 0
    loops: int = 0
    wall_s: float = 0.0
    recorded_s: float = 0.0

    def line(self) -> str:
        lock = f", {self.frames} frames in lockstep, {self.ack_timeouts} ack timeout(s)" if self.frames else ""
        return (f"replayed {self.messages} messages on {len(self.per_topic)} topics: {self.recorded_s:.1f} s of "
                f"recording in {self.wall_s:.1f} s ({self.loops} pass(es)){lock}")


class Replayer:
    """Publishes a :class:`Bag` on ``wire`` as ``options`` say."""

    def __init__(self, wire: Wire, bag: Bag, cfg: RecordingSection, options: ReplayOptions = ReplayOptions()) -> None:
        if options.rate <= 0:
            raise BagError(f"--rate must be positive, not {options.rate}")
        self.wire, self.bag, self.cfg, self.options = wire, bag, cfg, options
        bridge = BridgeKeys()  # selections are matched against recorded ROS names, whatever the keys on the wire
        include = key_patterns(bridge, wire.namespace, options.keys) if options.keys else ["**"]
        self._wanted = KeyFilter(include, key_patterns(bridge, wire.namespace, options.exclude))
        self._resolver = TopicResolver(wire.namespace)
        self._color = keys.COLOR.ros_name(wire.namespace)
        self._images = {t.ros_name(wire.namespace): t.name for t in (keys.COLOR, keys.DEPTH)}  # ROS name -> acked name
        self._publishers: dict[str, TopicPublisher] = {}
        self._latched: dict[str, bytes] = {}
        self._others: list[Any] = []
        recorded = bag.topic_names()
        if options.lockstep and recorded is not None and not any(
                t in recorded and self._selected(t) for t in self._images):
            raise BagError(f"{bag.path}: lockstep replay paces by camera images, and none is selected "
                           f"({' '.join(sorted(self._images))})")
        self._gate = AckGate(wire) if options.lockstep else None
        self.summary = ReplaySummary()
        self._span: tuple[int, int] | None = None  # log times of the first and last message of this pass

    def _selected(self, ros_name: str) -> bool:
        return self._wanted(ros_name.lstrip("/"))

    def _range(self) -> tuple[int | None, int | None]:
        o = self.options
        if o.start_s is None and o.end_s is None:
            return None, None
        first = self.bag.start_ns()
        if first is None:
            return None, None
        start = first + int(o.start_s * 1e9) if o.start_s is not None else None
        end = first + int(o.end_s * 1e9) if o.end_s is not None else None
        return start, end

    def _messages(self) -> Iterator[BagMessage]:
        start, end = self._range()
        return self.bag.messages(topics=self._selected, start_ns=start, end_ns=end)

    # -- publishing -----------------------------------------------------------------------

    def _publisher(self, ros_name: str, typename: str) -> TopicPublisher:
        pub = self._publishers.get(ros_name)
        if pub is None:
            topic: Topic = self._resolver.for_replay(ros_name, typename)
            if self.options.lockstep:
                topic = lockstep_topic(topic)
            pub = self.wire.publisher_as(ros_name, topic)
            self._publishers[ros_name] = pub
        return pub

    def _send(self, msg: BagMessage) -> None:
        if msg.key in self._latched:
            self._latched[msg.key] = msg.data  # the queryable answers with the newest one sent
        self._publisher(msg.topic, msg.type).put_bytes(msg.data, frame=msg.frame)
        s = self.summary
        s.messages += 1
        s.per_topic[msg.topic] = s.per_topic.get(msg.topic, 0) + 1
        self._span = (msg.log_ns, msg.log_ns) if self._span is None else (self._span[0], msg.log_ns)

    def _serve_latched(self) -> None:
        """Answer queries on the latched topics with their first recorded value (before anything is sent);
        with rmw_zenoh keys the latched publishers' caches serve what was sent."""
        for topic in LATCHED if not self.wire.rmw_zenoh else ():
            k = self.wire.key(topic)
            recorded = self.bag.topic_names()
            if not self._selected(k) or (recorded is not None and "/" + k not in recorded):
                continue
            first = next(iter(self.bag.messages(topics=lambda name, k=k: name == "/" + k)), None)
            if first is None:
                continue
            self._latched[k] = first.data

            def on_query(query: Any, k: str = k) -> None:
                query.reply(k, self._latched[k])

            self._others.append(self.wire.session.declare_queryable(k, on_query))

    # -- running --------------------------------------------------------------------------

    def run(self, stop: threading.Event | None = None) -> ReplaySummary:
        """Replay (every pass when looping) until the end or ``stop``; returns what was sent."""
        stop = stop or threading.Event()
        self._serve_latched()
        if not self._wait_for_consumer(stop):
            return self.summary
        t0 = time.monotonic()
        one_pass = self._lockstep if self.options.lockstep else self._timed
        while not stop.is_set():
            self._span = None
            finished = one_pass(self._messages(), stop)
            if self._span is not None:
                self.summary.recorded_s += (self._span[1] - self._span[0]) / 1e9
            if not finished or self._span is None:
                break
            self.summary.loops += 1
            if not self.options.loop:
                break
            if self._gate is not None:
                self._gate.reset()
        self.summary.wall_s = time.monotonic() - t0
        return self.summary

    def _wait_for_consumer(self, stop: threading.Event) -> bool:
        role = self.options.wait_for
        if role:
            alive = threading.Event()
            self.wire.watch_alive(role, lambda _key, up: alive.set() if up else None)
            log.info("waiting for a %s process", role)
            while not alive.wait(0.1):
                if stop.is_set():
                    return False
        if self.options.lockstep:
            pub = self._publisher(self._color, keys.COLOR.type)
            log.info("lockstep: waiting for a consumer to subscribe to %s", pub.key)
            while not pub.has_subscribers:
                if stop.wait(0.05):
                    return False
        return True

    def _timed(self, messages: Iterable[BagMessage], stop: threading.Event) -> bool:
        """One pass in recorded time; False if stopped."""
        rate = self.options.rate
        start: tuple[float, int] | None = None
        for msg in messages:
            if start is None:
                start = (time.monotonic(), msg.log_ns)
            delay = start[0] + (msg.log_ns - start[1]) / 1e9 / rate - time.monotonic()
            if delay > 0 and stop.wait(delay):
                return False
            self._send(msg)
        return True

    def _lockstep(self, messages: Iterable[BagMessage], stop: threading.Event) -> bool:
        """One pass, each camera image held until the consumer acks it; False if stopped."""
        assert self._gate is not None
        for msg in messages:
            self._send(msg)
            image = self._images.get(msg.topic)
            if image is None:
                continue
            try:
                stamp = header_stamp_ns(msg.data)
            except BagError:
                continue  # the consumer refuses it as bad input, and acks nothing stamped
            self.summary.frames += image == keys.COLOR.name
            if not self._gate.wait(image, stamp, timeout_s=self.cfg.lockstep_timeout_s, stop=stop):
                if stop.is_set():
                    return False
                self.summary.ack_timeouts += 1
                log.warning("lockstep: %s stamped %d not acked within %.1f s; going on",
                            image, stamp, self.cfg.lockstep_timeout_s)
        return True

    def close(self) -> None:
        for pub in self._publishers.values():
            pub.close()
        for other in self._others:
            other.undeclare()

