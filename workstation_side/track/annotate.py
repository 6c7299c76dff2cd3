"""``heeler track --out``: each input frame with the identifier's view drawn on it, in the page's colours.

Every person given to the identifier is boxed — the target green, the others red, each with its track id and
score — and while the target is not tracked its last known box is drawn dashed in yellow (the lost target's
coasting box, else where it was last tracked), as the page draws them. The state, target, confidence and
frame number are written in the top-left corner. One video frame per input frame, at the input's rate.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from common.errors import HeelerError
from workstation_side.perception.messages import has_target, state_name
from workstation_side.ui import palette

GREEN, YELLOW, RED = (palette.bgr(c) for c in (palette.TARGET, palette.LAST, palette.OTHER))
FOURCC = {".mp4": "mp4v", ".avi": "MJPG", ".mkv": "mp4v"}


class VideoError(HeelerError):
    """An annotated video that OpenCV cannot write (unknown container, no codec, folder not writable)."""


def _label(track_id: int, score: float) -> str:
    return (f"#{track_id} " if track_id >= 0 else "") + (f"{score:.2f}" if math.isfinite(score) else "")


def _text_box(img: np.ndarray, text: str, x: int, y: int, colour: tuple[int, int, int], scale: float) -> None:
    """``text`` in black on a ``colour`` plate whose bottom-left corner is (x, y) (kept inside the image)."""
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    pad = 3
    top = max(0, y - th - base - 2 * pad)
    cv2.rectangle(img, (x, top), (x + tw + 2 * pad, top + th + base + 2 * pad), colour, cv2.FILLED)
    cv2.putText(img, text, (x + pad, top + pad + th), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)


def _dashed(img: np.ndarray, box: np.ndarray, colour: tuple[int, int, int], width: int, dash: int = 8) -> None:
    u0, v0, u1, v1 = (int(round(x)) for x in box)
    for (a, b) in (((u0, v0), (u1, v0)), ((u1, v0), (u1, v1)), ((u1, v1), (u0, v1)), ((u0, v1), (u0, v0))):
        length = max(abs(b[0] - a[0]), abs(b[1] - a[1]))
        for s in range(0, length, 2 * dash):
            t0, t1 = s / max(length, 1), min(s + dash, length) / max(length, 1)
            p0 = (round(a[0] + (b[0] - a[0]) * t0), round(a[1] + (b[1] - a[1]) * t0))
            p1 = (round(a[0] + (b[0] - a[0]) * t1), round(a[1] + (b[1] - a[1]) * t1))
            cv2.line(img, p0, p1, colour, width)


def _box_of(msg: Any) -> np.ndarray | None:
    box = np.array([msg.u_min, msg.v_min, msg.u_max, msg.v_max], dtype=np.float64)
    return box if np.all(np.isfinite(box)) and box[2] > box[0] and box[3] > box[1] else None


class Annotator:
    """Draws TargetStates onto their frames; keeps the target's last tracked box between frames."""

    def __init__(self) -> None:
        self.last_tracked: tuple[int, np.ndarray] | None = None

    def draw(self, image: np.ndarray, target: Any, number: int, total: int | None = None) -> np.ndarray:
        """A copy of ``image`` with ``target`` (heeler_msgs/TargetState) drawn on it."""
        img = image.copy()
        width = max(2, img.shape[1] // 320)
        scale = max(0.4, img.shape[1] / 1400)
        state = state_name(target)
        for p in target.people:
            box = _box_of(p)
            if box is not None:
                colour = GREEN if p.is_target else RED
                cv2.rectangle(img, (int(box[0]), int(box[1])), (int(box[2]), int(box[3])), colour, width)
                _text_box(img, _label(int(p.track_id), float(p.score)), int(box[0]), int(box[1]), colour, scale)
        box = _box_of(target)
        if has_target(target) and box is not None:
            self.last_tracked = (int(target.track_id), box)
        elif state == "waiting":
            self.last_tracked = None
        elif box is not None and target.track_id >= 0:  # lost, with its coasting box
            _dashed(img, box, YELLOW, width)
            _text_box(img, f"last #{target.track_id}", int(box[0]), int(box[1]), YELLOW, scale)
        elif self.last_tracked is not None:
            tid, last = self.last_tracked
            _dashed(img, last, YELLOW, width)
            _text_box(img, f"last #{tid}", int(last[0]), int(last[1]), YELLOW, scale)
        who = f" #{target.track_id}" if has_target(target) else ""
        of = f"/{total}" if total else ""
        line = f"{state.upper()}{who}  score {target.confidence:.2f}  frame {number}{of}"
        _text_box(img, line, 0, 0, GREEN if has_target(target) else YELLOW, scale * 1.2)  # the top-left corner
        return img


class VideoOut:
    """An annotated video: ``write`` one image per input frame; ``close`` when done."""

    def __init__(self, path: str | Path, *, width: int, height: int, fps: float) -> None:
        self.path = Path(path)
        fourcc = FOURCC.get(self.path.suffix.lower())
        if fourcc is None:
            raise VideoError(f"--out {self.path}: write a {', '.join(FOURCC)} file")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*fourcc), float(fps), (width, height))
        if not self.writer.isOpened():
            raise VideoError(f"--out {self.path}: OpenCV cannot write this video here")
        self.frames = 0

    def write(self, image: np.ndarray) -> None:
        self.writer.write(image)
        self.frames += 1

    def close(self) -> None:
        self.writer.release()
