"""heeler's processes as ROS 2 nodes in rmw_zenoh's graph.

rmw_zenoh_cpp learns the graph from liveliness tokens only (``ros2 node list``, ``ros2 topic
list``, ``ros2 topic info`` and the matching of publishers to subscriptions all read them).
A heeler process in ``[ros] keys = "rmw_zenoh"`` declares, as rmw_zenoh_cpp does, one ``NN``
token per node and one ``MP``/``MS`` token per publisher/subscription, with ids counted per
Zenoh session (rmw_zenoh counts per context, which is one session).
"""

from __future__ import annotations

import itertools
import threading
from typing import Any

import zenoh

from common.ros.names import Entity, EntityKind, Qos, TopicInfo
from common.keys import type_hash


class RosGraph:
    """The ROS identity of one Zenoh session: its domain, its id counter, the name of its nodes."""

    def __init__(self, session: zenoh.Session, *, domain_id: int, node_name: str) -> None:
        self.session = session
        self.domain_id = domain_id
        self.node_name = node_name
        self.zid = str(session.info.zid())
        self._ids = itertools.count()
        self._lock = threading.Lock()

    def next_id(self) -> int:
        with self._lock:
            return next(self._ids)

    def node(self, namespace: str) -> "RosNode":
        """Declare this session's node in ``namespace`` (a robot namespace, no leading slash)."""
        return RosNode(self, "/" + namespace.strip("/"))


class RosNode:
    """One declared node and the endpoints declared in it; closing withdraws every token."""

    def __init__(self, graph: RosGraph, namespace: str) -> None:
        self.graph = graph
        self.id = graph.next_id()
        self.entity = Entity(graph.domain_id, graph.zid, self.id, self.id, EntityKind.NODE, namespace, graph.node_name)
        self._tokens: list[Any] = [graph.session.liveliness().declare_token(self.entity.key())]
        self._lock = threading.Lock()

    def endpoint(self, kind: EntityKind, topic: str, typename: str, qos: Qos) -> tuple[Entity, Any]:
        """Declare a publisher or subscription of the ROS topic ``topic``; returns its entity and token."""
        entity = Entity(self.graph.domain_id, self.graph.zid, self.id, self.graph.next_id(), kind,
                        self.entity.namespace, self.entity.node_name,
                        topic=TopicInfo(topic, typename, type_hash(typename), qos))
        token = self.graph.session.liveliness().declare_token(entity.key())
        with self._lock:
            self._tokens.append(token)
        return entity, token

    def withdraw(self, token: Any) -> None:
        """Undeclare one endpoint's token (its publisher or subscription is gone)."""
        with self._lock:
            if token in self._tokens:
                self._tokens.remove(token)
        _undeclare(token)

    def close(self) -> None:
        with self._lock:
            tokens, self._tokens = self._tokens, []
        for token in reversed(tokens):  # endpoints before their node
            _undeclare(token)


def _undeclare(token: Any) -> None:
    try:
        token.undeclare()
    except zenoh.ZError:
        pass
