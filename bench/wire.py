"""Wire benchmark: what the camera streams cost in bytes and time, and a pair's loopback latency.

    python bench/wire.py [--frames 2000] [--fps 30] [--rounds 15] [--json OUT]

1. Depth codecs, side by side (interleaved round by round, medians and the best round): bytes,
   raw ÷ sent, encode and decode ms of every depth format and level, on the real PCL Kinect frame
   and on a simulator frame; the previous codec (OpenCV's PNG, level 1) is the reference row.
   Then decoding the pair's images: OpenCV's JPEG decoder vs heeler's, fresh arrays vs reused buffers.
2. The real PCL pair (rgb.png + depth_mm.png) with the default codecs: raw ÷ sent over both
   messages as they go on the wire (CDR).
3. Publish → decoded latency of a colour + depth pair over Zenoh on loopback TCP (shared memory
   off), through the workstation's own path (latest-only subscriptions, the bus, the FramePairer),
   at the camera rate: the default (each image decoded on arrival, on its own subscription's thread)
   and the previous path (OpenCV PNG, both decoded one after the other once the pair is complete)
   alternate in blocks of 100 frames so both see the same machine load, with a third path in the
   rotation: the floor, the same two payloads to a bare Zenoh subscriber that only notes when each
   arrived (no CDR, no hand-off, no decoding): what the transport and the machine's scheduling alone
   cost. For the default path the time of the pair's later image is split into published → received
   (Zenoh's callback starts), received → its decoding starts (CDR, the latest-only hand-off to the
   subscription's thread) and decoding, at p50 and p99: what the p99 pairs wait for.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import struct
import sys
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from bench._report import write_json  # noqa: E402
from common import keys  # noqa: E402
from common import messages as m  # noqa: E402
from common.codecs import ImageCodec  # noqa: E402
from common.config import load_config  # noqa: E402
from common.frames import FRAME, FramePairer  # noqa: E402
from common.stage import Bus  # noqa: E402
from common.transport import Wire  # noqa: E402

DATA = Path(os.environ.get("HEELER_DATA", REPO.parent / "shared" / "data"))
PCL = DATA / "pcl_five_people"
BLOCK = 100  # latency frames per block before the next path takes over
PATHS = ("default", "previous", "floor")

#: Figures this bench reports (bench/all.py checks them; README figures name these keys).
FIGURES = {
    "wire.depth.pcl.default.ratio": "{:.1f}×",
    "wire.depth.pcl.default.encode_ms": "{:.2f} ms",
    "wire.depth.pcl.default.decode_ms": "{:.2f} ms",
    "wire.depth.pcl.opencv_png.ratio": "{:.1f}×",
    "wire.depth.pcl.opencv_png.encode_ms": "{:.2f} ms",
    "wire.depth.pcl.opencv_png.decode_ms": "{:.2f} ms",
    "wire.depth.pcl.default_cost_vs_opencv_png": "{:.2f}×",
    "wire.depth.pcl.default_best_vs_opencv_png": "{:.2f}×",
    "wire.depth.pcl.zstd1.ratio": "{:.1f}×",
    "wire.depth.pcl.zstd1.best_vs_opencv_png": "{:.2f}×",
    "wire.depth.pcl.rvl.ratio": "{:.1f}×",
    "wire.depth.pcl.rvl.best_vs_opencv_png": "{:.2f}×",
    "wire.depth.sim.zstd1.ratio": "{:.2f}×",
    "wire.depth.sim.rvl.ratio": "{:.2f}×",
    "wire.decode.color_opencv_ms": "{:.2f} ms",
    "wire.decode.color_ms": "{:.2f} ms",
    "wire.decode.color_fresh_over_reused": "{:.2f}×",
    "wire.decode.depth_ms": "{:.2f} ms",
    "wire.decode.depth_fresh_over_reused": "{:.2f}×",
    "wire.depth.sim.default.ratio": "{:.2f}×",
    "wire.depth.sim.default_cost_vs_opencv_png": "{:.2f}×",
    "wire.pair.pcl.color_ratio": "{:.1f}×",
    "wire.pair.pcl.ratio_raw_over_sent": "{:.1f}×",
    "wire.latency.default.p50_ms": "{:.1f} ms",
    "wire.latency.default.p99_ms": "{:.1f} ms",
    "wire.latency.previous.p50_ms": "{:.1f} ms",
    "wire.latency.previous.p99_ms": "{:.1f} ms",
    "wire.latency.default.pairs_per_sent": "{:.3f}",
    "wire.latency.floor.p50_ms": "{:.1f} ms",
    "wire.latency.floor.p99_ms": "{:.1f} ms",
    "wire.latency.default.p99_transport_ms": "{:.1f} ms",
    "wire.latency.default.p99_handoff_ms": "{:.1f} ms",
    "wire.latency.default.p99_decode_ms": "{:.1f} ms",
    "wire.load_avg": "{:.1f}",
}


class OpenCvPngCodec(ImageCodec):
    """The previous depth codec, for comparison only: OpenCV's PNG (libpng's adaptive row filters, zlib)."""

    def encode_depth(self, depth_mm: np.ndarray) -> bytes:
        ok, buf = cv2.imencode(".png", depth_mm, [cv2.IMWRITE_PNG_COMPRESSION, self.png_level])
        assert ok
        return struct.pack("<iff", 0, 0.0, 0.0) + buf.tobytes()


def variants() -> dict[str, ImageCodec]:
    """Every depth codec measured: name → codec. "default" is the configuration's own."""
    default = ImageCodec.from_config(load_config(None).codecs)
    out: dict[str, ImageCodec] = {"default": default, "opencv_png": OpenCvPngCodec(png_level=1)}
    for level in (1, 2, 4, 6):
        out[f"png{level}"] = ImageCodec(depth_format="png", png_level=level)
    out["rvl"] = ImageCodec(depth_format="rvl")
    for level in (-1, 1, 3):
        out[f"zstd{level}"] = ImageCodec(depth_format="zstd", zstd_level=level)
    return out


def pcl_pair() -> tuple[np.ndarray, np.ndarray, str]:
    """The real PCL RGB-D pair, or a generated one when ../shared/data is absent."""
    if (PCL / "rgb.png").is_file() and (PCL / "depth_mm.png").is_file():
        return (cv2.imread(str(PCL / "rgb.png")), cv2.imread(str(PCL / "depth_mm.png"), cv2.IMREAD_UNCHANGED),
                "the real PCL Kinect pair")
    from robot_side.camera.sources import GeneratedSource

    color, depth = GeneratedSource(640, 480).frame(10)
    return color, depth, "a generated pair (../shared/data absent)"


def sim_depth() -> np.ndarray:
    """A simulator depth frame with people in view (the corridor scenario, 2 s in)."""
    from robot_side.sim.world import SimWorld

    cfg = load_config(None)
    world = SimWorld.from_config(cfg, scenario="corridor_blue")
    for _ in range(60):
        world.advance(1.0 / cfg.camera.fps)
    return world.render(60).depth_mm


def _ms(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return 1e3 * (time.perf_counter() - t0), out


def depth_table(depth: np.ndarray, codecs: dict[str, ImageCodec], rounds: int) -> dict[str, dict]:
    """Per codec: bytes, ratio, median encode and decode ms, interleaved round by round."""
    enc: dict[str, list[float]] = {k: [] for k in codecs}
    dec: dict[str, list[float]] = {k: [] for k in codecs}
    size: dict[str, int] = {}
    for _ in range(rounds + 1):  # the first round warms up
        for name, codec in codecs.items():
            t_enc, data = _ms(lambda: codec.encode_depth(depth))
            msg = m.compressed_image(1, "cam", codec.depth_format_string(), data)
            t_dec, back = _ms(lambda: ImageCodec.depth_from_message(msg))
            assert np.array_equal(back, depth), f"{name} is not lossless"
            enc[name].append(t_enc)
            dec[name].append(t_dec)
            size[name] = len(data)
    rows = {}
    for name in codecs:
        e, d = float(np.median(enc[name][1:])), float(np.median(dec[name][1:]))
        best = min(a + b for a, b in zip(enc[name][1:], dec[name][1:]))
        rows[name] = {"bytes": size[name], "ratio": depth.nbytes / size[name], "encode_ms": e, "decode_ms": d,
                      "best_ms": best, "format": codecs[name].depth_format_string()}
    ref, ref_best = rows["opencv_png"]["encode_ms"] + rows["opencv_png"]["decode_ms"], rows["opencv_png"]["best_ms"]
    for row in rows.values():
        row["cost_vs_opencv_png"] = (row["encode_ms"] + row["decode_ms"]) / ref
        row["best_vs_opencv_png"] = row["best_ms"] / ref_best
    return rows


def decode_table(color: np.ndarray, depth: np.ndarray, rounds: int) -> dict[str, dict]:
    """Decoding one pair's images: OpenCV's decoders vs heeler's, into fresh arrays vs reused buffers."""
    codec = ImageCodec.from_config(load_config(None).codecs)
    jpeg = np.frombuffer(codec.encode_color(color), np.uint8)
    dmsg = codec.depth_message(depth, 1, "cam")
    cbuf, dbuf = np.empty_like(color), np.empty_like(depth)
    ways = {
        "color_opencv": lambda: cv2.imdecode(jpeg, cv2.IMREAD_COLOR),
        "color_fresh": lambda: ImageCodec.decode_color(jpeg),
        "color_reused": lambda: ImageCodec.decode_color(jpeg, out=cbuf),
        "depth_fresh": lambda: ImageCodec.depth_from_message(dmsg),
        "depth_reused": lambda: ImageCodec.depth_from_message(dmsg, out=dbuf),
    }
    times: dict[str, list[float]] = {k: [] for k in ways}
    for _ in range(rounds + 1):
        for name, fn in ways.items():
            times[name].append(_ms(fn)[0])
    assert np.array_equal(ways["color_opencv"](), ways["color_reused"]()), "simplejpeg and OpenCV differ"
    return {k: {"median_ms": float(np.median(v[1:])), "best_ms": float(min(v[1:]))} for k, v in times.items()}


def pair_figures(color: np.ndarray, depth: np.ndarray) -> dict:
    """The default codecs on one pair: raw ÷ sent, over both messages as CDR goes on the wire."""
    codec = ImageCodec.from_config(load_config(None).codecs)
    jpeg, depth_bytes = codec.encode_color(color), codec.encode_depth(depth)
    sent = len(m.encode(m.compressed_image(1, "cam", "jpeg", jpeg))) + \
        len(m.encode(m.compressed_image(1, "cam", codec.depth_format_string(), depth_bytes)))
    return {"color_ratio": color.nbytes / len(jpeg), "depth_ratio": depth.nbytes / len(depth_bytes),
            "ratio_raw_over_sent": (color.nbytes + depth.nbytes) / sent, "sent_bytes": sent}


class PreviousPairer(FramePairer):
    """The pairer as it was, for comparison only: both images kept compressed and decoded one after
    the other, on the thread of whichever arrives second, under the bus's lock."""

    concurrent = False

    def handle(self, topic, msg, now_ns):
        st = m.stamp_ns(msg.header.stamp)
        mine, other = (self._depth, self._color) if topic.name == keys.DEPTH.name else (self._color, self._depth)
        partner = self._take(other, st)
        if partner is None:
            self._keep(mine, st, msg)
            return ()
        color_msg, depth_msg = (partner, msg) if topic.name == keys.DEPTH.name else (msg, partner)
        color = ImageCodec.color_from_message(color_msg, shape=self._shape)
        return self._emit((color_msg, color), ImageCodec.depth_from_message(depth_msg, shape=self._shape))


# -- latency ---------------------------------------------------------------------------------------

class _LatencySink:
    """Stage: the time from each pair's stamp (taken just before it was published) to its decoded frame."""

    name = "latency"
    inputs = (FRAME,)
    outputs = ()

    def __init__(self) -> None:
        self.ms: list[float] = []
        self.done: dict[int, int] = {}  # stamp → when its frame was out (ns)

    def handle(self, topic, frame, now_ns):
        now = time.time_ns()
        self.ms.append((now - frame.stamp_ns) / 1e6)
        self.done[frame.stamp_ns] = now
        return ()


class _Marks:
    """Per image (stream, stamp): when Zenoh's callback began, when the subscription's thread handed it to
    the bus (the pairer decodes at once), for the breakdown of the default path."""

    def __init__(self) -> None:
        self.received: dict[tuple[str, int], int] = {}
        self.delivered: dict[tuple[str, int], int] = {}

    def observe(self, topic, msg, info) -> None:
        k = (topic.name, m.stamp_ns(msg.header.stamp))
        self.received[k] = info.receive_ns
        self.delivered[k] = time.time_ns()


def _subscriber(port: int, q: mp.Queue) -> None:
    cfg = load_config(None, overrides=[f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]',
                                       "zenoh.shared_memory=false"])
    wire = Wire.open(cfg, "bench", namespace="default")
    sinks, marks = {}, _Marks()
    for path, pairer in (("default", FramePairer), ("previous", PreviousPairer)):
        bus = Bus(wire if path == "default" else wire.sharing(path), observer=marks.observe if path == "default" else None)
        bus.add(pairer(tolerance_s=cfg.streams.pair_tolerance_s, window=cfg.streams.pair_window,
                       shape=(cfg.camera.height, cfg.camera.width)))
        sinks[path] = bus.add(_LatencySink())
        bus.connect()
    floor: dict[int, list[int]] = {}  # frame number → when each of its two images arrived (ns)
    floor_wire = wire.sharing("floor")
    floor_wire.subscribe_raw(floor_wire.pattern("camera/**"),
                             lambda payload, info: floor.setdefault(info.frame, []).append(info.receive_ns))
    q.put("ready")
    q.get()  # the publisher is done
    time.sleep(0.5)
    q.put({"ms": {k: s.ms for k, s in sinks.items()}, "floor": floor, "done": sinks["default"].done,
           "received": marks.received, "delivered": marks.delivered})
    wire.close()


def latency(color: np.ndarray, depth: np.ndarray, *, frames: int, fps: float, port: int) -> dict:
    """Publish → decoded pair latency of the paths, in turn in blocks (see the module docstring)."""
    cfg = load_config(None, overrides=[f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]', "zenoh.shared_memory=false"])
    wire = Wire.open(cfg, "robot", namespace="default")
    wires = {"default": wire, "previous": wire.sharing("previous"), "floor": wire.sharing("floor")}
    ctx = mp.get_context("spawn")
    q: mp.Queue = ctx.Queue()
    proc = ctx.Process(target=_subscriber, args=(port, q))
    proc.start()
    assert q.get(timeout=120) == "ready"
    time.sleep(1.0)
    payloads = {"default": ImageCodec.from_config(cfg.codecs), "previous": OpenCvPngCodec(png_level=1)}
    payloads["floor"] = payloads["default"]
    data = {k: (c.encode_color(color), c.encode_depth(depth), c.depth_format_string()) for k, c in payloads.items()}
    sent = {k: 0 for k in wires}
    stamps: dict[int, int] = {}        # floor frame number → stamp
    depth_sent: dict[int, int] = {}    # default path: stamp → when the depth image's publish began
    period = 1.0 / fps
    start = time.monotonic()
    for i in range(frames):
        path = PATHS[(i // BLOCK) % len(PATHS)]
        delay = start + i * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        jpeg, depth_bytes, fmt = data[path]
        stamp = m.now_ns()
        wires[path].publish(keys.COLOR, m.compressed_image(stamp, "cam", "jpeg", jpeg), frame=i + 1)
        depth_sent[stamp] = time.time_ns()
        wires[path].publish(keys.DEPTH, m.compressed_image(stamp, "cam", fmt, depth_bytes), frame=i + 1)
        stamps[i + 1] = stamp
        sent[path] += 1
    q.put("done")
    result = q.get(timeout=120)
    proc.join(timeout=10)
    wire.close()
    values = dict(result["ms"])
    values["floor"] = [(max(t) - stamps[f]) / 1e6 for f, t in result["floor"].items() if len(t) == 2 and f in stamps]
    summary = {}
    for name, v in values.items():
        v = np.array(v) if len(v) else np.array([np.nan])
        summary[name] = {"p50_ms": float(np.percentile(v, 50)), "p99_ms": float(np.percentile(v, 99)),
                         "mean_ms": float(np.mean(v)), "pairs": len(values[name]), "sent": sent[name],
                         "pairs_per_sent": len(values[name]) / max(sent[name], 1)}
    summary["default"]["breakdown"] = _breakdown(result, depth_sent)
    return summary


def _breakdown(result: dict, depth_sent: dict[int, int]) -> dict[str, dict[str, float]]:
    """The default path's pairs, by their later image: published → received → decoding begins → out (ms)."""
    rows = []
    received, delivered = result["received"], result["delivered"]
    for stamp, done in result["done"].items():
        c, d = (keys.COLOR.name, stamp), (keys.DEPTH.name, stamp)
        if c not in received or d not in received or stamp not in depth_sent:
            continue
        later = c if delivered[c] > delivered[d] else d
        sent_ns = stamp if later == c else depth_sent[stamp]
        rows.append(((received[later] - sent_ns) / 1e6, (delivered[later] - received[later]) / 1e6,
                     (done - delivered[later]) / 1e6))
    a = np.array(rows) if rows else np.full((1, 3), np.nan)
    return {part: {"p50_ms": float(np.percentile(a[:, j], 50)), "p99_ms": float(np.percentile(a[:, j], 99))}
            for j, part in enumerate(("transport", "handoff", "decode"))}


def flat_figures(report: dict) -> dict[str, float]:
    """The report's figures under their FIGURES keys."""
    pcl, sim, pair, lat = (report["depth"]["pcl"], report["depth"]["sim"], report["pair"], report["latency"])
    out = {"wire.load_avg": report["load_avg"]}
    for name in ("default", "opencv_png"):
        for k in ("ratio", "encode_ms", "decode_ms"):
            out[f"wire.depth.pcl.{name}.{k}"] = pcl[name][k]
    out["wire.depth.pcl.default_cost_vs_opencv_png"] = pcl["default"]["cost_vs_opencv_png"]
    out["wire.depth.pcl.default_best_vs_opencv_png"] = pcl["default"]["best_vs_opencv_png"]
    for name in ("zstd1", "rvl"):
        out[f"wire.depth.pcl.{name}.ratio"] = pcl[name]["ratio"]
        out[f"wire.depth.pcl.{name}.best_vs_opencv_png"] = pcl[name]["best_vs_opencv_png"]
        out[f"wire.depth.sim.{name}.ratio"] = sim[name]["ratio"]
    dec = report["decode"]
    out["wire.decode.color_opencv_ms"] = dec["color_opencv"]["median_ms"]
    out["wire.decode.color_ms"] = dec["color_reused"]["median_ms"]
    out["wire.decode.color_fresh_over_reused"] = dec["color_fresh"]["median_ms"] / dec["color_reused"]["median_ms"]
    out["wire.decode.depth_ms"] = dec["depth_reused"]["median_ms"]
    out["wire.decode.depth_fresh_over_reused"] = dec["depth_fresh"]["median_ms"] / dec["depth_reused"]["median_ms"]
    out["wire.depth.sim.default.ratio"] = sim["default"]["ratio"]
    out["wire.depth.sim.default_cost_vs_opencv_png"] = sim["default"]["cost_vs_opencv_png"]
    out["wire.pair.pcl.color_ratio"] = pair["color_ratio"]
    out["wire.pair.pcl.ratio_raw_over_sent"] = pair["ratio_raw_over_sent"]
    for path in ("default", "previous"):
        for k in ("p50_ms", "p99_ms"):
            out[f"wire.latency.{path}.{k}"] = lat[path][k]
    out["wire.latency.default.pairs_per_sent"] = lat["default"]["pairs_per_sent"]
    for k in ("p50_ms", "p99_ms"):
        out[f"wire.latency.floor.{k}"] = lat["floor"][k]
    for part in ("transport", "handoff", "decode"):
        out[f"wire.latency.default.p99_{part}_ms"] = lat["default"]["breakdown"][part]["p99_ms"]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=2000, help="latency frames, both paths together (default 2000)")
    ap.add_argument("--fps", type=float, default=30.0, help="camera rate (default 30)")
    ap.add_argument("--rounds", type=int, default=15, help="interleaved timing rounds of the codec table (default 15)")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON here")
    args = ap.parse_args()

    color, depth, what = pcl_pair()
    load0 = os.getloadavg()[0]
    print(f"heeler wire benchmark — {what}, {color.shape[1]}x{color.shape[0]}; load average {load0:.1f} "
          f"on {os.cpu_count()} CPUs\n")
    codecs = variants()
    report: dict = {"depth": {}, "source": what}
    for label, image in (("pcl", depth), ("sim", sim_depth())):
        rows = depth_table(image, codecs, args.rounds)
        report["depth"][label] = rows
        print(f"depth codecs on the {label} frame ({args.rounds} interleaved rounds, medians); cost = "
              f"(encode + decode) ÷ OpenCV PNG level 1's")
        print(f"{'codec':<11}{'format':<30}{'bytes':>9}{'raw÷sent':>10}{'enc ms':>8}{'dec ms':>8}{'cost':>7}"
              f"{'best ms':>9}{'best cost':>10}")
        for name, r in rows.items():
            print(f"{name:<11}{r['format']:<30}{r['bytes']:>9,}{r['ratio']:>9.2f}x{r['encode_ms']:>8.2f}"
                  f"{r['decode_ms']:>8.2f}{r['cost_vs_opencv_png']:>7.2f}{r['best_ms']:>9.2f}"
                  f"{r['best_vs_opencv_png']:>10.2f}")
        print()
    dec = decode_table(color, depth, args.rounds * 3)
    report["decode"] = dec
    print(f"decoding the PCL pair's images ({args.rounds * 3} interleaved rounds): median / best ms")
    for name, r in dec.items():
        print(f"  {name:<14}{r['median_ms']:7.2f} /{r['best_ms']:6.2f}")
    print()
    pair = pair_figures(color, depth)
    report["pair"] = pair
    print(f"PCL pair, default codecs: colour {pair['color_ratio']:.1f}x, depth {pair['depth_ratio']:.1f}x, "
          f"both messages (CDR) raw ÷ sent {pair['ratio_raw_over_sent']:.1f}x\n")

    from tests.conftest import free_port  # a port nobody uses

    lat = latency(color, depth, frames=args.frames, fps=args.fps, port=free_port())
    report["latency"] = lat
    print(f"publish → decoded pair over loopback TCP, no shared memory, {args.fps:g} fps, {args.frames} frames "
          f"in blocks of {BLOCK}, the paths in turn:")
    print(f"{'path':<10}{'pairs':>7}{'sent':>7}{'p50 ms':>8}{'p99 ms':>8}{'mean ms':>9}")
    for name, r in lat.items():
        print(f"{name:<10}{r['pairs']:>7}{r['sent']:>7}{r['p50_ms']:>8.2f}{r['p99_ms']:>8.2f}{r['mean_ms']:>9.2f}")
    print("(floor: the same payloads to a bare Zenoh subscriber that only notes their arrival)")
    print("default path, the pair's later image: " + ", ".join(
        f"{part} p50 {b['p50_ms']:.2f} / p99 {b['p99_ms']:.2f} ms" for part, b in lat["default"]["breakdown"].items()))
    print("  (transport: its publish began → Zenoh's callback; handoff: → its subscription thread hands it to "
          "the bus; decode: → the pair is out)")
    report["load_avg"] = (load0 + os.getloadavg()[0]) / 2
    print(f"\nload average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")
    report["figures"] = flat_figures(report)
    if args.json:
        write_json(str(args.json), report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
