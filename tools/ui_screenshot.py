"""Regenerate docs/ui_screenshot.png: the operator page on `heeler demo --ui`, shot by headless Chromium.

    python tools/ui_screenshot.py [--out docs/ui_screenshot.png] [--scenario corridor_blue] [--people 2]

`heeler demo --ui` runs the simulated robot and the workstation (the target auto-selected); the page is
opened in Debian's /usr/bin/chromium (bench/browser.py, never a downloaded browser) and shot whole
(``full_page``: nothing clipped) once the identifier tracks the target with at least ``--people`` people in
view, both camera panes and the robot's safety status have arrived, or after ``--timeout`` seconds.
Exit 0 when the picture shows the target tracked, 1 when it was taken on the timeout, 2 without a browser.
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

READY = ("heeler.state.target && heeler.state.target.state === 'TRACKING' && heeler.shown.color > 3 && "
         "heeler.shown.depth > 1 && heeler.state.status && heeler.state.status['robot/safety'] && "
         "heeler.state.status['control'] && heeler.state.target.people.filter(p => p.box).length >= {people}")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serving(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=1.0) as r:
            return r.status == 200
    except OSError:
        return False


def main() -> int:
    from bench import browser

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "ui_screenshot.png")
    ap.add_argument("--scenario", default="corridor_blue")
    ap.add_argument("--people", type=int, default=2, help="wait for this many people in view (default 2)")
    ap.add_argument("--timeout", type=float, default=90.0, help="shoot anyway after this many seconds")
    ap.add_argument("--width", type=int, default=1400)
    ap.add_argument("--height", type=int, default=1000)
    args = ap.parse_args()
    reason = browser.missing()
    if reason:
        print(f"ui_screenshot: {reason}", file=sys.stderr)
        return 2
    port = free_port()
    url = f"http://127.0.0.1:{port}/"
    with tempfile.TemporaryFile("w+") as log:
        demo = subprocess.Popen([sys.executable, "-m", "common.cli", "demo", "--scenario", args.scenario,
                                 "--ui", f"127.0.0.1:{port}"], cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 60
            while not serving(url + "api/robots"):
                if demo.poll() is not None or time.monotonic() > deadline:
                    log.seek(0)
                    print("ui_screenshot: the demo's page never came up:\n" + log.read()[-3000:], file=sys.stderr)
                    return 1
                time.sleep(0.3)
            with browser.chromium_page(width=args.width, height=args.height) as page:
                page.goto(url)
                ready = READY.format(people=args.people)
                deadline = time.monotonic() + args.timeout
                while not page.evaluate(ready) and time.monotonic() < deadline and demo.poll() is None:
                    time.sleep(0.2)
                tracked = bool(page.evaluate(ready))
                time.sleep(0.3)  # the overlay of the newest frame drawn
                args.out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(args.out), full_page=True)
        finally:
            demo.terminate()
            try:
                demo.wait(timeout=15)
            except subprocess.TimeoutExpired:
                demo.kill()
    print(f"wrote {args.out}" + ("" if tracked else f" (after {args.timeout:.0f} s: not what was waited for)"))
    return 0 if tracked else 1


if __name__ == "__main__":
    sys.exit(main())
