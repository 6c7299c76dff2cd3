"""The page's web server (aiohttp): static files, a small HTTP API and one WebSocket per browser.

aiohttp because one small, well-kept asyncio library gives both the HTTP server and
WebSockets with per-connection flow control (``send_bytes`` waits while the socket is
full), with no ASGI server beside it. Over the WebSocket the server sends JSON text
messages (``{"type": item, "robot": ns, "data": ...}``) and binary image frames
(:mod:`workstation_side.ui.framing`); the browser sends ``watch``, ``ack`` and ``ping``.
Images are credit-based: at most ``[ui] credit`` frames of a stream are in flight to a
browser until it acknowledges one it has drawn, and at most ``max_fps`` colour frames a
second, so a slow browser or link sees fewer, newer frames — never a growing delay.
Commands are HTTP POSTs (``/api/robots/{ns}/select|estop|resume``), easy to script.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time
from pathlib import Path
from typing import Any, Mapping

from aiohttp import WSMsgType, web

from common.config.ui import UiSection
from common.transport import BadInput, Wire
from workstation_side.ui.commands import COMMANDS, BadCommand
from workstation_side.ui.feed import IMAGE_STREAMS, STATE_ITEMS, RobotFeed

log = logging.getLogger(__name__)

STATIC = Path(__file__).parent / "static"
BURST = 2.0  # colour frames a browser may get back to back (the rate limit's bucket)


def now_ms() -> float:
    return time.time() * 1000.0


class Browser:
    """One connected page: which robot and streams it watches, what it was sent, its credit."""

    def __init__(self, ws: web.WebSocketResponse, credit: int) -> None:
        self.ws = ws
        self.feed: RobotFeed | None = None
        self.streams: set[str] = set()
        self.sent: dict[str, int] = {}
        self.credit: dict[str, int] = {s: credit for s in IMAGE_STREAMS}
        self.full_credit = credit
        self.tokens = 0.0  # colour frames this browser may be sent now (a bucket refilled at max_fps)
        self.tokens_at = 0.0
        self.wake = asyncio.Event()
        self.outbox: list[dict[str, Any]] = []  # replies (pongs), sent by the sender task in order
        self.frames_sent = 0


class UiServer:
    """Serves the page for the robots of ``wires`` (namespace → Wire, each an ordinary Zenoh client)."""

    def __init__(self, ui: UiSection, wires: Mapping[str, Wire], *, lidar_yaw_deg: float = 0.0) -> None:
        if not wires:
            raise ValueError("the UI needs at least one robot namespace")
        self.ui = ui
        self.lidar_yaw_deg = lidar_yaw_deg  # the scan's 0° in the base frame ([lidar] mount_yaw_deg)
        self.feeds = {ns: RobotFeed(w, ui, on_change=lambda ns=ns: self._notify(ns)) for ns, w in wires.items()}
        self.browsers: set[Browser] = set()
        self.bad_input = BadInput(log_period_s=5.0)  # malformed messages from browsers: counted, logged, dropped
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stats_task: asyncio.Task | None = None

    # -- wiring -------------------------------------------------------------------------------
    def app(self) -> web.Application:
        app = web.Application()
        app.router.add_get("/", self._index)
        app.router.add_static("/static", STATIC)
        app.router.add_get("/ws", self._websocket)
        app.router.add_get("/api/robots", self._robots)
        app.router.add_get("/api/robots/{ns:.+}/state", self._state)
        app.router.add_post("/api/robots/{ns:.+}/{command}", self._command)
        app.on_startup.append(self._on_startup)
        app.on_shutdown.append(self._on_shutdown)
        return app

    async def _on_startup(self, app: web.Application) -> None:
        self._loop = asyncio.get_running_loop()
        for feed in self.feeds.values():
            feed.start()
        self._stats_task = asyncio.create_task(self._stats_loop())

    async def _on_shutdown(self, app: web.Application) -> None:
        if self._stats_task is not None:
            self._stats_task.cancel()
        for b in list(self.browsers):
            await b.ws.close(code=1001, message=b"server shutdown")

    def _notify(self, namespace: str) -> None:
        """From a Zenoh thread: wake the senders of the browsers watching ``namespace``."""
        loop = self._loop
        if loop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._wake, namespace)
            except RuntimeError:  # the loop closed meanwhile (shutdown)
                pass

    def _wake(self, namespace: str) -> None:
        for b in self.browsers:
            if b.feed is not None and b.feed.namespace == namespace:
                b.wake.set()

    async def _stats_loop(self) -> None:
        while True:
            await asyncio.sleep(self.ui.stats_period_s)
            watched = {b.feed.namespace for b in self.browsers if b.feed is not None}
            for ns in watched:
                self.feeds[ns].refresh_stats()

    # -- HTTP ---------------------------------------------------------------------------------
    async def _index(self, request: web.Request) -> web.FileResponse:
        return web.FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    def _hello(self) -> dict[str, Any]:
        ui = self.ui
        return {"robots": list(self.feeds), "server_ms": now_ms(),
                "config": {"max_fps": ui.max_fps, "depth_fps": ui.depth_fps, "stale_s": ui.stale_s,
                           "read_only": ui.read_only, "credit": ui.credit,
                           "lidar_yaw_deg": self.lidar_yaw_deg}}

    async def _robots(self, request: web.Request) -> web.Response:
        return web.json_response(self._hello())

    def _feed(self, request: web.Request) -> RobotFeed:
        ns = request.match_info["ns"]
        if ns not in self.feeds:
            raise web.HTTPNotFound(text=f"no robot {ns!r} here; robots: {', '.join(self.feeds)}")
        return self.feeds[ns]

    async def _state(self, request: web.Request) -> web.Response:
        feed = self._feed(request)
        return web.json_response({item: feed.items[item].get()[1] for item in STATE_ITEMS})

    async def _command(self, request: web.Request) -> web.Response:
        feed = self._feed(request)
        name = request.match_info["command"]
        if name not in COMMANDS:
            raise web.HTTPNotFound(text=f"no command {name!r}; commands: {', '.join(COMMANDS)}")
        if self.ui.read_only:
            raise web.HTTPForbidden(text="this UI is read-only ([ui] read_only = true)")
        try:
            body = await request.json() if request.can_read_body else {}
        except json.JSONDecodeError as exc:
            raise web.HTTPBadRequest(text=f"body is not JSON: {exc}") from None
        if not isinstance(body, dict):
            raise web.HTTPBadRequest(text="body must be a JSON object")
        try:
            key = await asyncio.to_thread(feed.command, name, body)  # a reliable put may block briefly
        except BadCommand as exc:
            raise web.HTTPBadRequest(text=str(exc)) from None
        return web.json_response({"published": key, "command": name, "body": body})

    # -- WebSocket ----------------------------------------------------------------------------
    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0, compress=False)  # JPEG does not deflate
        await ws.prepare(request)
        browser = Browser(ws, self.ui.credit)
        self.browsers.add(browser)
        sender = asyncio.create_task(self._send_loop(browser))
        try:
            await ws.send_json(dict(type="hello", **self._hello()))
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    self._on_browser_message(browser, msg.data)
                elif msg.type == WSMsgType.ERROR:
                    break
        finally:
            sender.cancel()
            self.browsers.discard(browser)
            self._watch(browser, None, ())
        return ws

    def _on_browser_message(self, browser: Browser, text: str) -> None:
        try:
            msg = json.loads(text)
            op = msg["op"]
            streams = msg.get("streams", IMAGE_STREAMS)
            if not isinstance(streams, (list, tuple)):
                raise TypeError(f"streams must be a list, got {streams!r}")
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            self.bad_input.record("browser", f"{exc.__class__.__name__} {exc} in {text[:80]!r}")
            return
        if op == "watch":
            feed = self.feeds.get(msg.get("robot")) if isinstance(msg.get("robot"), str) else None
            self._watch(browser, feed, [s for s in streams if s in IMAGE_STREAMS])
        elif op == "ack" and msg.get("stream") in IMAGE_STREAMS:
            s = msg["stream"]
            browser.credit[s] = min(browser.full_credit, browser.credit[s] + 1)
        elif op == "ping":
            browser.outbox.append({"type": "pong", "t": msg.get("t"), "server_ms": now_ms()})
        browser.wake.set()

    def _watch(self, browser: Browser, feed: RobotFeed | None, streams: Any) -> None:
        """Point ``browser`` at another robot or set of streams (None: nothing, when it leaves)."""
        old_feed, old_streams = browser.feed, set(browser.streams)
        new_streams = set(streams) if feed is not None else set()
        for s in old_streams:
            if old_feed is not None and (feed is not old_feed or s not in new_streams):
                old_feed.unwatch(s)
        for s in new_streams:
            if feed is not old_feed or s not in old_streams:
                feed.watch(s)
        if feed is not old_feed:
            browser.sent.clear()
            browser.credit = {s: browser.full_credit for s in IMAGE_STREAMS}
        browser.feed, browser.streams = feed, new_streams

    async def _send_loop(self, browser: Browser) -> None:
        try:
            await self._send_until_closed(browser)
        except ConnectionError:  # the browser went away mid-send; its handler cleans up
            pass

    async def _send_until_closed(self, browser: Browser) -> None:
        loop = asyncio.get_running_loop()
        while True:
            await browser.wake.wait()
            browser.wake.clear()
            while browser.outbox:
                await browser.ws.send_json(browser.outbox.pop(0))
            feed = browser.feed
            if feed is None:
                continue
            for item in STATE_ITEMS:
                version, value = feed.items[item].get()
                if value is not None and version != browser.sent.get(item):
                    browser.sent[item] = version
                    await browser.ws.send_str(json.dumps({"type": item, "robot": feed.namespace, "data": value}))
            for stream in sorted(browser.streams):
                version, frame = feed.items[stream].get()
                if frame is None or version == browser.sent.get(stream) or browser.credit[stream] <= 0:
                    continue  # nothing new, or waiting for an ack (which wakes this loop)
                if stream == "color":  # at most max_fps on average; a burst of BURST absorbs arrival jitter
                    now = loop.time()
                    browser.tokens = min(BURST, browser.tokens + (now - browser.tokens_at) * self.ui.max_fps)
                    browser.tokens_at = now
                    if browser.tokens < 1.0:
                        loop.call_later((1.0 - browser.tokens) / self.ui.max_fps, browser.wake.set)
                        continue
                    browser.tokens -= 1.0
                browser.sent[stream] = version
                browser.credit[stream] -= 1
                browser.frames_sent += 1
                await browser.ws.send_bytes(frame.pack())
