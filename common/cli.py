"""The ``heeler`` command: one program, one subcommand per job.

Subcommands are found through the ``heeler.commands`` entry-point group (see
pyproject.toml), so this module never imports the robot or workstation side. Each entry
point is a :class:`Command`. A user-facing error (bad configuration, missing model, a
device that does not answer) ends the program with one line on stderr and exit code 2,
never a traceback; a robot (or router) that never answered a connecting command, exit code 3.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Callable, Iterator, Sequence

from common.errors import ConnectTimeout, HeelerError

EXIT_USAGE = 2
EXIT_NOT_CONNECTED = 3


@dataclass(frozen=True)
class Command:
    """A subcommand: its name, one line of help, its arguments and what it runs."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str = ""


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """``--config FILE`` and repeatable ``--set KEY=VALUE`` for commands that read a config."""
    parser.add_argument("--config", metavar="FILE", help="TOML configuration (default: built-in defaults)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                        help="override one setting, e.g. --set base.max_linear=0.5 (repeatable)")


def _positive_seconds(text: str) -> float:
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text} is not a positive number of seconds")
    return value


def add_connect_arguments(parser: argparse.ArgumentParser) -> None:
    """``--connect-timeout S`` for commands that connect to a robot (or router)."""
    parser.add_argument("--connect-timeout", metavar="SECONDS", type=_positive_seconds,
                        help="give up (exit 3) if the robot has not answered after this long "
                             "(default: wait, saying so every 5 s; Ctrl-C stops)")


@contextmanager
def connecting(args: argparse.Namespace, *, duration_s: float | None = None) -> Iterator[float | None]:
    """Sessions opened in this block wait for the robot as ``--connect-timeout`` says, and no longer than the
    command's ``duration_s`` (its ``--duration``, counted from now). Yields that deadline (monotonic) or None."""
    from common.transport import ConnectWait, connect_wait  # not for every command: it imports Zenoh

    deadline = None if duration_s is None else time.monotonic() + duration_s
    with connect_wait(ConnectWait(timeout_s=getattr(args, "connect_timeout", None), deadline_s=deadline)):
        yield deadline


def remaining(deadline: float | None) -> float | None:
    """Seconds left until ``deadline`` (monotonic; at least 0), or None for no deadline."""
    return None if deadline is None else max(0.0, deadline - time.monotonic())


def load_config_from_args(args: argparse.Namespace):  # -> HeelerConfig
    from common.config import load_config

    return load_config(args.config, overrides=args.overrides)


def _commands() -> dict[str, Command]:
    found: dict[str, Command] = {}
    for ep in entry_points(group="heeler.commands"):
        cmd = ep.load()
        found[cmd.name] = cmd
    return dict(sorted(found.items()))


def build_parser(commands: dict[str, Command]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="heeler", description="heeler: a person-following robot stack.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    parser.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for cmd in commands.values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description or cmd.help)
        cmd.add_arguments(p)
        p.set_defaults(_command=cmd)
    return parser


def setup_logging(verbose: int = 0, quiet: bool = False) -> None:
    level = logging.WARNING if quiet else (logging.DEBUG if verbose > 1 else logging.INFO)
    logging.basicConfig(level=level, format="%(asctime)s %(levelname).1s %(name)s: %(message)s", datefmt="%H:%M:%S")


def run_command(cmd: Command, argv: Sequence[str] | None = None, *, prog: str | None = None) -> int:
    """Run one command on its own (``python -m robot_side`` and the like)."""
    parser = argparse.ArgumentParser(prog=prog or f"heeler {cmd.name}", description=cmd.description or cmd.help)
    parser.add_argument("-v", "--verbose", action="count", default=0)
    parser.add_argument("-q", "--quiet", action="store_true")
    cmd.add_arguments(parser)
    args = parser.parse_args(argv)
    return _invoke(cmd, args)


def take_ctrl_c() -> None:
    """Make SIGINT raise KeyboardInterrupt in this process, whatever it inherited.

    Python installs that handler at start-up only if SIGINT is at its default; a process started from a
    script's background job (``cmd &`` without job control: POSIX starts it with SIGINT ignored), or by a
    parent that ignores SIGINT, inherits SIG_IGN, and a command that has not yet installed its own handler
    (``heeler drive`` waiting for the robot) would then ignore Ctrl-C for good. Every heeler command promises to
    stop on SIGINT (its loops install handlers of their own, :func:`wait_for_shutdown`), so the promise holds
    from the first line on."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _invoke(cmd: Command, args: argparse.Namespace) -> int:
    take_ctrl_c()
    setup_logging(args.verbose, args.quiet)
    try:
        return int(cmd.run(args) or 0)
    except ConnectTimeout as exc:
        print(f"heeler {cmd.name}: error: {exc}", file=sys.stderr)
        return EXIT_NOT_CONNECTED
    except HeelerError as exc:
        print(f"heeler {cmd.name}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        # Ctrl-C that no handler of the command took (it came while connecting, or before the command installed
        # its own): end now. Tearing the interpreter down (numpy, Zenoh, OpenCV...) costs seconds of CPU that a
        # loaded machine gives slowly; the command's own `finally` blocks have already run.
        sys.stdout.flush()
        sys.stderr.flush()
        logging.shutdown()
        os._exit(130)


def main(argv: Sequence[str] | None = None) -> int:
    commands = _commands()
    args = build_parser(commands).parse_args(argv)
    return _invoke(args._command, args)


def wait_for_shutdown(stop: threading.Event, *, timeout_s: float | None = None) -> None:
    """Block until SIGINT/SIGTERM (or ``stop`` is set, or ``timeout_s`` passes)."""

    def on_signal(signum: int, _frame: object) -> None:
        stop.set()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)
    stop.wait(timeout_s)


if __name__ == "__main__":
    sys.exit(main())
