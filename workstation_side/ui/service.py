"""Run the page's server on a thread of its own, beside a process's Zenoh work.

The workstation (``--ui``) and ``heeler ui`` both start a :class:`UiService`: its own asyncio
loop on a daemon thread, so the caller's threads (pipelines, signal handling) stay as they are.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from typing import Mapping

from aiohttp import web

from common.config.ui import UiSection
from common.errors import ConfigError
from common.transport import Wire
from workstation_side.ui.server import UiServer

log = logging.getLogger(__name__)


def parse_address(text: str, *, option: str = "--ui") -> tuple[str, int]:
    """``HOST:PORT`` (``[::1]:8080`` for IPv6) → (host, port); ConfigError naming ``option`` otherwise."""
    host, sep, port = text.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ConfigError(option, "", f"{text!r}: expected HOST:PORT, e.g. 127.0.0.1:8080 (port 0-65535)")
    return host, int(port)


class UiService:
    """The page served at ``host:port`` for the robots of ``wires``; ``start()`` returns once it listens."""

    def __init__(self, ui: UiSection, wires: Mapping[str, Wire], *, host: str | None = None,
                 port: int | None = None, lidar_yaw_deg: float = 0.0) -> None:
        self.server = UiServer(ui, wires, lidar_yaw_deg=lidar_yaw_deg)
        self.host = host if host is not None else ui.host
        self.port = port if port is not None else ui.port
        self._loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="ui", daemon=True)

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def start(self) -> "UiService":
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise ConfigError("ui", "port", f"= {self.port}: cannot serve the page on {self.host}:{self.port}: "
                                            f"{self._error}") from None
        log.info("ui: serving %s for %s", self.url, ", ".join(self.server.feeds))
        return self

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._serve())
        except BaseException as exc:  # reported to start()
            self._error = exc
            self._ready.set()
            loop.close()
            return
        self._ready.set()
        loop.run_forever()
        loop.run_until_complete(self._runner.cleanup())
        loop.close()

    async def _serve(self) -> None:
        self._runner = web.AppRunner(self.server.app(), access_log=None, handle_signals=False, shutdown_timeout=1.0)
        await self._runner.setup()
        try:
            await web.TCPSite(self._runner, self.host, self.port).start()
        except BaseException:
            await self._runner.cleanup()
            raise
        if self.port == 0:  # an ephemeral port: say which one
            self.port = self._runner.addresses[0][1]

    def stop(self) -> None:
        """Close every browser's connection and stop serving (the wires stay open: they are the caller's)."""
        if self._loop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(timeout=5.0)
