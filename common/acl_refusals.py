"""Publications Zenoh's access control refused at this session, counted per identity and key.

Zenoh 1.10 drops a refused message in its access-control interceptor and gives the application no
counter, callback or admin-space entry for it, and zenoh-python's bridge from Zenoh's log to Python's
``logging`` is compiled out (``src/lib.rs``: ``// mod logging;``). What Zenoh does do is trace each
decision to its log, which Rust writes to the process's stdout (``access_control.rs``)::

    ACL (ingress): caching permissions for `robot1/cmd_vel` ...           (a key expression's decisions, once)
    <zid> on Interface(lo)+CertCommonName(viewer)+Transport(Tls)+<zid> is unauthorized to Put (ingress) on robot1/cmd_vel
    Using cached result: <zid> is unauthorized to Put (ingress) on robot1/cmd_vel      (each message, cached)

A message is refused once per "Using cached result" line, or per subject line outside a caching block
(a put on a key expression with no cache); the lines that fill a cache are decisions, not messages. A
zid is named by the certificate common name its subject lines show. So a process that enforces access control reads
its own Zenoh log: :meth:`AclRefusals.install` (before the process's first Zenoh session) turns that one
log target on at trace level and points file descriptor 1 into a pipe — Python's own ``sys.stdout`` moves
to a copy of the real one — and a thread counts the refusals and passes every other line on. Lines of the
access-control target reach stdout only if ``RUST_LOG`` asked for them (an audit, as before).

A peer whose certificate matches no subject at all (an identity with no grant) is denied everything
without a line per message; :class:`common.peers.AccessStatus` reports it as connected without a grant.
"""

from __future__ import annotations

import io
import logging
import os
import re
import sys
import threading
from collections import Counter
from typing import Any, BinaryIO

from common import messages as m
from common.status import OK, WARN

log = logging.getLogger(__name__)

ACL_TARGET = "zenoh::net::routing::interceptor::access_control"
_ANSI = re.compile(rb"\x1b\[[0-9;]*m")
_THREAD = re.compile(r"ThreadId\((\d+)\)")
_CACHING = re.compile(r"ACL \((?:ingress|egress)\): caching permissions for `(?P<key>[^`]+)`")
_DECISION = re.compile(r"(?P<cached>Using cached result: )?(?P<zid>[0-9a-f]+)(?: on (?P<subject>\S+))? "
                       r"is (?P<verdict>authorized|unauthorized) to (?P<action>.+?) \((?P<flow>ingress|egress)\) "
                       r"on (?P<key>\S+)$")
_COMMON_NAME = re.compile(r"CertCommonName\(([^)]*)\)")


class AclTrace:
    """Reads Zenoh's access-control trace line by line: the refused publications, and who refused them."""

    def __init__(self) -> None:
        self.names: dict[str, str] = {}  # zid -> certificate common name
        self._caching: dict[str, str] = {}  # thread -> key expression whose cache it is filling

    def feed(self, line: str) -> tuple[str, str] | None:
        """(identity, key) when ``line`` is one refused Put or Delete from a peer, else None."""
        on_thread = _THREAD.search(line)
        thread = on_thread.group(1) if on_thread else ""
        caching = _CACHING.search(line)
        if caching is not None:
            self._caching[thread] = caching.group("key")
            return None
        found = _DECISION.search(line.rstrip())
        if found is None:
            return None
        zid, key = found.group("zid"), found.group("key")
        cn = _COMMON_NAME.search(found.group("subject") or "")
        if cn is not None:
            self.names[zid] = cn.group(1)
        filling = not found.group("cached") and self._caching.get(thread) == key
        if not filling:
            self._caching.pop(thread, None)
        refused = (found.group("verdict") == "unauthorized" and found.group("flow") == "ingress"
                   and found.group("action") in ("Put", "Delete"))
        return (self.names.get(zid, zid), key) if refused and not filling else None



class AclRefusals:
    """Counts refused publications from Zenoh's access-control trace (see the module) and reports them."""

    def __init__(self, *, name: str = "robot/acl") -> None:
        self.name = name
        self.counts: Counter[tuple[str, str]] = Counter()
        self._lock = threading.Lock()
        self._forward_acl = False
        self._out: BinaryIO | None = None
        self._trace = AclTrace()
        self.installed = False

    def install(self) -> "AclRefusals":
        """Turn the access-control trace on and read it from fd 1; call before the first Zenoh session."""
        user = os.environ.get("RUST_LOG", "")
        self._forward_acl = ACL_TARGET in user  # the operator asked to see them too
        os.environ["RUST_LOG"] = ",".join(filter(None, [user, f"{ACL_TARGET}=trace"]))
        sys.stdout.flush()
        real = os.dup(1)
        read_end, write_end = os.pipe()
        os.dup2(write_end, 1)
        os.close(write_end)
        self._out = open(real, "wb", buffering=0)  # noqa: SIM115 (lives as long as the process)
        sys.stdout = io.TextIOWrapper(open(os.dup(real), "wb", buffering=0), line_buffering=True)
        threading.Thread(target=self._read, args=(open(read_end, "rb"),), name="acl-log", daemon=True).start()
        self.installed = True
        return self

    def _read(self, pipe: BinaryIO) -> None:
        for raw in pipe:
            self.take(raw)

    def take(self, raw: bytes) -> None:
        """One line of what Zenoh wrote to stdout: count it if it is a refusal, pass it on unless it is trace
        of the access-control target that nobody asked to see."""
        line = _ANSI.sub(b"", raw).decode("utf-8", "replace")
        with self._lock:
            refused = self._trace.feed(line)
            if refused is not None:
                self.counts[refused] += 1
        if ACL_TARGET in line and not self._forward_acl:
            return
        if self._out is not None:
            try:
                self._out.write(raw)
            except OSError:
                pass  # stdout went away: keep counting

    def snapshot(self) -> dict[tuple[str, str], int]:
        with self._lock:
            return dict(self.counts)

    def status(self) -> Any:
        counts = self.snapshot()
        total = sum(counts.values())
        worst = ", ".join(f"{who} → {key} ×{n}" for (who, key), n in sorted(counts.items(), key=lambda kv: -kv[1])[:3])
        return m.diagnostic_status(
            self.name, WARN if total else OK, f"{total} publication(s) refused by access control" +
            (f": {worst}" if worst else ""),
            {"refused": total, "counting": "yes" if self.installed else "no",
             **{f"refused:{who}:{key}": n for (who, key), n in sorted(counts.items())}})
