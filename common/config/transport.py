"""Configuration of the robot's identity and of the Zenoh session."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from common.config.loader import setting

NAMESPACE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")


@dataclass(frozen=True)
class RobotSection:
    """Which robot this process belongs to or talks to."""

    namespace: str = setting("robot1", doc="Key prefix of every topic of this robot (ROS namespace without the leading slash)")
    namespaces: tuple[str, ...] = setting((), doc="Robots one workstation process serves, one pipeline each "
                                                  '(e.g. ["robot1", "robot2"]); empty: just namespace')

    def __post_init__(self) -> None:
        for ns in (self.namespace, *self.namespaces):
            if not NAMESPACE.match(ns):
                raise ValueError(f'namespace "{ns}": use letters, digits and _ in /-separated '
                                 "parts, starting with a letter, no leading or trailing slash")
        if len(set(self.namespaces)) != len(self.namespaces):
            raise ValueError(f"namespaces = {list(self.namespaces)}: a robot is listed twice")

    @property
    def served(self) -> tuple[str, ...]:
        """The namespaces a workstation serves: ``namespaces``, or ``(namespace,)`` when that is empty."""
        return self.namespaces or (self.namespace,)


@dataclass(frozen=True)
class EndpointsSection:
    """Mode and endpoints of one role's Zenoh session."""

    mode: Literal["peer", "client", "router"] = setting("peer", doc="Zenoh session mode")
    listen: tuple[str, ...] = setting((), doc='Endpoints to listen on, e.g. ["tls/0.0.0.0:7447"] (plain tcp/ only on '
                                              'loopback unless zenoh.allow_insecure)')
    connect: tuple[str, ...] = setting((), doc='Endpoints to connect to, e.g. ["tcp/192.168.1.10:7447"]')

    def __post_init__(self) -> None:
        if self.mode == "client" and self.listen:
            raise ValueError(f'mode = "client" cannot listen (listen = {list(self.listen)}): set listen = [] '
                             "and connect to a router")


@dataclass(frozen=True)
class TlsSection:
    """Certificates of this process for tls/ endpoints (see docs/network.md, `heeler certs`)."""

    root_ca: Path | None = setting(None, doc="CA certificate (PEM) every peer's certificate must chain to")
    certificate: Path | None = setting(None, doc="This process's certificate (PEM); its common name is its identity "
                                                 "in [access_control]")
    private_key: Path | None = setting(None, doc="Private key (PEM) of certificate")
    mutual: bool = setting(True, doc="Mutual TLS: both ends show a certificate from root_ca, a listener refuses "
                                     "peers without one")
    verify_name: bool = setting(True, doc="A connecting process checks that the listener's certificate names the "
                                          "host it dialled (its subject alternative names)")

    def __post_init__(self) -> None:
        if (self.certificate is None) != (self.private_key is None):
            raise ValueError("certificate and private_key go together: give both or neither")

    def problem(self) -> str | None:
        """Why tls/ endpoints cannot work with these settings, or None."""
        if self.root_ca is None:
            return "tls/ endpoints need [zenoh.tls] root_ca"
        if self.mutual and self.certificate is None:
            return "mutual TLS needs [zenoh.tls] certificate and private_key (make them with `heeler certs`)"
        return None


def _robot_endpoints() -> EndpointsSection:
    # The robot is the hub: a router, so the workstation, the UI and the tools that connect to it
    # reach each other through it without listening themselves.
    return EndpointsSection(mode="router", listen=("tcp/127.0.0.1:7447",))


def _workstation_endpoints() -> EndpointsSection:
    return EndpointsSection(mode="client", connect=("tcp/127.0.0.1:7447",))


def _router_endpoints() -> EndpointsSection:
    # Loopback: listening where other hosts reach it needs tls/ (or zenoh.allow_insecure), docs/network.md.
    return EndpointsSection(mode="router", listen=("tcp/127.0.0.1:7447",))


@dataclass(frozen=True)
class ZenohSection:
    """How Zenoh sessions are opened: the robot listens (as a router), everything else connects to it."""

    multicast_scouting: bool = setting(False, doc="Discover peers by UDP multicast (off: endpoints are explicit)")
    lease_s: float = setting(1.0, ge=0.1, le=60.0, unit="s", doc="Link lease: a silent peer is dropped after this")
    shared_memory: bool = setting(False, doc="Use Zenoh shared memory between processes on one host")
    allow_insecure: bool = setting(False, doc="Let a process listen without TLS where other hosts can reach it "
                                              "(any host could then drive the robot); every status then warns")
    robot: EndpointsSection = dataclasses.field(default_factory=_robot_endpoints, metadata={
        "doc": "Endpoints of the robot process", "section": True})
    workstation: EndpointsSection = dataclasses.field(default_factory=_workstation_endpoints, metadata={
        "doc": "Endpoints of the workstation and of the tools (drive, record, ui)", "section": True})
    router: EndpointsSection = dataclasses.field(default_factory=_router_endpoints, metadata={
        "doc": "Endpoints of `heeler router` (robots and workstations then connect to it as clients)",
        "section": True})
    tls: TlsSection = dataclasses.field(default_factory=TlsSection, metadata={
        "doc": "TLS certificates for tls/ endpoints", "section": True})

    def __post_init__(self) -> None:
        uses_tls = any(e.startswith("tls/") for ep in (self.robot, self.workstation, self.router)
                       for e in (*ep.listen, *ep.connect))
        problem = self.tls.problem() if uses_tls else None
        if problem:
            raise ValueError(problem)
        if self.router.mode != "router":
            raise ValueError(f'router.mode = "{self.router.mode}": heeler router runs in mode "router"')
