"""``heeler ui``: the page as a process of its own, an ordinary Zenoh client (any computer)."""

from __future__ import annotations

import argparse
import threading
from typing import Mapping

from common.cli import Command, add_config_arguments, load_config_from_args, wait_for_shutdown
from common.config import HeelerConfig
from common.transport import Wire
from workstation_side.ui.service import UiService, parse_address


def serve(cfg: HeelerConfig, wires: Mapping[str, Wire], address: tuple[str, int] | None = None) -> UiService:
    """Start the page for ``wires`` at ``address`` (from :func:`parse_address`; None: ``[ui] host`` and ``port``)."""
    host, port = address or (None, None)
    service = UiService(cfg.ui, wires, host=host, port=port, lidar_yaw_deg=cfg.lidar.mount_yaw_deg).start()
    print(f"heeler ui: serving {service.url}", flush=True)
    return service


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser)
    parser.add_argument("--listen", metavar="HOST:PORT", help="serve the page here (default: [ui] host and port; "
                                                              "port 0: any free port, printed)")
    parser.add_argument("--duration", metavar="SECONDS", type=float, help="exit after this long")


def _run(args: argparse.Namespace) -> int:
    cfg = load_config_from_args(args)
    address = parse_address(args.listen, option="--listen") if args.listen else None  # refused before any connecting
    served = cfg.robot.served
    first = Wire.open(cfg, "ui", namespace=served[0])
    wires = {ns: first if ns == served[0] else first.sharing(ns) for ns in served}
    service = serve(cfg, wires, address)
    try:
        wait_for_shutdown(threading.Event(), timeout_s=args.duration)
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
