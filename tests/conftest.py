"""Shared test helpers: where the shared real data is, free ports, process helpers."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("HEELER_DATA", REPO.parent / "shared" / "data"))


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    """``-n auto`` (docs/tests.md): no workers when the output is wanted on the terminal (``-s``)
    or a debugger (``--pdb``), which only this process has; else pytest-xdist's own count (usable cores)."""
    if config.getoption("capture") == "no" or config.getoption("usepdb"):
        return 0
    return None


def data_path(*parts: str) -> Path:
    """A path under ../shared/data; the test is skipped with a reason when it is absent."""
    p = DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"shared evaluation data not found at {p} (set HEELER_DATA or provide ../shared/data)")
    return p


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def endpoint_overrides(port: int) -> list[str]:
    """--set arguments that put robot and workstation on one loopback port."""
    return ["--set", f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]',
            "--set", f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]']


def heeler(*args: str, **kwargs) -> subprocess.Popen:
    """Start ``heeler ARGS`` as a separate process (output captured)."""
    return subprocess.Popen([sys.executable, "-m", "common.cli", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def wait_until(predicate, timeout_s: float = 10.0, interval_s: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval_s)
    return predicate()
