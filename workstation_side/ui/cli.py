"""``heeler ui``: the page as a process of its own, an ordinary Zenoh client (any computer)."""

from __future__ import annotations

import argparse
import threading
from typing import TYPE_CHECKING, Mapping

from common.cli import (Command, add_config_arguments, add_connect_arguments, connecting, load_config_from_args,
                        remaining, wait_for_shutdown)

if TYPE_CHECKING:  # the page's server (aiohttp, the views) is imported when it runs, not for every `heeler` command
    from common.config import HeelerConfig
    from common.transport import Wire
    from workstation_side.ui.service import UiService


def serve(cfg: "HeelerConfig", wires: Mapping[str, "Wire"], address: tuple[str, int] | None = None) -> "UiService":
    """Start the page for ``wires`` at ``address`` (from :func:`parse_address`; None: ``[ui] host`` and ``port``)."""
    from workstation_side.ui.service import UiService

    host, port = address or (None, None)
    service = UiService(cfg.ui, wires, host=host, port=port, lidar_yaw_deg=cfg.lidar.mount_yaw_deg).start()
    print(f"heeler ui: serving {service.url}", flush=True)
    return service


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("--listen", metavar="HOST:PORT", help="serve the page here (default: [ui] host and port; "
                                                              "port 0: any free port, printed)")
    parser.add_argument("--duration", metavar="SECONDS", type=float, help="exit after this long")
    add_connect_arguments(parser)


def _run(args: argparse.Namespace) -> int:
    from common.transport import Wire
    from workstation_side.ui.service import parse_address

    cfg = load_config_from_args(args)
    address = parse_address(args.listen, option="--listen") if args.listen else None  # refused before any connecting
    served = cfg.robot.served
    with connecting(args, duration_s=args.duration) as deadline:
        first = Wire.open(cfg, "ui", namespace=served[0])
    wires = {ns: first if ns == served[0] else first.sharing(ns) for ns in served}
    service = serve(cfg, wires, address)
    try:
        wait_for_shutdown(threading.Event(), timeout_s=remaining(deadline))
    finally:
        service.stop()
        for w in reversed(list(wires.values())):  # the first wire owns the session: close it last
            w.close()
    return 0


UI = Command(
    name="ui",
    help="serve the browser page: live view, click to select the target, e-stop (an ordinary Zenoh client)",
    add_arguments=_add_arguments,
    run=_run,
    description="Serve the target-selection and monitoring page for the robots of [robot] namespaces: color with "
                "boxes, depth, LiDAR scan, the identifier's state and features, status, fps and latency; click a "
                "person to select them, buttons for e-stop, release, clear target. Connects like any other client "
                "([zenoh.workstation] endpoints), so it can run on a third computer.",
)
