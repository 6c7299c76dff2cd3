"""One robot as the page sees it: the newest value of each of its topics, ready to send.

A :class:`RobotFeed` subscribes over Zenoh like any other client. Zenoh's threads put
each message, already turned into what the page needs (JSON-ready dict or
:class:`~workstation_side.ui.framing.ImageFrame`), into a :class:`Latest` slot and call
``on_change``; the server's per-browser senders take from the slots at their own pace,
so a slow browser skips values and never makes a backlog. The camera streams are
subscribed only while some browser watches them.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from typing import Any, Callable

from common import keys
from common.codecs import ImageCodec
from common.config.ui import UiSection
from common.depth_colors import depth_colormap
from common.keys import Topic
from common.transport import SampleInfo, Subscription, Wire
from workstation_side.stream_stats import StreamStats
from workstation_side.ui import views
from workstation_side.ui.commands import COMMANDS
from workstation_side.ui.framing import ImageFrame

log = logging.getLogger(__name__)

STATE_ITEMS = ("alive", "status", "target", "detections", "scan", "odom", "stats")
IMAGE_STREAMS = ("color", "depth")


class Latest:
    """The newest value of one item and a version that counts its updates (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._version = 0
        self._value: Any = None

    def put(self, value: Any) -> None:
        with self._lock:
            self._version += 1
            self._value = value

    def get(self) -> tuple[int, Any]:
        with self._lock:
            return self._version, self._value


class RobotFeed:
    """The latest state, images and statistics of one robot namespace, and its command publishers."""

    def __init__(self, wire: Wire, ui: UiSection, *, on_change: Callable[[], None] = lambda: None) -> None:
        self.wire = wire
        self.namespace = wire.namespace
        self.ui = ui
        self.on_change = on_change
        self.items: dict[str, Latest] = {name: Latest() for name in (*STATE_ITEMS, *IMAGE_STREAMS)}
        self.stats = StreamStats(window_s=max(2.0, ui.stats_period_s))
        self._lock = threading.Lock()
        self._statuses: dict[str, dict[str, Any]] = {}
        self._alive: dict[str, dict[str, bool]] = {"robot": {}, "workstation": {}}
        self._watchers: collections.Counter[str] = collections.Counter()
        self._image_subs: dict[str, Subscription] = {}
        self._next_depth_s = 0.0
        self.depth_views = 0

    # -- life cycle ---------------------------------------------------------------------------
    def start(self) -> "RobotFeed":
        w = self.wire
        w.subscribe(keys.TARGET, self._state(keys.TARGET, "target", views.target_view))
        w.subscribe(keys.DETECTIONS, self._state(keys.DETECTIONS, "detections", views.detections_view))
        w.subscribe(keys.SCAN, self._state(keys.SCAN, "scan", views.scan_view))
        w.subscribe(keys.ODOM, self._state(keys.ODOM, "odom", views.odom_view))
        w.subscribe(keys.STATUS, self._on_status)
        for role in self._alive:
            w.watch_alive(role, lambda key, alive, role=role: self._on_alive(role, key, alive))
        for name in COMMANDS:  # declared now, so the robot knows the route before the first click
            self.wire.publisher(self._command_topic(name))
        self.wire.announce("ui")
        self.items["alive"].put(self._alive_view())
        return self

    @staticmethod
    def _command_topic(name: str) -> Topic:
        return {"select": keys.SELECT, "estop": keys.ESTOP, "resume": keys.RESUME}[name]

    def watch(self, stream: str) -> None:
        """A browser wants ``stream`` ("color" or "depth"): subscribe on the first one."""
        with self._lock:
            self._watchers[stream] += 1
            if self._watchers[stream] == 1 and not (stream == "depth" and self.ui.depth_fps == 0):
                topic, handler = (keys.COLOR, self._on_color) if stream == "color" else (keys.DEPTH, self._on_depth)
                self._image_subs[stream] = self.wire.subscribe(topic, handler)

    def unwatch(self, stream: str) -> None:
        """A browser stopped watching ``stream``: unsubscribe after the last one."""
        with self._lock:
            self._watchers[stream] -= 1
            sub = self._image_subs.pop(stream, None) if self._watchers[stream] <= 0 else None
        if sub is not None:
            self.wire.unsubscribe(sub)

    def watching(self, stream: str) -> int:
        with self._lock:
            return self._watchers[stream]

    # -- commands -----------------------------------------------------------------------------
    def command(self, name: str, body: dict[str, Any]) -> str:
        """Publish the command ``name`` ("select", "estop", "resume"); returns the key it went to.

        Raises KeyError for an unknown command, :class:`~workstation_side.ui.commands.BadCommand` for a bad body.
        """
        topic, msg = COMMANDS[name](body)
        self.wire.publish(topic, msg)
        log.info("%s: %s %s", self.namespace, name, body)
        return self.wire.key(topic)

    # -- incoming -----------------------------------------------------------------------------
    def _changed(self, item: str, value: Any) -> None:
        self.items[item].put(value)
        self.on_change()

    def _state(self, topic: Topic, item: str,
               view: Callable[[Any], dict[str, Any]]) -> Callable[[Any, SampleInfo], None]:
        def on_message(msg: Any, info: SampleInfo) -> None:
            self.stats.observe(topic, msg, info)
            self._changed(item, view(msg))

        return on_message

    def _on_status(self, msg: Any, info: SampleInfo) -> None:
        # Every process of the robot publishes its own array on `status`: keep the newest of each name.
        with self._lock:
            self._statuses.update(views.status_view(msg, views.ns_to_ms(info.receive_ns)))
            merged = dict(self._statuses)
        self._changed("status", merged)

    def _on_alive(self, role: str, key: str, alive: bool) -> None:
        with self._lock:
            self._alive[role][key] = alive
            view = self._alive_view()
        self._changed("alive", view)

    def _alive_view(self) -> dict[str, bool]:
        return {role: any(tokens.values()) for role, tokens in self._alive.items()}

    def _on_color(self, msg: Any, info: SampleInfo) -> None:
        self.stats.observe(keys.COLOR, msg, info)
        if self.ui.jpeg_passthrough:
            ImageCodec.check_color_message(msg)  # framing only: the browser decodes
            jpeg, scale = msg.data.tobytes(), 1.0
        else:
            scale = self.ui.reencode_scale
            jpeg = views.encode_jpeg(ImageCodec.color_from_message(msg), quality=self.ui.reencode_quality, scale=scale)
        self._image("color", msg, info, scale, jpeg)

    def _on_depth(self, msg: Any, info: SampleInfo) -> None:
        self.stats.observe(keys.DEPTH, msg, info)
        now = time.monotonic()
        if now < self._next_depth_s:
            return
        # Keep the schedule (an exact average rate from a faster stream) unless we fell behind it.
        period = 1.0 / self.ui.depth_fps
        on_time = now < self._next_depth_s + period
        self._next_depth_s = (self._next_depth_s if on_time else now) + period
        bgr = depth_colormap(ImageCodec.depth_from_message(msg), max_m=self.ui.depth_max_m)
        self.depth_views += 1
        self._image("depth", msg, info, 1.0, views.encode_jpeg(bgr, quality=self.ui.reencode_quality))

    def _image(self, stream: str, msg: Any, info: SampleInfo, scale: float, jpeg: bytes) -> None:
        self._changed(stream, ImageFrame(stream, info.frame or 0, views.stamp_ms(msg.header),
                                         views.ns_to_ms(info.receive_ns), scale, jpeg))

    def refresh_stats(self) -> None:
        """Publish the receive statistics of every stream (called every ``stats_period_s``)."""
        prefix = self.namespace + "/"
        streams = [{"topic": r.key[len(prefix):] if r.key.startswith(prefix) else r.key, "fps": round(r.fps, 2),
                    "kbytes_per_s": round(r.bytes_per_s / 1e3, 1), "latency_p50_ms": views.finite(r.latency_p50_ms, 1),
                    "latency_p99_ms": views.finite(r.latency_p99_ms, 1), "skipped": r.skipped,
                    "received": r.received} for r in self.stats.reports()]
        self._changed("stats", {"streams": streams, "bad_input": dict(self.wire.bad_input.counts)})
