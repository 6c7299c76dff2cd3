"""UI responsiveness: frames a real browser shows per second against a 30 fps stream.

    python bench/ui.py [--seconds 10] [--fps 30]

This process plays the robot (a Zenoh router) and publishes pre-rendered simulator frames
(corridor_blue, 640 × 480 JPEG color and compressedDepth PNG) on an exact ``--fps`` schedule
with fresh stamps; `heeler ui` runs as its own process (as on a third computer) and headless
Debian Chromium shows the page. The page counts every image it draws (in
requestAnimationFrame) and measures capture → shown latency with its clock offset to the
server. Per case it prints frames published, shown per second, the ratio shown/published,
frames the page replaced before drawing them, and the latency p50/p95.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from bench import browser  # noqa: E402
from bench._report import table  # noqa: E402
from common import keys  # noqa: E402
from common import messages as m  # noqa: E402
from common.codecs import ImageCodec  # noqa: E402
from common.config import load_config  # noqa: E402
from common.transport import Wire  # noqa: E402


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sim_frames(cfg, n: int) -> list[tuple[bytes, bytes]]:
    """``n`` consecutive simulator frames as (JPEG color, compressedDepth) bytes."""
    from robot_side.sim.world import SimWorld

    world = SimWorld.from_config(cfg, scenario="corridor_blue")
    codec = ImageCodec.from_config(cfg.codecs)
    out = []
    for i in range(n):
        world.advance(1.0 / cfg.camera.fps)
        f = world.render(i)
        out.append((codec.encode_color(f.color), codec.encode_depth(f.depth_mm)))
    return out


class Player(threading.Thread):
    """Publishes the frames round and round at ``fps`` on an absolute schedule."""

    def __init__(self, wire: Wire, frames: list[tuple[bytes, bytes]], fps: float) -> None:
        super().__init__(daemon=True)
        self.wire, self.frames, self.fps = wire, frames, fps
        self.published = 0
        self.depth = False
        self.stop = threading.Event()

    def run(self) -> None:
        start = time.monotonic()
        while not self.stop.is_set():
            color, depth = self.frames[self.published % len(self.frames)]
            now = m.now_ns()
            self.published += 1
            if self.depth:
                self.wire.publish(keys.DEPTH, m.compressed_image(now, "camera", "16UC1; compressedDepth png", depth),
                                  frame=self.published)
            self.wire.publish(keys.COLOR, m.compressed_image(now, "camera", "jpeg", color), frame=self.published)
            self.stop.wait(max(0.0, start + self.published / self.fps - time.monotonic()))


def measure(page, player: Player, seconds: float, *, depth: bool) -> dict:
    if page.is_checked("#show-depth") != depth:
        page.click("#show-depth")
    player.depth = depth
    time.sleep(3.0)  # warm up: routes, decoder, the page's clock offset
    read = "({c: heeler.shown.color, d: heeler.shown.depth, dropped: heeler.dropped.color})"
    t0, s0, p0 = time.monotonic(), page.evaluate(read), player.published
    lat: list[float] = []
    while time.monotonic() - t0 < seconds:
        time.sleep(0.5)
        lat += page.evaluate("heeler.latencies.slice(-15).map(x => x[1])")
    t1, s1, p1 = time.monotonic(), page.evaluate(read), player.published
    received = {r["topic"]: r for r in page.evaluate("heeler.state.stats.streams")}
    dt = t1 - t0
    lat.sort()
    return {"published_fps": (p1 - p0) / dt, "server_fps": received[keys.COLOR.name]["fps"],
            "shown_fps": (s1["c"] - s0["c"]) / dt,
            "depth_fps": (s1["d"] - s0["d"]) / dt, "dropped": s1["dropped"] - s0["dropped"],
            "latency_p50_ms": statistics.median(lat) if lat else float("nan"),
            "latency_p95_ms": lat[int(0.95 * (len(lat) - 1))] if lat else float("nan")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting of `heeler ui`, e.g. --set ui.credit=4 (repeatable)")
    args = ap.parse_args()
    reason = browser.missing()
    if reason:
        print(f"cannot run: {reason}")
        return 1
    port = free_port()
    sets = [f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]', f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]']
    cfg = load_config(None, overrides=sets + args.overrides)
    frames = sim_frames(cfg, 60)
    print(f"{len(frames)} sim frames, color {statistics.mean(len(c) for c, _ in frames) / 1e3:.1f} kB, "
          f"depth {statistics.mean(len(d) for _, d in frames) / 1e3:.1f} kB")
    wire = Wire.open(cfg, "robot")
    player = Player(wire, frames, args.fps)
    player.start()
    ui = subprocess.Popen([sys.executable, "-m", "common.cli", "-q", "ui", "--listen", "127.0.0.1:0",
                           *[a for s in sets + args.overrides for a in ("--set", s)]],
                          cwd=REPO, stdout=subprocess.PIPE, text=True)
    rows = []
    try:
        url = ui.stdout.readline().split()[-1]
        with browser.chromium_page(width=1280, height=900) as page:
            page.goto(url)
            for depth in (False, True):
                r = measure(page, player, args.seconds, depth=depth)
                rows.append(["color + depth view" if depth else "color", r["published_fps"], r["server_fps"],
                             r["shown_fps"],
                             r["shown_fps"] / r["published_fps"], r["depth_fps"], r["dropped"], r["latency_p50_ms"],
                             r["latency_p95_ms"]])
            if page.errors:
                print("page errors:", page.errors)
    finally:
        ui.terminate()
        ui.wait(10)
        player.stop.set()
        player.join()
        wire.close()
    print(table(["case", "published fps", "UI server received fps", "shown fps", "shown/published",
                 "depth shown fps", "replaced in page", "capture→shown p50 ms", "p95 ms"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
