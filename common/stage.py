"""Stages and the bus that connects them, locally or over Zenoh.

A stage is a plain object that turns input messages into output messages and knows
nothing of the transport (DESIGN §1). The :class:`Bus` of a process delivers a stage's
outputs to the stages of the same process by a direct call, and to other processes by
publishing them on the :class:`~common.transport.Wire`; it subscribes on the wire to the
inputs that no local stage or source produces. Which stages a process runs comes from
``[placement]``; the code of a stage is the same wherever it runs, and the lockstep runner
drives the same stages with no wire at all.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from contextlib import nullcontext
from dataclasses import dataclass, field
from typing import Any, Iterable, Protocol, Sequence

from common import messages as m
from common.errors import WireError
from common.keys import Delivery, Topic
from common.transport import SampleInfo, Wire

log = logging.getLogger(__name__)

Output = tuple[Topic, Any]


class Stage(Protocol):
    """Input messages in, output messages out; no transport inside."""

    name: str
    inputs: Sequence[Topic]
    outputs: Sequence[Topic]

    def handle(self, topic: Topic, msg: Any, now_ns: int) -> Iterable[Output]:
        """React to one message of ``topic`` at time ``now_ns``; return the messages to emit."""
        ...


def local_topic(name: str) -> Topic:
    """A topic that only ever travels inside one process (e.g. decoded, paired frames)."""
    return Topic(f"local/{name}", "", Delivery.LOCAL, "in-process only")


@dataclass
class _Slot:
    stage: Stage
    lock: threading.Lock = field(default_factory=threading.Lock)


class Bus:
    """Routes messages between the stages of one process and the wire.

    ``publish`` delivers to every local stage that takes the topic (depth first, outputs
    routed the same way) and, unless the topic is local-only, puts it on the wire where
    another process may take it. ``connect()`` subscribes on the wire to every input
    that nothing in this process produces.
    """

    def __init__(self, wire: Wire | None = None, *, clock_ns: Any = None, observer: Any = None,
                 timed: bool = False) -> None:
        self.wire = wire
        # ``timed``: wall seconds spent in each stage's handle and each tap, by name (benchmarks; off in
        # the processes). A stage's time leaves out its outputs' delivery, so the figures add up.
        self.timing: collections.Counter[str] | None = collections.Counter() if timed else None
        self._observer = observer  # called as observer(topic, msg, info) for every sample from the wire
        self._slots: list[_Slot] = []
        self._routes: dict[str, list[_Slot]] = {}  # topic name -> the slots taking it, in order (built on use)
        self._produced: set[str] = set()
        self._taps: dict[str, list[Any]] = {}
        self._clock = clock_ns or time.time_ns

    def add(self, stage: Stage) -> Stage:
        """Run ``stage`` in this process."""
        self._slots.append(_Slot(stage))
        self._routes.clear()
        self._produced.update(t.name for t in stage.outputs)
        return stage

    def produces(self, *topics: Topic) -> None:
        """Declare topics that a source of this process (a camera, a driver) publishes here."""
        self._produced.update(t.name for t in topics)

    def tap(self, topic: Topic, callback: Any) -> None:
        """Also call ``callback(msg)`` for every message of ``topic`` published here (tests, UIs)."""
        self._taps.setdefault(topic.name, []).append(callback)

    @property
    def stages(self) -> list[Stage]:
        return [s.stage for s in self._slots]

    def consumes(self, topic: Topic) -> bool:
        """Whether a stage or a tap of this process takes ``topic``."""
        return bool(self._taps.get(topic.name)) or bool(self._route(topic.name))

    def _route(self, name: str) -> list[_Slot]:
        """The slots whose stage takes topic ``name`` (a stage's inputs are fixed once it is added)."""
        route = self._routes.get(name)
        if route is None:
            route = self._routes[name] = [s for s in self._slots if any(t.name == name for t in s.stage.inputs)]
        return route

    def receive(self, topic: Topic, msg: Any, info: SampleInfo | None = None) -> None:
        """A message from another process: to this process's stages and taps only (never back out)."""
        self._deliver(topic, msg, self._clock(), info)

    def connect(self, *, ordered: bool = False) -> list[Topic]:
        """Subscribe on the wire to the inputs nobody here produces; returns those topics.

        ``ordered``: one subscription for all of them, so every message reaches the stages in
        the order it arrived and none is skipped (Zenoh runs each subscriber's callback on a
        thread of its own, and images are latest-only); lockstep replay needs this.
        """
        wanted: dict[str, Topic] = {}
        for slot in self._slots:
            for t in slot.stage.inputs:
                if t.name not in self._produced and t.delivery is not Delivery.LOCAL:
                    wanted[t.name] = t
        if self.wire is not None and ordered:
            self._subscribe_ordered(list(wanted.values()))
        elif self.wire is not None:
            for slot in self._slots:
                # A stage that can work on threads of its own once its input comes live from the wire
                # (never in lockstep) publishes what it makes with the bus's publish.
                live = getattr(slot.stage, "live", None)
                if callable(live):
                    live(self.publish)
            for t in wanted.values():
                self.wire.subscribe(t, self._from_wire(t))
        return list(wanted.values())

    def _subscribe_ordered(self, topics: list[Topic]) -> None:
        assert self.wire is not None
        routes = {self.wire.key(t): (t, self._from_wire(t)) for t in topics}

        def on_sample(payload: bytes, info: SampleInfo) -> None:
            route = routes.get(info.key)
            if route is not None:  # a DecodeError is counted as bad input by the subscription
                route[1](m.decode(payload, route[0].type), info)

        self.wire.subscribe_raw(self.wire.pattern("**"), on_sample)

    def _from_wire(self, topic: Topic) -> Any:
        def deliver(msg: Any, info: SampleInfo) -> None:
            if self._observer is not None:
                self._observer(topic, msg, info)
            self.receive(topic, msg, info)

        return deliver

    def publish(self, topic: Topic, msg: Any, *, frame: int | None = None) -> None:
        """Emit ``msg`` on ``topic`` from this process."""
        now = self._clock()
        if self.wire is not None and topic.delivery is not Delivery.LOCAL:
            pub = self.wire.publisher(topic)
            if pub.has_subscribers:
                pub.publish(msg, frame=frame)
        self._deliver(topic, msg, now, None)

    def _deliver(self, topic: Topic, msg: Any, now: int, info: SampleInfo | None) -> None:
        timing = self.timing
        for cb in self._taps.get(topic.name, ()):
            t0 = time.perf_counter() if timing is not None else 0.0
            cb(msg)
            if timing is not None:
                timing[f"tap {getattr(cb, '__qualname__', 'tap')}"] += time.perf_counter() - t0
        for slot in self._route(topic.name):
            # A stage that says it is ``concurrent`` locks what it shares itself (the FramePairer
            # decodes color and depth at once on their two delivering threads).
            with nullcontext() if getattr(slot.stage, "concurrent", False) else slot.lock:
                t0 = time.perf_counter() if timing is not None else 0.0
                try:
                    outputs = list(slot.stage.handle(topic, msg, now) or ())
                except WireError as exc:
                    source = info.key if info else topic.name
                    if self.wire is not None:
                        self.wire.bad_input.record(source, str(exc))
                    else:
                        log.warning("%s refused a message of %s: %s", slot.stage.name, topic.name, exc)
                    continue
                finally:
                    if timing is not None:
                        timing[slot.stage.name] += time.perf_counter() - t0
            for out_topic, out_msg in outputs:
                self.publish(out_topic, out_msg)
