"""Periodic diagnostics: every process publishes a DiagnosticArray on `status`."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable

from common import messages as m
from common.keys import STATUS
from common.transport import Wire

log = logging.getLogger(__name__)

OK, WARN, ERROR, STALE = 0, 1, 2, 3

StatusProvider = Callable[[], Any]  # returns a diagnostic_msgs/DiagnosticStatus


class StatusReporter:
    """Collects a DiagnosticStatus from each provider and publishes them every ``period_s``."""

    def __init__(self, wire: Wire, *, period_s: float = 1.0) -> None:
        self._wire = wire
        self._period = period_s
        self._providers: list[StatusProvider] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="status", daemon=True)

    def add(self, provider: StatusProvider) -> None:
        self._providers.append(provider)

    def start(self) -> "StatusReporter":
        self._thread.start()
        return self

    def snapshot(self) -> Any:
        insecure = self._wire.insecure_status()  # in every status while it listens without TLS
        statuses = [insecure] if insecure is not None else []
        for provider in self._providers:
            try:
                statuses.append(provider())
            except Exception:  # one broken provider must not silence the others
                log.exception("status provider failed")
        return m.diagnostic_array(m.now_ns(), statuses)

    def publish_now(self) -> None:
        self._wire.publish(STATUS, self.snapshot())

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            self.publish_now()
            next_t += self._period
            self._stop.wait(max(0.0, next_t - time.monotonic()))

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
