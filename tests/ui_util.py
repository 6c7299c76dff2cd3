"""Helpers of the UI tests: a stand-in robot on real Zenoh, the UI in-process, headless Chromium."""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from typing import Any, Iterator

import cv2
import numpy as np
import pytest

from bench import browser
from common import keys
from common import messages as m
from common.codecs import ImageCodec
from common.config import HeelerConfig, load_config
from common.transport import Wire
from tests.conftest import free_port, wait_until
from workstation_side.ui.service import UiService


_UNSET = {"int": 0, "float": float("nan"), "bool": False, "str": ""}


def message(typename: str, **fields: Any) -> Any:
    """A message of ``typename``; scalar fields not given (such as ones a newer .msg appends) are 0, NaN, False, ""."""
    cls = m.msg_class(typename)
    for f in dataclasses.fields(cls):
        if f.name not in fields and f.type in _UNSET:
            fields[f.name] = _UNSET[f.type]
    return cls(**fields)


def config(port: int, *sets: str) -> HeelerConfig:
    return load_config(None, overrides=[f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]',
                                        f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]', *sets])


def numbered_jpeg(frame: int, *, color: tuple[int, int, int] = (40, 120, 200),
                  size: tuple[int, int] = (640, 480)) -> bytes:
    """A JPEG with the frame number written on it and a white square whose place moves with the frame."""
    w, h = size
    img = np.full((h, w, 3), color, np.uint8)
    x = (frame * 7) % (w - 40)
    img[20:60, x:x + 40] = 255
    cv2.putText(img, str(frame), (20, h - 30), cv2.FONT_HERSHEY_SIMPLEX, 2.0, (255, 255, 255), 3)
    return ImageCodec(jpeg_quality=80).encode_color(img)


class StandInRobot:
    """A router session (as the robot's) for one or more namespaces, publishing what a test tells it."""

    def __init__(self, cfg: HeelerConfig, namespaces: tuple[str, ...] = ("robot1",)) -> None:
        first = Wire.open(cfg, "robot", namespace=namespaces[0])
        self.wires = {ns: first if ns == namespaces[0] else first.sharing(ns) for ns in namespaces}
        self.received: dict[str, list[Any]] = {}
        self._lock = threading.Lock()

    def listen(self, topic: keys.Topic, ns: str = "robot1") -> list[Any]:
        """Collect every message of ``topic`` sent to robot ``ns``."""
        got = self.received.setdefault(f"{ns}/{topic.name}", [])

        def on_msg(msg: Any, info: Any) -> None:
            with self._lock:
                got.append(msg)

        self.wires[ns].subscribe(topic, on_msg, latest_only=False)
        return got

    def color(self, frame: int, jpeg: bytes, ns: str = "robot1", stamp_ns: int | None = None) -> None:
        msg = m.compressed_image(stamp_ns or m.now_ns(), "camera", "jpeg", jpeg)
        self.wires[ns].publish(keys.COLOR, msg, frame=frame)

    def close(self) -> None:
        for w in reversed(list(self.wires.values())):
            w.close()


@contextlib.contextmanager
def ui_service(cfg: HeelerConfig, namespaces: tuple[str, ...] = ("robot1",)) -> Iterator[UiService]:
    """The page's server in this process, as ``heeler ui`` runs it (its own client session)."""
    first = Wire.open(cfg, "ui", namespace=namespaces[0])
    wires = {ns: first if ns == namespaces[0] else first.sharing(ns) for ns in namespaces}
    service = UiService(cfg.ui, wires, host="127.0.0.1", port=0).start()
    try:
        yield service
    finally:
        service.stop()
        for w in reversed(list(wires.values())):
            w.close()


def keep_publishing(robot: StandInRobot, until: Any, *, ns: str = "robot1", fps: float = 30.0,
                    timeout_s: float = 10.0, start: int = 1, color: tuple[int, int, int] = (40, 120, 200)) -> int:
    """Publish numbered frames at ``fps`` until ``until()`` holds; returns the next frame number."""
    frame = start
    deadline = time.monotonic() + timeout_s
    while not until() and time.monotonic() < deadline:
        robot.color(frame, numbered_jpeg(frame, color=color), ns=ns)
        frame += 1
        time.sleep(1.0 / fps)
    assert until(), "the page never got what it waited for"
    return frame


def chromium_or_skip() -> None:
    reason = browser.missing()
    if reason:
        pytest.skip(reason)


class SharedChromium:
    """One headless Debian Chromium (bench/browser.py's binary and flags) for a module's tests.

    Starting Playwright's driver and the browser takes seconds; each page still gets a browser context of
    its own (its own cookies, storage and cache, as a fresh profile), so the tests do not see each other."""

    def __init__(self) -> None:
        from playwright.sync_api import sync_playwright

        self._playwright = sync_playwright().start()
        try:
            self._browser = self._playwright.chromium.launch(executable_path=str(browser.CHROMIUM), headless=True,
                                                             args=browser.CHROMIUM_ARGS)
        except BaseException:
            self._playwright.stop()
            raise

    @contextlib.contextmanager
    def page(self, *, width: int = 1280, height: int = 900) -> Iterator[Any]:
        """A page in a context of its own; ``page.errors`` collects the page's uncaught errors."""
        ctx = self._browser.new_context(viewport={"width": width, "height": height})
        try:
            page = ctx.new_page()
            page.errors = []
            page.on("pageerror", lambda e: page.errors.append(str(e)))
            yield page
        finally:
            ctx.close()

    def close(self) -> None:
        try:
            self._browser.close()
        finally:
            self._playwright.stop()


@contextlib.contextmanager
def shared_chromium() -> Iterator[SharedChromium]:
    """A :class:`SharedChromium` (skipped with a reason where there is no browser), closed afterwards."""
    chromium_or_skip()
    chromium = SharedChromium()
    try:
        yield chromium
    finally:
        chromium.close()


def wait_page(page: Any, expr: str, timeout_s: float = 15.0) -> bool:
    """Wait until the JS expression ``expr`` is truthy in ``page``."""
    return wait_until(lambda: bool(page.evaluate(expr)), timeout_s=timeout_s, interval_s=0.05)


def wait_page_value(page: Any, expr: str, timeout_s: float = 15.0) -> Any:
    """The first truthy value of the JS expression ``expr`` in ``page``, or None after ``timeout_s``.

    One evaluation both decides and returns, so a value that holds for one frame is not lost to a second
    evaluation on the next frame (people walk out of view between two calls)."""
    seen: list[Any] = []

    def holds() -> bool:
        value = page.evaluate(expr)
        if value:
            seen.append(value)
        return bool(value)

    wait_until(holds, timeout_s=timeout_s, interval_s=0.05)
    return seen[0] if seen else None


__all__ = ["free_port", "wait_until"]
