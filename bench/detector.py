"""Detector and perception benchmark: threads and spinning, perception ÷ detector, int8, TUD accuracy.

    python bench/detector.py [--frames 60] [--rounds 5] [--no-eval] [--json OUT]
    python bench/detector.py --perception-only [--perception-frames 60] [--set tracker.kind="image"]

1. Timing: the packaged SSDLite model on real 640 x 480 street frames (TUD-Stadtmitte when
   ../shared/data is there, else the PCL corridor image or a synthetic frame), preprocessing,
   onnxruntime inference and numpy postprocessing timed separately, at 1 and 2 intra-op threads
   with onnxruntime's spinning on and off: four settings alternating round by round so all see
   the same machine load; wall ms and the process's CPU ms (all threads) per frame.
2. Perception ÷ detector on the real PCL RGB-D pair (5 people), with the default configuration:
   one perception frame (decode both images, detect, track, identify a selected target) against
   the detector alone on the decoded colour image, interleaved; then perception as the
   workstation runs it (the pair published at 30 fps by another process over Zenoh, decoded on the
   subscription threads while the previous frame is detected), its wall and CPU seconds per frame
   ÷ the detector's.
3. int8 (models/ssdlite_person_int8.onnx, tools/quantize_detector.py) beside the float model:
   inference time, and TUD precision/recall on all 179 frames and on the 134 the calibration
   never saw.
4. Accuracy: precision/recall at IoU 0.5 over the 179 frames, and the tracker's ID switches /
   IDF1 on degraded ground truth and on the detector's own boxes.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench._report import write_json  # noqa: E402
from common import keys  # noqa: E402
from common import messages as m  # noqa: E402
from common.codecs import ImageCodec  # noqa: E402
from common.config import load_config  # noqa: E402
from common.config.perception import INT8_MODEL, DetectorSection, TrackerSection  # noqa: E402
from common.frames import FramePairer  # noqa: E402
from workstation_side.detection import make_detector  # noqa: E402
from workstation_side.tracking import Tracker  # noqa: E402
from bench.mot_metrics import (  # noqa: E402
    degrade, detection_score, read_mot, track_sequence, tracking_score)

DATA = Path(os.environ.get("HEELER_DATA", REPO.parent / "shared" / "data"))
TUD = DATA / "tud_stadtmitte"
TUD_FRAMES = range(1, 180)
PCL = DATA / "pcl_five_people"
SETTINGS = ((1, False), (1, True), (2, False), (2, True))  # (threads, spinning)

#: Figures this bench reports (bench/all.py checks them; README figures name these keys).
FIGURES = {
    **{f"detector.t{n}_{'spin' if spin else 'nospin'}.{k}": "{:.1f} ms"
       for n, spin in SETTINGS for k in ("wall_ms", "cpu_ms", "infer_ms")},
    "detector.perception_over_detector": "{:.2f}",
    "detector.perception.frame_ms": "{:.1f} ms",
    "detector.perception.detector_ms": "{:.1f} ms",
    "detector.perception.decode_ms": "{:.2f} ms",
    "detector.perception.track_ms": "{:.2f} ms",
    "detector.perception.identify_ms": "{:.2f} ms",
    "detector.perception.cpu_over_detector_cpu": "{:.2f}",
    "detector.overlapped.perception_over_detector": "{:.2f}",
    "detector.overlapped.cpu_over_detector_cpu": "{:.2f}",
    "detector.overlapped.frame_ms": "{:.1f} ms",
    "detector.overlapped.latency_ms": "{:.1f} ms",
    "detector.live.perception_over_detector": "{:.2f}",
    "detector.live.cpu_over_detector_cpu": "{:.2f}",
    "detector.live.frame_ms": "{:.1f} ms",
    "detector.live.latency_ms": "{:.1f} ms",
    **{f"detector.live.{'inline' if load_config(None).detector.overlap else 'overlap'}.{k}": fmt
       for k, fmt in (("perception_over_detector", "{:.2f}"), ("cpu_over_detector_cpu", "{:.2f}"),
                      ("frame_ms", "{:.1f} ms"), ("latency_ms", "{:.1f} ms"))},
    "detector.int8.infer_over_float": "{:.2f}",
    "detector.int8.recall_drop": "{:.3f}",
    "detector.int8.recall_drop_held_out": "{:.3f}",
    "detector.tud.precision": "{:.3f}",
    "detector.tud.recall": "{:.3f}",
    "detector.tracker.idf1": "{:.3f}",
    "detector.tracker.id_switches": "{:.0f}",
    "detector.load_avg": "{:.1f}",
}


def load_frames(count: int) -> tuple[list[np.ndarray], str]:
    if (TUD / "frames").is_dir():
        return [cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg")) for f in range(1, count + 1)], "TUD-Stadtmitte"
    corridor = DATA / "pcl_five_people" / "rgb.png"
    if corridor.is_file():
        return [cv2.imread(str(corridor))] * count, "pcl_five_people (one frame repeated)"
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(count)], "synthetic noise"


def time_stages(detector, frames: list[np.ndarray]) -> np.ndarray:
    """(frames, 5) seconds: preprocess, infer, postprocess wall; whole-frame wall and process CPU."""
    out = np.zeros((len(frames), 5))
    for i, image in enumerate(frames):
        c0, t0 = time.process_time(), time.perf_counter()
        tensor, geometry = detector.preprocess(image)
        t1 = time.perf_counter()
        raw = detector.infer(tensor)
        t2 = time.perf_counter()
        detector.postprocess(raw, geometry)
        t3 = time.perf_counter()
        out[i] = (t1 - t0, t2 - t1, t3 - t2, t3 - t0, time.process_time() - c0)
    return out


def bench_timing(frames: list[np.ndarray], rounds: int) -> dict:
    """The four (threads, spinning) settings, alternating round by round; medians in ms."""
    detectors = {s: make_detector(DetectorSection(threads=s[0], spinning=s[1])) for s in SETTINGS}
    for det in detectors.values():
        time_stages(det, frames[:5])                     # warm-up
    samples: dict[tuple, list[np.ndarray]] = {s: [] for s in SETTINGS}
    for _ in range(rounds):
        for s, det in detectors.items():
            samples[s].append(time_stages(det, frames))
    print(f"{'threads':>7} {'spinning':>8} {'pre ms':>7} {'infer ms':>9} {'post ms':>8} {'wall ms':>8} "
          f"{'CPU ms':>7} {'CPU÷wall':>8}")
    figures = {}
    for (n, spin), runs in samples.items():
        ms = np.median(np.concatenate(runs), axis=0) * 1e3
        print(f"{n:>7} {'on' if spin else 'off':>8} {ms[0]:7.2f} {ms[1]:9.2f} {ms[2]:8.2f} {ms[3]:8.2f} "
              f"{ms[4]:7.2f} {ms[4] / ms[3]:8.2f}")
        name = f"detector.t{n}_{'spin' if spin else 'nospin'}"
        figures.update({f"{name}.wall_ms": ms[3], f"{name}.cpu_ms": ms[4], f"{name}.infer_ms": ms[1]})
    print(f"(medians over {rounds} x {len(frames)} frames per setting)")
    return figures


def bench_perception(rounds: int, overrides: tuple[str, ...] = ()) -> dict:
    """One perception frame (decode + detect + track + identify) ÷ the detector alone, on the PCL pair;
    ``overrides`` (``KEY=VALUE``) change the configuration (e.g. ``tracker.kind="image"``)."""
    from workstation_side.perception.stage import PerceptionStage

    if not (PCL / "rgb.png").is_file():
        print("\n(no perception figures: the PCL pair is not in ../shared/data)")
        return {}
    cfg = load_config(None, overrides=['perception.auto_select="nearest"', *overrides])
    color = cv2.imread(str(PCL / "rgb.png"))
    depth = cv2.imread(str(PCL / "depth_mm.png"), cv2.IMREAD_UNCHANGED)
    codec = ImageCodec.from_config(cfg.codecs)
    jpeg, depth_bytes, fmt = codec.encode_color(color), codec.encode_depth(depth), codec.depth_format_string()
    decoded = ImageCodec.color_from_message(m.compressed_image(1, "cam", "jpeg", jpeg))
    stage = PerceptionStage(cfg)
    pairer = FramePairer(shape=(cfg.camera.height, cfg.camera.width))
    period = int(1e9 / cfg.camera.fps)
    frame_no = 0

    def perception_frame() -> tuple[float, float]:
        nonlocal frame_no
        frame_no += 1
        stamp = 1_000_000_000 + frame_no * period
        t0 = time.perf_counter()
        pairer.handle(keys.DEPTH, m.compressed_image(stamp, "cam", fmt, depth_bytes), stamp)
        (topic, frame), = pairer.handle(keys.COLOR, m.compressed_image(stamp, "cam", "jpeg", jpeg), stamp)
        t1 = time.perf_counter()
        stage.handle(topic, frame, stamp)
        return time.perf_counter() - t0, t1 - t0

    for _ in range(cfg.perception.auto_select_frames + 5):   # tracks confirmed, the target selected
        perception_frame()
    spent = {"track": 0.0, "identify": 0.0}  # wall s in the tracker's and the identifier's update so far
    for part, owner in (("track", stage.tracker), ("identify", stage.identifier)):
        owner.update = _timed_into(spent, part, owner.update)
    frame_s, decode_s, alone_s, cpu_s, alone_cpu_s, track_s, identify_s = [], [], [], [], [], [], []
    for _ in range(rounds):
        c0, before = time.process_time(), dict(spent)
        f, d = perception_frame()
        cpu_s.append(time.process_time() - c0)
        track_s.append(spent["track"] - before["track"])
        identify_s.append(spent["identify"] - before["identify"])
        frame_s.append(f)
        decode_s.append(d)
        c0, t0 = time.process_time(), time.perf_counter()
        stage.detector.detect(decoded)
        alone_s.append(time.perf_counter() - t0)
        alone_cpu_s.append(time.process_time() - c0)
    state = stage.last.verdict.state if stage.last else "none"
    fr, al, de, cpu, alone_cpu = (float(np.median(v)) * 1e3 for v in (frame_s, alone_s, decode_s, cpu_s, alone_cpu_s))
    print(f"\nperception on the PCL pair ({len(stage.last.boxes) if stage.last else 0} people, identifier "
          f"{state}, detector threads {cfg.detector.threads}, spinning {'on' if cfg.detector.spinning else 'off'}; "
          f"{rounds} interleaved frames, medians):")
    track, identify = (float(np.median(v)) * 1e3 for v in (track_s, identify_s))
    print(f"  perception frame {fr:.1f} ms (decode {de:.2f} ms), detector alone {al:.1f} ms: "
          f"perception ÷ detector {fr / al:.2f}; process CPU per frame {cpu:.1f} ms vs {alone_cpu:.1f} ms "
          f"({cpu / alone_cpu:.2f}); of a frame, the tracker's update {track:.2f} ms and the identifier's "
          f"{identify:.2f} ms (wall, medians)")
    figures = {"detector.perception_over_detector": fr / al, "detector.perception.frame_ms": fr,
               "detector.perception.detector_ms": al, "detector.perception.decode_ms": de,
               "detector.perception.cpu_over_detector_cpu": cpu / alone_cpu,
               "detector.perception.track_ms": track, "detector.perception.identify_ms": identify}
    stage.close()
    overlapped = load_config(None, overrides=['perception.auto_select="nearest"', *overrides, "detector.overlap=true"])
    figures.update(bench_overlapped(overlapped, rounds, jpeg, depth_bytes, fmt, decoded))
    return figures


def bench_overlapped(cfg, frames: int, jpeg: bytes, depth_bytes: bytes, fmt: str, decoded: np.ndarray,
                     blocks: int = 4) -> dict:
    """Perception as it runs live (``detector.overlap``), fed the PCL pair as fast as it takes frames,
    ÷ the detector alone; blocks of each alternate. This thread decodes the next pair (the FramePairer,
    as a subscription thread would) while the stage's threads detect one frame and track and identify
    the one before; a frame is offered once the detector has taken the last one, so none is skipped.
    Figures: wall and process CPU per frame out, and each frame's latency inside perception."""
    from workstation_side.perception.stage import PerceptionStage

    stage = PerceptionStage(cfg)
    stage.live(lambda topic, msg: None)
    pairer = FramePairer(shape=(cfg.camera.height, cfg.camera.width))
    period = int(1e9 / cfg.camera.fps)
    ov = stage.overlap
    assert ov is not None
    fed = 0

    def feed(n: int) -> None:
        nonlocal fed
        for _ in range(n):
            fed += 1
            stamp = 1_000_000_000 + fed * period
            pairer.handle(keys.DEPTH, m.compressed_image(stamp, "cam", fmt, depth_bytes), stamp)
            (_topic, frame), = pairer.handle(keys.COLOR, m.compressed_image(stamp, "cam", "jpeg", jpeg), stamp)
            ov.wait_ready()
            ov.offer(frame)
        while ov.finished < fed:
            time.sleep(0.0005)

    feed(cfg.perception.auto_select_frames + 5)            # tracks confirmed, the target selected
    per_block = max(frames // blocks, 5)
    spent = {"over": [0.0, 0.0, 0], "alone": [0.0, 0.0, 0]}  # wall s, CPU s, frames
    lat0 = stage.timing.wall_s
    lat_frames0 = stage.timing.frames
    for _ in range(blocks):
        c0, t0 = time.process_time(), time.perf_counter()
        feed(per_block)
        s_ = spent["over"]
        s_[0] += time.perf_counter() - t0
        s_[1] += time.process_time() - c0
        s_[2] += per_block
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(per_block):
            stage.detector.detect(decoded)
        s_ = spent["alone"]
        s_[0] += time.perf_counter() - t0
        s_[1] += time.process_time() - c0
        s_[2] += per_block
    latency = (stage.timing.wall_s - lat0) / max(stage.timing.frames - lat_frames0, 1)
    stage.close()
    (ow, oc, n), (aw, ac, _n) = spent["over"], spent["alone"]
    print(f"  overlapped (detector.overlap = true, as it runs live): {1e3 * ow / n:.1f} ms a frame out vs the detector alone "
          f"{1e3 * aw / n:.1f} ms: perception ÷ detector {ow / aw:.2f}; process CPU {1e3 * oc / n:.1f} vs "
          f"{1e3 * ac / n:.1f} ms ({oc / ac:.2f}); a frame's latency in perception {1e3 * latency:.1f} ms "
          f"({blocks} alternating blocks of {per_block} frames; {ov.skipped} skipped)")
    return {"detector.overlapped.perception_over_detector": ow / aw,
            "detector.overlapped.cpu_over_detector_cpu": oc / ac,
            "detector.overlapped.frame_ms": 1e3 * ow / n, "detector.overlapped.latency_ms": 1e3 * latency}


def _timed_into(spent: dict[str, float], key: str, fn):
    """``fn`` adding its wall seconds to ``spent[key]``: where a perception frame's time goes."""
    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[key] += time.perf_counter() - t0
    return timed


#: The live paths measured side by side: name → overrides of the default configuration.
LIVE_PATHS = {"overlap": ("detector.overlap=true",), "inline": ("detector.overlap=false",),
              "overlap_t1": ("detector.overlap=true", "detector.threads=1"),
              "inline_t1": ("detector.overlap=false", "detector.threads=1")}


def _camera(port: int, fps: float, names: list[str], which, stop) -> None:
    """Another process: the PCL pair published at ``fps`` to the namespace ``names[which.value]``
    (nothing while it is -1)."""
    from common.transport import Wire

    cfg = load_config(None, overrides=[f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]', "zenoh.shared_memory=false"])
    codec = ImageCodec.from_config(cfg.codecs)
    color = cv2.imread(str(PCL / "rgb.png"))
    depth = cv2.imread(str(PCL / "depth_mm.png"), cv2.IMREAD_UNCHANGED)
    jpeg, depth_bytes, fmt = codec.encode_color(color), codec.encode_depth(depth), codec.depth_format_string()
    wire = Wire.open(cfg, "robot", namespace=names[0])
    wires = {i: wire if i == 0 else wire.sharing(name) for i, name in enumerate(names)}
    period, i = 1.0 / fps, 0
    next_t = time.monotonic()
    while not stop.is_set():
        w = wires.get(which.value)
        if w is None:
            stop.wait(0.05)
            next_t = time.monotonic()
            continue
        stamp = m.now_ns()
        w.publish(keys.COLOR, m.compressed_image(stamp, "cam", "jpeg", jpeg), frame=i)
        w.publish(keys.DEPTH, m.compressed_image(stamp, "cam", fmt, depth_bytes), frame=i)
        i += 1
        next_t += period
        stop.wait(max(next_t - time.monotonic(), 0.0))
    wire.close()


def bench_perception_live(seconds: float, rounds: int, fps: float = 60.0,
                          paths: tuple[str, ...] = ("overlap", "inline")) -> dict:
    """Perception as the workstation runs it, ÷ the detector alone: overlapped and inline, side by side.

    Another process publishes the PCL pair over Zenoh on loopback at ``fps`` — faster than perception
    can take it, so frames per second measure perception, not the camera (at 30 fps a 22 ms detector
    could never show better than 33 ms a frame). This one runs the workstation's path twice, on two
    namespaces (``paths``, of LIVE_PATHS): CDR decoding on Zenoh's thread, latest-only subscriptions drained by a thread per
    stream, the bus, the concurrent FramePairer, the perception stage with ``detector.overlap`` on and
    off. The camera feeds one at a time, alternating windows of ``seconds``; between rounds the
    detector alone runs on the decoded colour image with the camera paused. Figures: wall seconds per
    perception frame (the rate frames come out), this process's CPU seconds per frame, and the median
    latency inside perception (start of detection → outputs published).
    """
    import multiprocessing as mp

    from common.stage import Bus
    from common.transport import Wire
    from tests.conftest import free_port
    from workstation_side.perception.stage import PerceptionStage

    if not (PCL / "rgb.png").is_file():
        return {}
    port = free_port()
    cfg = load_config(None, overrides=['perception.auto_select="nearest"', "zenoh.shared_memory=false",
                                       f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]'])
    ctx = mp.get_context("spawn")
    which, stop = ctx.Value("i", -1), ctx.Event()
    camera = ctx.Process(target=_camera, args=(port, fps, list(paths), which, stop), daemon=True)
    camera.start()
    wire = Wire.open(cfg, "workstation", namespace=paths[0])
    stages = {}
    for name in paths:
        bus = Bus(wire if name == paths[0] else wire.sharing(name))
        bus.add(FramePairer(tolerance_s=cfg.streams.pair_tolerance_s, window=cfg.streams.pair_window,
                            shape=(cfg.camera.height, cfg.camera.width)))
        stages[name] = bus.add(PerceptionStage(load_config(None, overrides=[
            'perception.auto_select="nearest"', *LIVE_PATHS[name]])))
        bus.connect()
        assert (stages[name].overlap is not None) == name.startswith("overlap"), name  # the bus made it live
    decoded = cv2.imread(str(PCL / "rgb.png"))
    totals = {k: {"wall": 0.0, "cpu": 0.0, "frames": 0, "latency": 0.0} for k in (*paths, "alone")}
    try:
        for i, name in enumerate(paths):                  # connected, tracks confirmed, the target selected
            which.value = i
            deadline = time.monotonic() + 60
            while stages[name].identifier.state_name == "waiting" and time.monotonic() < deadline:
                time.sleep(0.2)
        for r in range(rounds):
            for i, name in (list(enumerate(paths)) if r % 2 == 0 else list(enumerate(paths))[::-1]):
                stage, d = stages[name], totals[name]
                which.value = i
                time.sleep(0.5)                              # the other path's frames in flight finish
                f0, lat0 = stage.timing.frames, stage.timing.wall_s
                c0, t0 = time.process_time(), time.perf_counter()
                time.sleep(seconds)
                d["frames"] += stage.timing.frames - f0
                d["latency"] += stage.timing.wall_s - lat0
                d["wall"] += time.perf_counter() - t0
                d["cpu"] += time.process_time() - c0
            which.value = -1
            time.sleep(0.5)
            d = totals["alone"]
            c0, t0 = time.process_time(), time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                stages[paths[0]].detector.detect(decoded)
                d["frames"] += 1
            d["wall"] += time.perf_counter() - t0
            d["cpu"] += time.process_time() - c0
    finally:
        stop.set()
        camera.join(timeout=10)
        for stage in stages.values():
            stage.close()
        wire.close()
    per = {k: (d["wall"] / max(d["frames"], 1), d["cpu"] / max(d["frames"], 1), d["latency"] / max(d["frames"], 1))
           for k, d in totals.items()}
    alone_wall, alone_cpu = per["alone"][0], per["alone"][1]
    print(f"\nperception live on the PCL pair, {fps:g} fps from another process over Zenoh (faster than it can take), "
          f"{rounds} alternating windows of {seconds:g} s; detector alone {1e3 * alone_wall:.1f} ms wall, "
          f"{1e3 * alone_cpu:.1f} ms CPU a frame:")
    print(f"{'path':>10} {'frames':>7} {'ms/frame':>9} {'÷ det':>6} {'CPU ms':>7} {'÷ det':>6} {'latency ms':>11}")
    for name in paths:
        w, c, lat = per[name]
        print(f"{name:>10} {totals[name]['frames']:>7} {1e3 * w:9.1f} {w / alone_wall:6.2f} {1e3 * c:7.1f} "
              f"{c / alone_cpu:6.2f} {1e3 * lat:11.1f}")
    if set(paths) != {"overlap", "inline"}:
        return {}
    default, other = ("overlap", "inline") if load_config(None).detector.overlap else ("inline", "overlap")
    out = {}
    for prefix, name in (("detector.live", default), (f"detector.live.{other}", other)):
        w, c, lat = per[name]
        out.update({f"{prefix}.perception_over_detector": w / alone_wall, f"{prefix}.cpu_over_detector_cpu": c / alone_cpu,
                    f"{prefix}.frame_ms": 1e3 * w, f"{prefix}.latency_ms": 1e3 * lat})
    return out


def bench_int8(rounds: int) -> dict:
    """The int8 model beside the float one: inference time (interleaved) and TUD precision/recall."""
    if not INT8_MODEL.is_file() or not (TUD / "gt.txt").is_file():
        print(f"\n(no int8 figures: {INT8_MODEL.name} or TUD-Stadtmitte missing)")
        return {}
    from tools.quantize_detector import CALIBRATION_TUD

    models = {"float": make_detector(DetectorSection()), "int8": make_detector(DetectorSection(model=INT8_MODEL))}
    truth = read_mot(TUD / "gt.txt")
    images = {f: cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg")) for f in TUD_FRAMES}
    found: dict[str, dict] = {k: {} for k in models}
    infer: dict[str, list[float]] = {k: [] for k in models}
    for f, img in images.items():
        for name, det in models.items():
            tensor, geometry = det.preprocess(img)
            t0 = time.perf_counter()
            raw = det.infer(tensor)
            infer[name].append(time.perf_counter() - t0)
            found[name][f] = det.postprocess(raw, geometry)
    held = [f for f in TUD_FRAMES if f not in set(CALIBRATION_TUD)]
    scores = {}
    print(f"\nint8 beside float ({DetectorSection().threads} threads; TUD-Stadtmitte, IoU 0.5, threshold "
          f"{DetectorSection().score_threshold}):")
    print(f"{'model':>6} {'infer ms':>9} {'P all':>6} {'R all':>6} {'P held-out':>10} {'R held-out':>10}")
    for name in models:
        s = detection_score(truth, {f: d.boxes for f, d in found[name].items()})
        h = detection_score({f: truth[f] for f in held}, {f: found[name][f].boxes for f in held})
        scores[name] = (s, h, float(np.median(infer[name])) * 1e3)
        print(f"{name:>6} {scores[name][2]:9.2f} {s.precision:6.3f} {s.recall:6.3f} {h.precision:10.3f} {h.recall:10.3f}")
    return {"detector.int8.infer_over_float": scores["int8"][2] / scores["float"][2],
            "detector.int8.recall_drop": scores["float"][0].recall - scores["int8"][0].recall,
            "detector.int8.recall_drop_held_out": scores["float"][1].recall - scores["int8"][1].recall}


def bench_tracker(found: dict) -> None:
    tracker = Tracker(TrackerSection())
    t0 = time.perf_counter()
    for f in TUD_FRAMES:
        tracker.update(found[f])
    per_frame = (time.perf_counter() - t0) / len(TUD_FRAMES) * 1e3
    mean_dets = statistics.mean(len(found[f]) for f in TUD_FRAMES)
    print(f"tracker update: {per_frame:.3f} ms/frame at {mean_dets:.1f} detections/frame")


def bench_accuracy() -> dict:
    truth = read_mot(TUD / "gt.txt")
    low = make_detector(DetectorSection(score_threshold=0.05))
    raw = {f: low.detect(cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg"))) for f in TUD_FRAMES}
    default = DetectorSection().score_threshold
    print(f"\ndetector on TUD-Stadtmitte, {len(TUD_FRAMES)} frames, {sum(len(truth[f][0]) for f in truth)} "
          f"truth boxes, IoU 0.5 (default threshold {default}):")
    print(f"{'threshold':>9} {'precision':>9} {'recall':>7} {'TP':>5} {'FP':>5} {'FN':>5}")
    for th in (0.2, 0.3, 0.4, 0.5, 0.6):
        s = detection_score(truth, {f: d.boxes[d.scores >= th] for f, d in raw.items()})
        mark = "  <- default" if th == default else ""
        print(f"{th:9.1f} {s.precision:9.3f} {s.recall:7.3f} {s.true_positives:5d} {s.false_positives:5d} "
              f"{s.false_negatives:5d}{mark}")
    detector = make_detector(DetectorSection())
    found = {f: detector.detect(cv2.imread(str(TUD / "frames" / f"{f:06d}.jpg"))) for f in TUD_FRAMES}
    at_default = detection_score(truth, {f: d.boxes for f, d in found.items()})
    figures = {"detector.tud.precision": at_default.precision, "detector.tud.recall": at_default.recall}
    print("\ntracker (defaults) on TUD-Stadtmitte:")
    print(f"{'input':>38} {'ID sw':>6} {'IDF1':>6} {'IDP':>6} {'IDR':>6} {'MOTA':>6}")
    rows = [(f"truth, 10% dropped, 5% jitter, seed {s}", degrade(truth, drop=0.1, jitter=0.05, seed=s))
            for s in range(3)]
    rows.append(("detector boxes", found))
    for name, seen in rows:
        s = tracking_score(truth, track_sequence(Tracker(TrackerSection()), seen, TUD_FRAMES))
        print(f"{name:>38} {s.id_switches:6d} {s.idf1:6.3f} {s.idp:6.3f} {s.idr:6.3f} {s.mota:6.3f}")
    figures.update({"detector.tracker.idf1": s.idf1, "detector.tracker.id_switches": s.id_switches})
    bench_tracker(found)
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="frames per timing round")
    parser.add_argument("--rounds", type=int, default=5, help="timing rounds per setting")
    parser.add_argument("--perception-frames", type=int, default=60, help="interleaved perception/detector frames")
    parser.add_argument("--live-seconds", type=float, default=5.0, help="seconds per live perception window")
    parser.add_argument("--live-fps", type=float, default=60.0,
                        help="camera rate of the live windows; above what perception takes (default 60)")
    parser.add_argument("--live-only", action="store_true", help="only the live perception A/B (2.)")
    parser.add_argument("--live-paths", default="overlap,inline",
                        help=f"live paths side by side, of {', '.join(LIVE_PATHS)} (default overlap,inline)")
    parser.add_argument("--no-eval", action="store_true", help="timing only")
    parser.add_argument("--json", type=Path, help="also write the figures as JSON here")
    parser.add_argument("--perception-only", action="store_true", help="only the serial perception frame (2.)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a setting for the serial perception frame (repeatable)")
    args = parser.parse_args()
    if args.live_only:
        figures = bench_perception_live(args.live_seconds, args.rounds, args.live_fps,
                                        tuple(args.live_paths.split(",")))
        if args.json:
            write_json(str(args.json), {"figures": figures})
        return 0
    if args.perception_only:
        figures = bench_perception(args.perception_frames, tuple(args.set))
        if args.json:
            write_json(str(args.json), {"figures": figures})
        return 0
    frames, source = load_frames(args.frames)
    load0 = os.getloadavg()[0]
    print(f"SSDLite person detector, {frames[0].shape[1]}x{frames[0].shape[0]} frames from {source}, "
          f"{os.cpu_count()} CPUs, load average {load0:.1f}")
    figures = bench_timing(frames, args.rounds)
    figures.update(bench_perception(args.perception_frames, tuple(args.set)))
    figures.update(bench_perception_live(args.live_seconds, args.rounds, args.live_fps))
    if not args.no_eval:
        figures.update(bench_int8(args.rounds))
        if (TUD / "gt.txt").is_file():
            figures.update(bench_accuracy())
        else:
            print(f"\n(no accuracy figures: {TUD} not found; set HEELER_DATA)")
    figures["detector.load_avg"] = (load0 + os.getloadavg()[0]) / 2
    print(f"\nload average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")
    if args.json:
        write_json(str(args.json), {"figures": figures})
    return 0


if __name__ == "__main__":
    sys.exit(main())
