"""Ground truth for ``heeler track --gt``: who is where in each frame, and how often the target was named.

Two formats are read: MOTChallenge text (``gt.txt``: ``frame,id,left,top,width,height[,conf,x,y,z]``,
1-based pixels, frame 1 = the first image) and CVML XML (the PETS 2009 / TUD annotations:
``<frame number=N><objectlist><object id=I><box xc yc w h/>``, box centre and size in pixels). A frame
missing from the file has nobody in view. Frames are numbered as the input's: 1 is its first frame; a
CVML file counts from its own first frame number unless ``first`` says which number the input starts at.

The judge reads nothing but the TargetStates ``heeler track`` wrote: the target's box and the boxes of
every person the identifier was given. A box *shows* the truth person it overlaps most, at IoU ≥
``match_iou`` (else nobody). The followed person is whom the target's box shows where the identifier
first names a target (the selection).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from common.errors import HeelerError
from workstation_side.detection.boxes import iou_matrix
from workstation_side.perception.messages import has_target

Truth = dict[int, tuple[np.ndarray, np.ndarray]]  # input frame (1-based) → ids (N,), boxes (N, 4) u/v min/max
MATCH_IOU = 0.3  # a box shows a person when it overlaps their truth box this much (bench/evaluation.py's)


class TruthError(HeelerError):
    """A ground-truth file that cannot be read (missing, neither MOT text nor CVML XML, malformed rows)."""


def read_mot(path: str | Path) -> Truth:
    """A MOTChallenge ``gt.txt`` (``frame,id,left,top,width,height,...``; 1-based pixels) by frame."""
    try:
        rows = np.loadtxt(path, delimiter=",", ndmin=2, usecols=range(6))
    except (OSError, ValueError) as exc:
        raise TruthError(f"{path}: not a MOT ground-truth file (frame,id,left,top,width,height,...): {exc}") from None
    frames: Truth = {}
    for f in np.unique(rows[:, 0]).astype(int):
        r = rows[rows[:, 0] == f]
        left, top = r[:, 2] - 1.0, r[:, 3] - 1.0
        frames[int(f)] = (r[:, 1].astype(np.int64), np.stack([left, top, left + r[:, 4], top + r[:, 5]], axis=1))
    return frames


def read_cvml(path: str | Path, *, first: int | None = None) -> Truth:
    """A CVML XML file by input frame: its frame ``first`` (default: its smallest frame number) is frame 1."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise TruthError(f"{path}: not a CVML XML file: {exc}") from None
    by_number: dict[int, list[tuple[int, list[float]]]] = {}
    try:
        for frame in root.iter("frame"):
            people = by_number.setdefault(int(frame.get("number", "")), [])
            for obj in frame.iter("object"):
                box = obj.find("box")
                if box is None:
                    continue
                xc, yc, w, h = (float(box.get(k, "")) for k in ("xc", "yc", "w", "h"))
                people.append((int(obj.get("id", "")), [xc - w / 2, yc - h / 2, xc + w / 2, yc + h / 2]))
    except ValueError as exc:
        raise TruthError(f"{path}: a frame, object or box without its numbers ({exc})") from None
    if not by_number:
        raise TruthError(f"{path}: no <frame> in it (CVML: <dataset><frame number=…><objectlist><object id=…>"
                         "<box xc= yc= w= h=/>)")
    start = min(by_number) if first is None else first
    return {n - start + 1: (np.array([i for i, _ in people], dtype=np.int64),
                            np.array([b for _, b in people], dtype=np.float64).reshape(-1, 4))
            for n, people in by_number.items() if people}


def read_truth(path: str | Path, *, first: int | None = None) -> Truth:
    """MOT text or CVML XML, told apart by the file's first character (``<`` for XML)."""
    p = Path(path)
    if not p.is_file():
        raise TruthError(f"{p}: no such ground-truth file")
    with p.open("rb") as f:
        head = f.read(64).lstrip()
    if head.startswith(b"<"):
        return read_cvml(p, first=first)
    truth = read_mot(p)
    return truth if first is None else {n - first + 1: v for n, v in truth.items()}


def shown(box: np.ndarray, people: tuple[np.ndarray, np.ndarray] | None, *, match_iou: float = MATCH_IOU) -> int:
    """The truth id a box shows: the truth box it overlaps most, at IoU ≥ ``match_iou`` (-1: nobody)."""
    if people is None or not len(people[0]):
        return -1
    iou = iou_matrix(np.asarray(box, dtype=np.float64).reshape(1, 4), people[1])[0]
    k = int(np.argmax(iou))
    return int(people[0][k]) if iou[k] >= match_iou else -1


@dataclass(frozen=True)
class Shares:
    """How one followed person was named, from the selection on (the frames of the issue's goals).

    ``visible``: frames they are in the truth; ``ceiling``: of those, frames in which some person given to
    the identifier shows them (the most it could name); ``named``: frames in which the target shows them;
    ``wrong``: frames in which the target shows someone else or nobody; ``named_out_of_view``: frames they are
    not in view and a target is named all the same.
    """

    person: int | None
    selected_frame: int | None
    selected_track: int | None
    visible: int = 0
    ceiling: int = 0
    named: int = 0
    wrong: int = 0
    named_out_of_view: int = 0

    @staticmethod
    def _share(a: int, b: int) -> float:
        return a / b if b else math.nan

    @property
    def named_of_visible(self) -> float:
        return self._share(self.named, self.visible)

    @property
    def named_of_ceiling(self) -> float:
        return self._share(self.named, self.ceiling)

    @property
    def wrong_of_visible(self) -> float:
        return self._share(self.wrong, self.visible)

    def as_dict(self) -> dict[str, Any]:
        return {"person": self.person, "selected_frame": self.selected_frame, "selected_track": self.selected_track,
                "visible": self.visible, "ceiling": self.ceiling, "named": self.named, "wrong": self.wrong,
                "named_out_of_view": self.named_out_of_view, "named_of_visible": _finite(self.named_of_visible),
                "named_of_ceiling": _finite(self.named_of_ceiling), "wrong_of_visible": _finite(self.wrong_of_visible)}

    def lines(self) -> list[str]:
        """What ``heeler track --gt`` prints."""
        if self.selected_frame is None:
            return ["ground truth: no target was ever named, so there is nobody to judge"]
        if self.person is None:
            return [f"ground truth: the target selected at frame {self.selected_frame} (track {self.selected_track}) "
                    "shows nobody of the ground truth; nothing to judge"]
        return [f"ground truth: the target is person {self.person} (selected at frame {self.selected_frame}, "
                f"track {self.selected_track}); from there on they are in view in {self.visible} frames",
                f"  target named:  {self.named_of_visible:.3f} of those frames ({self.named}); "
                f"{self.named_of_ceiling:.3f} of the {self.ceiling} in which some track showed them",
                f"  someone else:  {self.wrong_of_visible:.3f} of those frames ({self.wrong}: another person or "
                f"nobody named)",
                f"  out of view:   someone named in {self.named_out_of_view} frames while they were not in view"]


def _finite(x: float) -> float | None:
    return round(x, 6) if math.isfinite(x) else None


def _boxes(msg: Any) -> np.ndarray:
    return np.array([[p.u_min, p.v_min, p.u_max, p.v_max] for p in msg.people], dtype=np.float64).reshape(-1, 4)


def _target_box(msg: Any) -> np.ndarray:
    return np.array([msg.u_min, msg.v_min, msg.u_max, msg.v_max], dtype=np.float64)


def judge(truth: Truth, states: Iterable[tuple[int, Any]], *, match_iou: float = MATCH_IOU) -> Shares:
    """The followed person's shares over ``states``: (input frame, heeler_msgs/TargetState) in frame order."""
    person = selected = track = None
    visible = ceiling = named = wrong = unseen = 0
    for frame, msg in states:
        people = truth.get(frame)
        if selected is None:
            if not has_target(msg):
                continue
            selected, track = frame, int(msg.track_id)
            who = shown(_target_box(msg), people, match_iou=match_iou)
            if who < 0:
                return Shares(None, selected, track)
            person = who
        in_view = people is not None and person in people[0].tolist()
        named_who = shown(_target_box(msg), people, match_iou=match_iou) if has_target(msg) else None
        if in_view:
            visible += 1
            ceiling += any(shown(b, people, match_iou=match_iou) == person for b in _boxes(msg))
            named += named_who == person
            wrong += named_who is not None and named_who != person
        else:
            unseen += named_who is not None
    return Shares(person, selected, track, visible, ceiling, named, wrong, unseen)
