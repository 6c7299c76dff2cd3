"""Zenoh sessions and heeler's typed publishers and subscribers.

:func:`open_session` builds a session from the ``[zenoh]`` section for one role (the robot
listens; the workstation and the tools connect). :class:`Wire` binds a session to a robot
namespace and speaks :data:`common.keys.TOPICS`:

* images (``Delivery.IMAGE``) are published best-effort, dropped under congestion, and
  subscribed latest-only: a ring of one sample drained by a worker thread, so a slow
  consumer skips frames and never builds a backlog;
* control messages (``cmd_vel``, ``estop``, ``target``, ``target/select``) are reliable,
  congestion control BLOCK, real-time priority, express (no batching delay);
* every payload is CDR; a payload that does not decode is counted and logged
  (rate-limited) by :class:`BadInput`, dropped, and nothing else is affected;
* latched topics (``Topic.latched``: camera_info, tf_static) keep their last message for late
  joiners: a queryable answers it (bridge keys, as zenoh-bridge-ros2dds serves transient local), or
  the publisher's cache does (rmw_zenoh keys: an AdvancedPublisher, as rmw_zenoh_cpp declares it).

Keys follow ``[ros] keys`` (:mod:`common.keys`). With ``rmw_zenoh`` every message carries
rmw_zenoh's attachment (sequence number, source timestamp, source GID) and the process is a
node of the ROS graph with a liveliness token per publisher and subscription
(:mod:`common.ros.graph`), so ROS 2 tools on rmw_zenoh_cpp list and echo heeler's topics.
"""

from __future__ import annotations

import ipaddress
import json
import logging
import os
import re
import struct
import threading
import time
import uuid
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import zenoh
import zenoh.ext

from common import messages as m
from common.acl import access_control_json
from common.config import HeelerConfig
from common.config.access import AccessControlSection
from common.config.transport import EndpointsSection, TlsSection, ZenohSection
from common.errors import ConfigError, ConnectTimeout, DecodeError, WireError
from common.finite import message_problem
from common.keys import BridgeKeys, Delivery, KeyStyle, RmwZenohKeys, Topic, alive_key, topic_key
from common.ros.attachment import Attachment
from common.ros.graph import RosGraph, RosNode
from common.ros.names import EntityKind, Qos as RosQos

log = logging.getLogger(__name__)

# Attachment of camera frames with bridge keys: frame counter and publisher wall-clock time (ns).
_FRAME_ATTACHMENT = struct.Struct("<Qq")
_LATCH_HEARTBEAT_S = 0.5  # rmw_zenoh's sample-miss heartbeat of a reliable transient-local publisher


def read_attachment(data: bytes) -> tuple[int | None, int | None]:
    """Frame counter (or rmw_zenoh sequence number) and send time of an attachment; (None, None) for others."""
    if len(data) == _FRAME_ATTACHMENT.size:
        frame, sent = _FRAME_ATTACHMENT.unpack(data)
        return frame, sent
    try:
        rmw = Attachment.decode(data)
    except WireError:
        return None, None
    return rmw.sequence_number, rmw.source_timestamp


def ros_qos(topic: Topic) -> RosQos:
    """The QoS heeler advertises for ``topic`` in the ROS graph (it mirrors the Zenoh delivery)."""
    best_effort = topic.delivery is Delivery.IMAGE
    return RosQos(reliable=not best_effort, transient_local=topic.latched,
                  depth=1 if best_effort or topic.latched else 10)


def _insert_tls(conf: zenoh.Config, tls: TlsSection) -> None:
    """Certificates for tls/ links: the same identity when listening and when connecting."""
    link = "transport/link/tls/"
    if tls.root_ca is not None:
        conf.insert_json5(link + "root_ca_certificate", json.dumps(str(tls.root_ca)))
    if tls.certificate is not None and tls.private_key is not None:
        for side in ("listen", "connect"):
            conf.insert_json5(f"{link}{side}_certificate", json.dumps(str(tls.certificate)))
            conf.insert_json5(f"{link}{side}_private_key", json.dumps(str(tls.private_key)))
    conf.insert_json5(link + "enable_mtls", json.dumps(tls.mutual))
    conf.insert_json5(link + "verify_name_on_connect", json.dumps(tls.verify_name))


def zenoh_config(zc: ZenohSection, endpoints: EndpointsSection, *,
                 access: AccessControlSection | None = None) -> zenoh.Config:
    """A zenoh.Config with explicit endpoints, scouting, lease, shared memory, TLS and access control.

    Access control (``access``, when enabled) is applied by a session that listens: the one
    that accepts connections and sees each peer's certificate.
    """
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(endpoints.mode))
    conf.insert_json5("listen/endpoints", json.dumps(list(endpoints.listen)))
    conf.insert_json5("connect/endpoints", json.dumps(list(endpoints.connect)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(zc.multicast_scouting))
    lease_ms = int(zc.lease_s * 1000)
    conf.insert_json5("transport/link/tx/lease", str(lease_ms))
    conf.insert_json5("transport/link/tx/keep_alive", "4")  # keep-alives per lease
    conf.insert_json5("transport/shared_memory/enabled", json.dumps(zc.shared_memory))
    # Reconnect fast after a link loss. A client has no session without its router, so it waits
    # for it at open (the robot may start after the workstation); peers and routers retry in the background.
    conf.insert_json5("connect/retry", json.dumps({"period_init_ms": 100, "period_max_ms": 1000,
                                                   "period_increase_factor": 2}))
    if endpoints.mode == "client" and endpoints.connect:
        conf.insert_json5("connect/timeout_ms", "-1")
    if zc.tls.root_ca is not None or zc.tls.certificate is not None:
        _insert_tls(conf, zc.tls)
    if access is not None and access.enabled and endpoints.listen:
        plain = [e for e in endpoints.listen if not e.startswith(("tls/", "quic/"))]
        if plain or not zc.tls.mutual:
            # Grants name certificate identities: a peer on a plain link has none and would be denied everything.
            raise ConfigError("config", "access_control.enabled",
                              f"needs mutual TLS on every listening endpoint ([zenoh.tls] mutual = true; "
                              f"not tls/: {plain or 'none'})")
        conf.insert_json5("access_control", json.dumps(access_control_json(access)))
    return conf


def endpoints_of(cfg: HeelerConfig, role: str) -> EndpointsSection:
    """The endpoints of ``role``: "robot" and "router" have their own, everything else the workstation's."""
    return {"robot": cfg.zenoh.robot, "router": cfg.zenoh.router}.get(role, cfg.zenoh.workstation)


@dataclass(frozen=True)
class ConnectWait:
    """How a connecting process waits for what it connects to (the robot, or a router).

    ``timeout_s``: give up after this long (``--connect-timeout``); ``deadline_s``: a ``time.monotonic()``
    by which the command's ``--duration`` is over. Either raises :class:`ConnectTimeout` (exit 3); with
    neither it waits until the other end answers or Ctrl-C. Every ``report_every_s`` it says what it waits for.
    """

    timeout_s: float | None = None
    deadline_s: float | None = None
    report_every_s: float = 5.0


_CONNECT_WAIT: ContextVar[ConnectWait] = ContextVar("connect_wait", default=ConnectWait())


@contextmanager
def connect_wait(wait: ConnectWait) -> Iterator[None]:
    """Sessions opened inside this block wait as ``wait`` says (a command sets it from its options)."""
    token = _CONNECT_WAIT.set(wait)
    try:
        yield
    finally:
        _CONNECT_WAIT.reset(token)


_RUST_SOURCE = re.compile(r"\s+at\s+\S+\.rs:\d+\.?")


def zenoh_error(exc: BaseException) -> str:
    """The message of a Zenoh error on one line, without the library's Rust source paths."""
    return " ".join(_RUST_SOURCE.sub("", str(exc)).split())


_SECURE_SCHEMES = ("tls", "quic")  # encrypted and authenticated by certificate
_LOCAL_SCHEMES = ("unixsock-stream", "unixpipe")  # never leave the host


def insecure_listen(endpoints: EndpointsSection) -> list[str]:
    """The listen endpoints other hosts can reach without TLS: a scheme other than tls/quic on an address
    that is not loopback (0.0.0.0, a LAN address, a host name other than localhost)."""
    out = []
    for endpoint in endpoints.listen:
        scheme, _, rest = endpoint.partition("/")
        if scheme in _SECURE_SCHEMES or scheme in _LOCAL_SCHEMES:
            continue
        host = rest.split("#", 1)[0].split("?", 1)[0].rsplit(":", 1)[0].strip("[]")
        try:
            loopback = ipaddress.ip_address(host).is_loopback
        except ValueError:
            loopback = host == "localhost"
        if not loopback:
            out.append(endpoint)
    return out


def _check_listen(cfg: HeelerConfig, role: str, endpoints: EndpointsSection) -> list[str]:
    """Refuse to listen without TLS where other hosts can reach us, unless ``zenoh.allow_insecure``; returns
    the insecure endpoints that were allowed."""
    insecure = insecure_listen(endpoints)
    if insecure and not cfg.zenoh.allow_insecure:
        section = {"robot": "robot", "router": "router"}.get(role, "workstation")
        raise ConfigError("config", f"zenoh.{section}.listen",
                          f"= {list(endpoints.listen)}: {', '.join(insecure)} is reachable from the network "
                          "without TLS, so any host could drive the robot; listen on tls/ (make certificates with "
                          "`heeler certs`, give them in [zenoh.tls]; README \"Two machines, with TLS\"), or on "
                          "127.0.0.1, or set zenoh.allow_insecure = true")
    if insecure:
        log.warning("%s listens without TLS on %s (zenoh.allow_insecure = true): any host on the network can "
                    "drive the robot", role, ", ".join(insecure))
    return insecure


def open_session(cfg: HeelerConfig, role: str) -> zenoh.Session:
    """Open the Zenoh session of ``role`` ("robot" and "router" listen; the others use the workstation endpoints).

    A client waits for the endpoint it connects to as :func:`connect_wait` says, saying so every 5 s; Ctrl-C
    stops the wait at once. With ``RUST_LOG`` set (e.g.
    ``RUST_LOG=zenoh::net::routing::interceptor::access_control=trace``), Zenoh's own log goes to stdout, as
    zenohd's would.
    """
    zenoh.try_init_log_from_env()
    endpoints = endpoints_of(cfg, role)
    _check_listen(cfg, role, endpoints)
    conf = zenoh_config(cfg.zenoh, endpoints, access=cfg.access_control)
    where = f"listen {list(endpoints.listen)}, connect {list(endpoints.connect)}"
    if endpoints.mode == "client" and endpoints.connect:
        return _open_waiting(conf, role, endpoints, _CONNECT_WAIT.get(), where)
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        raise WireError(f"cannot open the Zenoh session for {role} ({where}): {zenoh_error(exc)}") from None


def _open_waiting(conf: zenoh.Config, role: str, endpoints: EndpointsSection, wait: ConnectWait,
                  where: str) -> zenoh.Session:
    """``zenoh.open`` of a client, which blocks until its router answers, on a thread of its own: this
    thread stays free to report, to give up, and to take Ctrl-C (a signal cannot interrupt the library)."""
    other = "the router" if role == "robot" else "the robot"
    at = ", ".join(endpoints.connect)
    log.info("%s: connecting to %s at %s (Ctrl-C stops)", role, other, at)
    opened: dict[str, Any] = {}
    done = threading.Event()

    def attempt() -> None:
        try:
            opened["session"] = zenoh.open(conf)
        except Exception as exc:  # handed to the waiting thread
            opened["error"] = exc
        finally:
            done.set()

    threading.Thread(target=attempt, name="zenoh-open", daemon=True).start()
    start = time.monotonic()
    report_at = start + wait.report_every_s
    while not done.wait(0.05):
        now = time.monotonic()
        if wait.timeout_s is not None and now - start >= wait.timeout_s:
            raise ConnectTimeout(f"{other} at {at} did not answer within --connect-timeout {wait.timeout_s:g} s")
        if wait.deadline_s is not None and now >= wait.deadline_s:
            raise ConnectTimeout(f"{other} at {at} did not answer within --duration (waited {now - start:.0f} s)")
        if now >= report_at:
            log.warning("still waiting for %s at %s (%.0f s)", other, at, now - start)
            report_at += wait.report_every_s
    if "error" in opened:
        exc = opened["error"]
        raise WireError(f"cannot open the Zenoh session for {role} ({where}): {zenoh_error(exc)}") from None
    return opened["session"]


_QOS: dict[Delivery, dict[str, Any]] = {  # Delivery.LOCAL never reaches the wire
    Delivery.IMAGE: dict(congestion_control=zenoh.CongestionControl.DROP, priority=zenoh.Priority.DATA,
                         reliability=zenoh.Reliability.BEST_EFFORT),
    Delivery.CONTROL: dict(congestion_control=zenoh.CongestionControl.BLOCK, priority=zenoh.Priority.REAL_TIME,
                           express=True, reliability=zenoh.Reliability.RELIABLE),
    Delivery.STATE: dict(congestion_control=zenoh.CongestionControl.DROP, priority=zenoh.Priority.INTERACTIVE_HIGH,
                         reliability=zenoh.Reliability.RELIABLE),
    Delivery.BULK: dict(congestion_control=zenoh.CongestionControl.DROP, priority=zenoh.Priority.BACKGROUND,
                        reliability=zenoh.Reliability.RELIABLE),
}


def qos_of(delivery: Delivery) -> dict[str, Any]:
    """Keyword arguments for ``declare_publisher`` of a delivery class."""
    return dict(_QOS[delivery])


@dataclass(frozen=True)
class SampleInfo:
    """What came with a message besides its payload."""

    key: str
    receive_ns: int
    size: int
    frame: int | None = None
    sent_ns: int | None = None


class BadInput:
    """Counts bad payloads per source and logs them at most once per period per source."""

    def __init__(self, *, log_period_s: float = 5.0, logger: logging.Logger = log) -> None:
        self._period = log_period_s
        self._log = logger
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self._unlogged: dict[str, int] = {}
        self._last_log: dict[str, float] = {}

    def record(self, source: str, reason: str) -> None:
        """Count one bad input from ``source`` (a key, a port, a file) and maybe log it."""
        now = time.monotonic()
        with self._lock:
            self.counts[source] = self.counts.get(source, 0) + 1
            self._unlogged[source] = self._unlogged.get(source, 0) + 1
            if now - self._last_log.get(source, -1e9) < self._period:
                return
            n = self._unlogged.pop(source)
            self._last_log[source] = now
            total = self.counts[source]
        self._log.warning("dropped %d bad input(s) from %s (total %d); latest: %s", n, source, total, reason)

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self.counts.values())

    @property
    def log_period_s(self) -> float:
        return self._period


def decode_checked(payload: bytes, typename: str) -> Any:
    """Decode CDR ``payload`` as ``typename`` and refuse a message whose numbers are not numbers
    (:mod:`common.finite`); DecodeError either way, so the caller counts it as bad input."""
    msg = m.decode(payload, typename)
    problem = message_problem(msg, typename)
    if problem is not None:
        raise DecodeError(f"{typename}: {problem}")
    return msg


class TopicPublisher:
    """Publishes messages of one topic, CDR-encoded, with the topic's QoS.

    With ``node`` (rmw_zenoh keys) it is also a publisher of that ROS node: a graph token, and
    rmw_zenoh's attachment on every message. A latched topic keeps its last message for late joiners.
    """

    def __init__(self, session: zenoh.Session, key_expr: str, topic: Topic, *, node: RosNode | None = None,
                 ros_name: str | None = None) -> None:
        self.topic = topic
        self.key = key_expr
        self._node = node
        self._token: Any = None
        self._queryable: Any = None
        self._last: bytes | None = None
        self._sequence = 0
        qos = qos_of(topic.delivery)
        if node is not None:
            if topic.latched:  # as rmw_zenoh_cpp: a cache late subscribers query, found by liveliness
                self._pub = zenoh.ext.declare_advanced_publisher(
                    session, key_expr, **qos, cache=zenoh.ext.CacheConfig(1), publisher_detection=True,
                    sample_miss_detection=zenoh.ext.MissDetectionConfig(sporadic_heartbeat=_LATCH_HEARTBEAT_S))
            else:
                self._pub = session.declare_publisher(key_expr, **qos)
            entity, self._token = node.endpoint(EntityKind.PUBLISHER, ros_name or "/" + key_expr, topic.type,
                                                ros_qos(topic))
            self._gid = entity.gid()
        else:
            self._pub = session.declare_publisher(key_expr, **qos)
            if topic.latched:
                self._queryable = session.declare_queryable(key_expr, self._answer)
        self.bytes_sent = 0
        self.messages_sent = 0

    def _answer(self, query: zenoh.Query) -> None:
        last = self._last
        if last is not None:
            query.reply(self.key, last)

    def publish(self, msg: Any, *, frame: int | None = None) -> int:
        """Encode and send ``msg``; returns the payload size. ``frame`` tags camera frames."""
        return self.put_bytes(m.encode(msg), frame=frame)

    def put_bytes(self, payload: bytes, *, frame: int | None = None) -> int:
        """Send already-encoded CDR bytes (replay, relays)."""
        if self._node is not None:  # rmw_zenoh: a frame counter is the sequence number of its stream
            self._sequence = frame if frame is not None else self._sequence + 1
            attachment: bytes | None = Attachment(self._sequence, time.time_ns(), self._gid).encode()
        else:
            attachment = _FRAME_ATTACHMENT.pack(frame, time.time_ns()) if frame is not None else None
        if self.topic.latched:
            self._last = bytes(payload)
        self._pub.put(payload, attachment=attachment)
        self.bytes_sent += len(payload)
        self.messages_sent += 1
        return len(payload)

    @property
    def has_subscribers(self) -> bool:
        """Whether any subscriber currently matches (skip costly work otherwise)."""
        try:
            return bool(self._pub.matching_status.matching)
        except (zenoh.ZError, AttributeError):  # an AdvancedPublisher does not tell
            return True

    def close(self) -> None:
        if self._queryable is not None:
            self._queryable.undeclare()
        if self._token is not None and self._node is not None:
            self._node.withdraw(self._token)
        self._pub.undeclare()


class Subscription:
    """A subscriber that decodes, counts bad input and hands messages to a callback."""

    def __init__(self, session: zenoh.Session, key_expr: str, topic: Topic | None,
                 callback: Callable[[Any, SampleInfo], None], bad_input: BadInput, *,
                 latest_only: bool, raw: bool = False, history: bool = False,
                 on_close: Callable[[], None] | None = None) -> None:
        """``history``: also take what latched publishers of rmw_zenoh keep (their caches)."""
        self.key = key_expr
        self._on_close = on_close
        self._topic = topic
        self._callback = callback
        self._bad = bad_input
        self._raw = raw
        self._closed = threading.Event()
        self.received = 0
        self.bytes_received = 0
        self._thread: threading.Thread | None = None
        self._latest: tuple[Any, SampleInfo] | None = None
        self._wake = threading.Condition()
        self._latest_only = latest_only
        self.overwritten = 0
        # Payloads are decoded on Zenoh's thread, so every bad one is counted even when a newer
        # sample would have replaced it; a latest-only subscriber then keeps a slot of one decoded
        # message, drained by a worker thread: a slow consumer skips frames instead of queueing them.
        if history:
            self._sub = zenoh.ext.declare_advanced_subscriber(
                session, key_expr, self._on_sample, history=zenoh.ext.HistoryConfig(detect_late_publishers=True))
        else:
            self._sub = session.declare_subscriber(key_expr, self._on_sample)
        if latest_only:
            self._thread = threading.Thread(target=self._drain, name=f"sub:{key_expr}", daemon=True)
            self._thread.start()

    def _drain(self) -> None:
        while True:
            with self._wake:
                while self._latest is None and not self._closed.is_set():
                    self._wake.wait()
                if self._closed.is_set():
                    return
                (msg, info), self._latest = self._latest, None
            self._deliver(msg, info)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        now = time.time_ns()
        key_expr = str(sample.key_expr)
        try:
            payload = sample.payload.to_bytes()
            frame = sent = None
            if sample.attachment is not None:
                frame, sent = read_attachment(sample.attachment.to_bytes())
            info = SampleInfo(key_expr, now, len(payload), frame, sent)
            self.received += 1
            self.bytes_received += len(payload)
            if self._raw:
                msg: Any = payload
            else:
                assert self._topic is not None
                msg = decode_checked(payload, self._topic.type)
        except WireError as exc:
            self._bad.record(key_expr, str(exc))
            return
        if not self._latest_only:
            self._deliver(msg, info)
            return
        with self._wake:
            if self._latest is not None:
                self.overwritten += 1
            self._latest = (msg, info)
            self._wake.notify()

    def _deliver(self, msg: Any, info: SampleInfo) -> None:
        try:
            self._callback(msg, info)
        except WireError as exc:  # the consumer refused the content (e.g. a corrupt image)
            self._bad.record(info.key, str(exc))
        except Exception:  # a bug in a consumer must not kill the subscriber thread
            log.exception("handler of %s failed", info.key)

    def close(self) -> None:
        if self._on_close is not None:
            self._on_close()
            self._on_close = None
        try:
            self._sub.undeclare()
        except zenoh.ZError:
            pass
        with self._wake:
            self._closed.set()
            self._wake.notify_all()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)


class Wire:
    """A Zenoh session bound to one robot namespace, speaking heeler's topics."""

    def __init__(self, session: zenoh.Session, namespace: str, *, bad_input: BadInput | None = None,
                 owns_session: bool = True, graph: RosGraph | None = None, insecure: tuple[str, ...] = (),
                 role: str = "") -> None:
        """``graph``: this session's identity in rmw_zenoh's ROS graph, for rmw_zenoh keys (None: bridge keys).
        ``insecure``: endpoints this session listens on without TLS (allowed by zenoh.allow_insecure)."""
        self.session = session
        self.namespace = namespace
        self.bad_input = bad_input or BadInput()
        self.insecure = insecure
        self.role = role
        self._owns_session = owns_session
        self._graph = graph
        self.keys: KeyStyle = RmwZenohKeys(graph.domain_id) if graph is not None else BridgeKeys()
        self._node = graph.node(namespace) if graph is not None else None
        self._publishers: dict[str, TopicPublisher] = {}
        self._subscriptions: list[Subscription] = []
        self._others: list[Any] = []

    @classmethod
    def open(cls, cfg: HeelerConfig, role: str, *, namespace: str | None = None) -> "Wire":
        if cfg.ros.keys == "rmw_zenoh" and cfg.access_control.enabled:
            raise ConfigError("config", "ros.keys", '= "rmw_zenoh" is not covered by [access_control] grants (they name '
                                                    '"<namespace>/**" keys); use "bridge" with access control')
        session = open_session(cfg, role)
        graph = None
        if cfg.ros.keys == "rmw_zenoh":
            graph = RosGraph(session, domain_id=cfg.ros.domain_id,
                             node_name=cfg.ros.node_prefix + re.sub(r"[^A-Za-z0-9_]", "_", role))
        return cls(session, namespace or cfg.robot.namespace,
                   bad_input=BadInput(log_period_s=cfg.status.bad_input_log_period_s), graph=graph,
                   insecure=tuple(insecure_listen(endpoints_of(cfg, role))), role=role)

    def sharing(self, namespace: str) -> "Wire":
        """A Wire for another robot on this Wire's session (closing it leaves the session open)."""
        return Wire(self.session, namespace, bad_input=BadInput(log_period_s=self.bad_input.log_period_s),
                    owns_session=False, graph=self._graph, insecure=self.insecure, role=self.role)

    @property
    def rmw_zenoh(self) -> bool:
        """Whether keys, attachments and graph tokens are rmw_zenoh_cpp's."""
        return self._graph is not None

    def insecure_status(self) -> Any | None:
        """A WARN DiagnosticStatus while this session listens without TLS where other hosts reach it, else None."""
        if not self.insecure:
            return None
        return m.diagnostic_status(
            f"{self.role or 'process'}/security", 1,
            f"listening without TLS on {', '.join(self.insecure)} (zenoh.allow_insecure = true): any host on the "
            "network can drive the robot", {"insecure_listen": ", ".join(self.insecure)})

    def key(self, topic: Topic) -> str:
        return topic_key(self.keys, self.namespace, topic)

    def pattern(self, relative: str = "**") -> str:
        """The key expression of every topic of this robot whose relative name matches ``relative``."""
        return self.keys.pattern(self.namespace, relative)

    def publisher(self, topic: Topic) -> TopicPublisher:
        """The (shared) publisher of ``topic`` in this namespace."""
        return self.publisher_as(topic.ros_name(self.namespace), topic)

    def publisher_as(self, ros_name: str, topic: Topic) -> TopicPublisher:
        """The (shared) publisher of the ROS topic ``ros_name`` with ``topic``'s type and delivery (replay)."""
        k = self.keys.ros_key(ros_name, topic.type)
        if k not in self._publishers:
            self._publishers[k] = TopicPublisher(self.session, k, topic, node=self._node, ros_name=ros_name)
        return self._publishers[k]

    def publish(self, topic: Topic, msg: Any, *, frame: int | None = None) -> int:
        return self.publisher(topic).publish(msg, frame=frame)

    def subscribe(self, topic: Topic, callback: Callable[[Any, SampleInfo], None], *,
                  latest_only: bool | None = None) -> Subscription:
        """Decode ``topic`` and call ``callback(msg, info)``; images are latest-only by default."""
        if latest_only is None:
            latest_only = topic.delivery is Delivery.IMAGE
        on_close = None
        if self._node is not None:  # a subscription of this node in the ROS graph
            node = self._node
            _entity, token = node.endpoint(EntityKind.SUBSCRIPTION, topic.ros_name(self.namespace), topic.type,
                                           ros_qos(topic))
            on_close = lambda: node.withdraw(token)  # noqa: E731
        sub = Subscription(self.session, self.key(topic), topic, callback, self.bad_input, latest_only=latest_only,
                           on_close=on_close)
        self._subscriptions.append(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        """End one subscription of this Wire early (a UI that stops watching a robot's images)."""
        sub.close()
        if sub in self._subscriptions:
            self._subscriptions.remove(sub)

    def subscribe_raw(self, key_expr: str, callback: Callable[[bytes, SampleInfo], None]) -> Subscription:
        """Every sample under ``key_expr`` as bytes, in order (recorders); with rmw_zenoh keys also what the
        latched publishers keep (with bridge keys a recorder asks their queryables, :meth:`fetch_raw`)."""
        sub = Subscription(self.session, key_expr, None, callback, self.bad_input, latest_only=False, raw=True,
                           history=self.rmw_zenoh)
        self._subscriptions.append(sub)
        return sub

    def bytes_received(self) -> dict[str, int]:
        """Payload bytes received so far, per subscribed key expression (what crossed the network to us)."""
        out: dict[str, int] = {}
        for sub in self._subscriptions:
            out[sub.key] = out.get(sub.key, 0) + sub.bytes_received
        return out

    def latch(self, topic: Topic, provide: Callable[[], Any]) -> None:
        """Answer queries on ``topic`` with ``provide()`` (a latched value such as camera_info)."""
        k = self.key(topic)

        def on_query(query: zenoh.Query) -> None:
            msg = provide()
            if msg is not None:
                query.reply(k, m.encode(msg))

        self._others.append(self.session.declare_queryable(k, on_query))

    def fetch(self, topic: Topic, *, timeout_s: float = 2.0) -> Any | None:
        """The latched value of ``topic``, or None when nobody answers in time."""
        payload = self.fetch_raw(topic, timeout_s=timeout_s)
        if payload is None:
            return None
        try:
            return decode_checked(payload, topic.type)
        except WireError as exc:
            self.bad_input.record(self.key(topic), str(exc))
            return None

    def fetch_raw(self, topic: Topic, *, timeout_s: float = 2.0) -> bytes | None:
        """The CDR bytes of the latched value of ``topic`` (a queryable's answer, or a publisher cache's)."""
        k = self.key(topic)
        if not self.rmw_zenoh:
            for reply in self.session.get(k, timeout=timeout_s):
                if reply.ok is not None:
                    return reply.ok.payload.to_bytes()
            return None
        got: list[bytes] = []
        done = threading.Event()

        def on_sample(sample: zenoh.Sample) -> None:
            got.append(sample.payload.to_bytes())
            done.set()

        sub = zenoh.ext.declare_advanced_subscriber(self.session, k, on_sample,
                                                    history=zenoh.ext.HistoryConfig(detect_late_publishers=True))
        try:
            done.wait(timeout_s)
        finally:
            sub.undeclare()
        return got[0] if got else None

    def announce(self, role: str) -> str:
        """Declare this process's liveliness token; returns its key."""
        k = alive_key(self.namespace, role, f"{os.getpid()}-{uuid.uuid4().hex[:6]}")
        self._others.append(self.session.liveliness().declare_token(k))
        return k

    def watch_alive(self, role: str, on_change: Callable[[str, bool], None]) -> None:
        """Call ``on_change(key, alive)`` as processes of ``role`` appear and disappear."""

        def on_sample(sample: zenoh.Sample) -> None:
            on_change(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        k = alive_key(self.namespace, role, "**")
        self._others.append(self.session.liveliness().declare_subscriber(k, on_sample, history=True))

    def close(self) -> None:
        for sub in self._subscriptions:
            sub.close()
        for other in self._others:
            try:
                other.undeclare()
            except zenoh.ZError:
                pass
        for pub in self._publishers.values():
            try:
                pub.close()
            except (zenoh.ZError, RuntimeError):  # RuntimeError: a callback is still putting; session.close() ends it
                pass
        if self._node is not None:
            self._node.close()
        if self._owns_session:
            self.session.close()
