"""Detection of one frame overlapped with tracking and identifying the one before it (live only).

A perception frame is detect → track → identify, and only the detector needs nothing from the frame
before: onnxruntime releases the GIL, so on two cores the tracker and the identifier of frame N (numpy
and Python) can run while the detector works on frame N + 1. :class:`Overlap` runs the two halves on a
thread each, fed latest-only: the detector takes the newest frame as soon as the other half has taken
the previous detection (never more than one frame ahead, so nothing it detects goes stale), and the
second half finishes frames strictly in order. A frame's latency is unchanged; frames per second
approach the detector's own. Lockstep replay (one frame in, its outputs out) never uses it.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable, Iterable

log = logging.getLogger(__name__)


class Overlap:
    """Two worker threads: ``detect(frame)`` on the newest frame, ``finish(frame, found)`` in order.

    ``publish(topic, msg)`` sends what ``finish`` returns. A frame offered while the detector is busy
    replaces the one still waiting (counted in ``skipped``), as the latest-only subscriptions do.
    ``on_done(started)`` is called after each frame with outputs, with the ``perf_counter`` time its
    detection started (timing).
    """

    def __init__(self, detect: Callable[[Any], Any], finish: Callable[[Any, Any], Iterable[tuple[Any, Any]]],
                 publish: Callable[[Any, Any], None], *, on_done: Callable[[float], None] | None = None,
                 name: str = "perception") -> None:
        self._detect, self._finish, self._publish, self._on_done = detect, finish, publish, on_done
        self._cond = threading.Condition()
        self._waiting: Any = None                    # the newest frame, not yet taken by the detector
        self._detected: tuple[Any, Any, float] | None = None  # (frame, found, detect start) for the finisher
        self._closed = False
        self.offered = 0
        self.skipped = 0
        self.finished = 0  # frames done (outputs published or nothing to publish), failures included
        self.failures = 0
        self._threads = [threading.Thread(target=self._detect_loop, name=f"{name}:detect", daemon=True),
                         threading.Thread(target=self._finish_loop, name=f"{name}:finish", daemon=True)]
        for t in self._threads:
            t.start()

    def offer(self, frame: Any) -> None:
        """Hand over a frame; returns at once."""
        with self._cond:
            self.offered += 1
            if self._waiting is not None:
                self.skipped += 1
            self._waiting = frame
            self._cond.notify_all()

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Wait until no frame is waiting for the detector (a replay that feeds frames as fast as
        perception takes them, decoding the next while this one is detected); whether it is so."""
        with self._cond:
            return self._cond.wait_for(lambda: self._waiting is None or self._closed, timeout)

    def close(self) -> None:
        """Stop both threads once what they are doing is done."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(timeout=5.0)

    def _detect_loop(self) -> None:
        while True:
            with self._cond:
                # Wait for a frame, and for the finisher to have taken the last detection: one ahead at most.
                while not self._closed and (self._waiting is None or self._detected is not None):
                    self._cond.wait()
                if self._closed:
                    return
                frame, self._waiting = self._waiting, None
                self._cond.notify_all()              # wait_ready()
            t0 = time.perf_counter()
            try:
                found = self._detect(frame)
            except Exception:  # a bug must not stop perception for good
                log.exception("detecting a frame failed")
                with self._cond:
                    self.failures += 1
                    self.finished += 1
                continue
            with self._cond:
                self._detected = (frame, found, t0)
                self._cond.notify_all()

    def _finish_loop(self) -> None:
        while True:
            with self._cond:
                while not self._closed and self._detected is None:
                    self._cond.wait()
                if self._detected is None:
                    return
                (frame, found, t0), self._detected = self._detected, None
                self._cond.notify_all()              # the detector may take the next frame now
            outputs: list = []
            try:
                outputs = list(self._finish(frame, found))
                for topic, msg in outputs:
                    self._publish(topic, msg)
            except Exception:
                log.exception("tracking or identifying a frame failed")
                self.failures += 1
            if outputs and self._on_done is not None:
                self._on_done(t0)
            with self._cond:
                self.finished += 1
                self._cond.notify_all()

