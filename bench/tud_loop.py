"""TUD-Stadtmitte in the loop: the packaged detector and tracker feeding the identifier on real street frames.

    python bench/tud_loop.py [--gt | --both] [--json OUT] [--set KEY=VALUE ...]

179 frames (640×480, no depth) of ten people walking, many in similar dark jackets, with MOT15 ground
truth (``../shared/data/tud_stadtmitte``). The per-frame loop is heeler's own: ``heeler track``'s
(:class:`workstation_side.track.loop.TrackLoop`, the workstation's perception stage fed frame by frame), so
``heeler track FOLDER --track ID@FRAME --gt gt.txt --fps 25`` reports what this bench reports for that person
(tests/test_track_cli.py). Detection does not depend on who is followed, so the detector runs once and each
person's pass replays its boxes; tracking and identification run in every pass.

The camera is the sequence's own (``calib.xml``, :func:`sequence_config`), as ``heeler track`` reads it.

Per ground-truth id: it is selected as the track that best overlaps its box at the first frame where some
track does (the operator's click), then from there on, over its visible frames (it is in the truth):

* **named** — the identifier's target is a track whose box shows this person (the truth box it overlaps
  most, at IoU ≥ ``MATCH_IOU``, is theirs);
* **someone else** — the identifier names a track whose box shows another person, or nobody (counted
  apart while they are out of view: ``wrong_unseen``);
* **ceiling** — some track given to the identifier shows this person: the frames it could be named in.

Goals (issue 16): named ≥ 0.8 of the ceiling frames, someone else ≤ 0.05 of the visible frames. ``--gt``
feeds the ground-truth boxes and ids instead of the detector and tracker (tests/test_identifier_tud.py's
setting; the ceiling is then every visible frame).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

if __package__ in (None, ""):  # python bench/tud_loop.py
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench.evaluation import MATCH_IOU, box_iou  # noqa: E402
from common.camera import CameraModel  # noqa: E402
from common.config import HeelerConfig, load_config  # noqa: E402

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "tud_stadtmitte"
FPS = 25.0            # TUD-Stadtmitte's frame rate (MOT15 seqinfo)
MIN_FRAMES = 30       # ids in view for fewer frames are listed but left out of the summary
GOAL_NAMED, GOAL_WRONG = 0.8, 0.05

#: Figures this bench reports with --both (bench/all.py checks them; README figures name these keys).
FIGURES = {f"tud_loop.{mode}.{key}": fmt for mode in ("detector", "gt") for key, fmt in (
    ("named_of_ceiling", "{:.3f}"), ("wrong_of_visible", "{:.3f}"), ("ceiling_of_visible", "{:.3f}"),
    ("named_out_of_view", "{:.0f}"))}

Frames = dict[int, tuple[np.ndarray, np.ndarray]]  # frame → (ids (N,), boxes (N, 4))


# -- the per-frame loop (public APIs only) ---------------------------------------------------------

class Detected(dict):
    """Frames of the tracks given to the identifier (frame → ids, boxes), with the detector's boxes of each frame."""

    def __init__(self, people: Frames, detections: Mapping[int, Any]) -> None:
        super().__init__(people)
        self.detections = detections


class Replayed:
    """A detector that gives back recorded detections, frame after frame."""

    def __init__(self, found: Iterable[Any]) -> None:
        self._next = iter(found)

    def detect(self, image: np.ndarray) -> Any:
        return next(self._next)


def follow(cfg: HeelerConfig, images: Mapping[int, np.ndarray], detections: Mapping[int, Any], choice: Any,
           fps: float = FPS) -> Iterator[Any]:
    """``heeler track``'s loop over the frames in order, the detector's boxes replayed: TrackedFrames."""
    from common.frames import CameraFrame
    from workstation_side.track.loop import TrackLoop
    from workstation_side.track.sources import InputFrame, stamp_of

    frames = sorted(images)
    loop = TrackLoop(cfg, choice, detector=Replayed(detections[f] for f in frames))
    return loop.run(InputFrame(f, CameraFrame(stamp_of(f, fps), f, images[f], None)) for f in frames)


def identify(cfg: HeelerConfig, images: Mapping[int, np.ndarray], people: Frames, *, start: int, track_id: int,
             fps: float = FPS) -> dict[int, int | None]:
    """Follow ``track_id`` selected at frame ``start``: the identifier's target track in every frame from there.

    Detected people go through ``heeler track``'s loop; ground-truth boxes and ids straight to the identifier."""
    from workstation_side.identifier import Observation, TargetIdentifier
    from workstation_side.perception.messages import has_target
    from workstation_side.track.loop import Choice

    if isinstance(people, Detected):
        return {t.number: int(t.target.track_id) if has_target(t.target) else None
                for t in follow(cfg, images, people.detections, Choice("track", start, track_id=track_id), fps)
                if t.number >= start}

    ident = TargetIdentifier(cfg.identifier, CameraModel.from_config(cfg.camera))
    named: dict[int, int | None] = {}
    for f in sorted(k for k in people if k >= start):
        ids, boxes = people[f]
        obs = Observation(images[f], None, ids, boxes, stamp_ns=_stamp(f, fps))
        verdict = ident.select(obs, track_id=track_id) if f == start else ident.update(obs)
        named[f] = verdict.target_track_id
    return named


# -- judging -------------------------------------------------------------------------------------------

@dataclass
class PersonResult:
    """One followed person: their frames from the selection, and the shares of the issue's goals."""

    person: int
    selected_frame: int | None
    visible: int        # frames they are in the truth, from the selection on
    ceiling: int        # ... in which some track shows them
    named: int          # ... in which the identifier's target shows them
    wrong: int          # ... in which it names a track showing someone else (or nobody)
    wrong_unseen: int   # frames after the selection in which they are not in view and someone is named

    @property
    def named_of_ceiling(self) -> float:
        return self.named / self.ceiling if self.ceiling else float("nan")

    @property
    def wrong_of_visible(self) -> float:
        return self.wrong / self.visible if self.visible else float("nan")

    @property
    def ceiling_of_visible(self) -> float:
        return self.ceiling / self.visible if self.visible else float("nan")


def shown(box: np.ndarray, truth: tuple[np.ndarray, np.ndarray]) -> int:
    """The truth id a box shows: the truth box it overlaps most, at IoU ≥ MATCH_IOU (-1: nobody)."""
    ids, boxes = truth
    if not len(ids):
        return -1
    iou = box_iou(np.asarray(box, dtype=np.float64), boxes)
    k = int(np.argmax(iou))
    return int(ids[k]) if iou[k] >= MATCH_IOU else -1


def follow_person(cfg: HeelerConfig, person: int, images: Mapping[int, np.ndarray], people: Frames,
                  truth: Frames) -> PersonResult:
    """Select ``person`` as the best-overlapping track at the first frame some track shows them; judge the rest."""
    frames = sorted(truth)
    shows = {f: [shown(b, truth[f]) for b in people.get(f, (np.zeros(0), np.zeros((0, 4))))[1]] for f in frames}
    start = track = None
    for f in frames:
        ids, boxes = truth[f]
        if person in ids.tolist() and person in shows[f]:
            mine = boxes[ids.tolist().index(person)]
            iou = box_iou(mine, people[f][1])
            start, track = f, int(people[f][0][int(np.argmax(iou))])
            break
    if start is None:
        return PersonResult(person, None, 0, 0, 0, 0, 0)
    named = identify(cfg, images, people, start=start, track_id=track)
    visible = ceiling = hits = wrong = wrong_unseen = 0
    for f in frames:
        if f < start:
            continue
        target = named.get(f)
        who = None
        if target is not None:
            ids, boxes = people[f]
            who = shown(boxes[ids.tolist().index(target)], truth[f])
        if person in truth[f][0].tolist():
            visible += 1
            ceiling += person in shows[f]
            hits += who == person
            wrong += who is not None and who != person
        else:
            wrong_unseen += who is not None
    return PersonResult(person, start, visible, ceiling, hits, wrong, wrong_unseen)


# -- the data --------------------------------------------------------------------------------------

def sequence_config(cfg: HeelerConfig, folder: Path = DATA) -> HeelerConfig:
    """``cfg`` with the camera that took the sequence, as ``heeler track FOLDER --fps 25`` reads it: the size,
    25 fps, and ``calib.xml``'s focal lengths, principal point, height and tilt
    (:mod:`workstation_side.track.calibration`). Without it every person would stand at the robot camera's
    distances: no depth here, so the floor positions come from the foot point and head top."""
    from workstation_side.track.sources import open_input

    return open_input(folder, fps=FPS).camera_config(cfg)


def load(folder: Path = DATA) -> tuple[dict[int, np.ndarray], Frames]:
    """The frames (BGR) and the ground truth of TUD-Stadtmitte."""
    import cv2

    from bench.mot_metrics import read_mot

    truth = read_mot(folder / "gt.txt")
    images = {}
    for f in sorted(truth):
        image = cv2.imread(str(folder / "frames" / f"{f:06d}.jpg"))
        if image is None:
            raise FileNotFoundError(folder / "frames" / f"{f:06d}.jpg")
        images[f] = image
    return images, truth


def detected_people(cfg: HeelerConfig, images: Mapping[int, np.ndarray]) -> Detected:
    """The packaged detector over every frame, and the tracks perception gives the identifier, in order."""
    from workstation_side.detection import make_detector

    detector = make_detector(cfg.detector)
    found = {f: detector.detect(images[f]) for f in sorted(images)}
    people = {t.number: (np.array([p.track_id for p in t.target.people], dtype=np.int64),
                         np.array([[p.u_min, p.v_min, p.u_max, p.v_max] for p in t.target.people],
                                  dtype=np.float64).reshape(-1, 4))
              for t in follow(cfg, images, found, None)}
    return Detected(people, found)


def _stamp(frame: int, fps: float = FPS) -> int:
    return round(frame * 1e9 / fps)


def evaluate(cfg: HeelerConfig, images: Mapping[int, np.ndarray], truth: Frames, *, gt: bool = False,
             persons: Iterable[int] | None = None, people: Frames | None = None) -> list[PersonResult]:
    """Every person (or ``persons``) followed; ``people`` are the tracks already computed, if they are."""
    if people is None:
        people = truth if gt else detected_people(cfg, images)
    ids = sorted({int(i) for ids, _ in truth.values() for i in ids}) if persons is None else list(persons)
    return [follow_person(cfg, p, images, people, truth) for p in ids]


def tracks_score(people: Frames, truth: Frames) -> dict[str, float]:
    """CLEAR-MOT switches, MOTA and IDF1 of the tracks perception gives the identifier (confirmed, seen)."""
    from bench.mot_metrics import tracking_score

    score = tracking_score(truth, dict(people))
    return {k: getattr(score, k) for k in ("id_switches", "idf1", "idp", "idr", "mota")}


def summarise(results: Sequence[PersonResult], truth: Frames) -> dict:
    """Pooled and per-id shares over the ids in view for at least MIN_FRAMES frames."""
    counts: dict[int, int] = {}
    for ids, _ in truth.values():
        for i in ids.tolist():
            counts[i] = counts.get(i, 0) + 1
    use = [r for r in results if counts.get(r.person, 0) >= MIN_FRAMES and r.selected_frame is not None]
    vis, ceil = sum(r.visible for r in use), sum(r.ceiling for r in use)
    named, wrong = sum(r.named for r in use), sum(r.wrong for r in use)
    return {"ids": [r.person for r in use], "named_of_ceiling": named / ceil if ceil else None,
            "wrong_of_visible": wrong / vis if vis else None, "ceiling_of_visible": ceil / vis if vis else None,
            "named_out_of_view": sum(r.wrong_unseen for r in use),
            "min_named_of_ceiling": min((r.named_of_ceiling for r in use), default=None),
            "max_wrong_of_visible": max((r.wrong_of_visible for r in use), default=None),
            "goal_named_of_ceiling": GOAL_NAMED, "goal_wrong_of_visible": GOAL_WRONG,
            "frames_in_view": {str(k): v for k, v in sorted(counts.items())}}


def table(results: Sequence[PersonResult], truth: Frames) -> str:
    s = summarise(results, truth)
    head = f"{'id':>4}{'selected':>10}{'visible':>9}{'ceiling':>9}{'named':>7}{'wrong':>7}" \
           f"{'named/ceiling':>15}{'wrong/visible':>15}{'named, out of view':>20}"
    lines = [head, "-" * len(head)]
    for r in results:
        mark = "" if r.person in s["ids"] else "  (fewer than 30 frames in view: not in the summary)"
        sel = "-" if r.selected_frame is None else str(r.selected_frame)
        lines.append(f"{r.person:>4}{sel:>10}{r.visible:>9}{r.ceiling:>9}{r.named:>7}{r.wrong:>7}"
                     f"{r.named_of_ceiling:>15.3f}{r.wrong_of_visible:>15.3f}{r.wrong_unseen:>20}{mark}")
    lines.append(f"pooled over {len(s['ids'])} ids: named {s['named_of_ceiling']:.3f} of the ceiling frames "
                 f"(goal ≥ {GOAL_NAMED}), someone else {s['wrong_of_visible']:.3f} of the visible frames "
                 f"(goal ≤ {GOAL_WRONG}); ceiling {s['ceiling_of_visible']:.3f} of the visible frames; "
                 f"someone named in {s['named_out_of_view']} frames with the target out of view")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gt", action="store_true", help="ground-truth boxes and ids instead of the detector and tracker")
    ap.add_argument("--both", action="store_true", help="the detector and tracker, then the ground-truth boxes")
    ap.add_argument("--data", type=Path, default=DATA, help=f"the sequence folder (default {DATA})")
    ap.add_argument("--json", metavar="OUT", help="write the per-id results, the summaries and the figures as JSON")
    ap.add_argument("--config", metavar="FILE", help="base TOML configuration")
    ap.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides")
    args = ap.parse_args(argv)
    if not (args.data / "gt.txt").is_file():
        print(f"TUD-Stadtmitte not found at {args.data} (provide ../shared/data or --data)", file=sys.stderr)
        return 2
    cfg = sequence_config(load_config(args.config, overrides=args.overrides), args.data)
    images, truth = load(args.data)
    doc: dict[str, Any] = {"command": " ".join(sys.argv), "figures": {}}
    for gt in ((False, True) if args.both else (args.gt,)):
        mode = "gt" if gt else "detector"
        people = truth if gt else detected_people(cfg, images)
        results = evaluate(cfg, images, truth, people=people)
        source = "ground-truth boxes" if gt else f"detector {cfg.detector.kind} + tracker {cfg.tracker.kind}"
        print(f"\nTUD-Stadtmitte in the loop ({source}), {len(images)} frames")
        print(table(results, truth))
        s = summarise(results, truth)
        if not gt:
            s["tracks"] = tracks_score(people, truth)
            print(f"the tracks given to the identifier: {s['tracks']['id_switches']} ID switches, "
                  f"IDF1 {s['tracks']['idf1']:.3f}, IDP {s['tracks']['idp']:.3f}, IDR {s['tracks']['idr']:.3f}, "
                  f"MOTA {s['tracks']['mota']:.3f}")
        doc[mode] = {"source": source, "persons": [asdict(r) for r in results], "summary": s}
        doc["figures"].update({f"tud_loop.{mode}.{k}": s[k] for k in
                               ("named_of_ceiling", "wrong_of_visible", "ceiling_of_visible", "named_out_of_view")})
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
