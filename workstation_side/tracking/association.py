"""Which detection continues which track: gated costs and an optimal one-to-one assignment.

A cost function takes the tracks' predicted boxes (T, 4) and the detections' boxes (D, 4)
and returns a (T, D) matrix, ``inf`` where a pair is gated out (can never match). The
tracker is given one; :func:`cost_from_config` builds the configured kind.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.optimize import linear_sum_assignment

from common.camera import box_centres
from common.config.perception import TrackerSection
from workstation_side.detection.boxes import iou_matrix


class Cost(Protocol):
    """Costs of track/detection pairs; a pair costing ``limit`` or more never matches."""

    limit: float

    def __call__(self, predicted: np.ndarray, detected: np.ndarray) -> np.ndarray:
        ...


@dataclass(frozen=True)
class IouCost:
    """1 − IoU; pairs overlapping less than ``min_iou`` are gated out."""

    min_iou: float

    @property
    def limit(self) -> float:
        return 1.0 - self.min_iou

    def __call__(self, predicted: np.ndarray, detected: np.ndarray) -> np.ndarray:
        iou = iou_matrix(predicted, detected)
        return np.where(iou >= self.min_iou, 1.0 - iou, np.inf)


@dataclass(frozen=True)
class CentreDistanceCost:
    """Centre distance in units of the predicted box's height; farther than ``max_distance`` is gated out."""

    max_distance: float

    @property
    def limit(self) -> float:
        return self.max_distance

    def __call__(self, predicted: np.ndarray, detected: np.ndarray) -> np.ndarray:
        p = np.asarray(predicted, dtype=np.float64).reshape(-1, 4)
        gap = box_centres(p)[:, None, :] - box_centres(detected)[None, :, :]
        heights = np.maximum(p[:, 3] - p[:, 1], 1.0)[:, None]
        dist = np.linalg.norm(gap, axis=2) / heights
        return np.where(dist <= self.max_distance, dist, np.inf)


def cost_from_config(cfg: TrackerSection) -> Cost:
    if cfg.cost == "iou":
        return IouCost(cfg.min_iou)
    return CentreDistanceCost(cfg.max_centre_distance)


def assign(cost: np.ndarray, limit: float, *, lone_rows: np.ndarray | None = None,
           lone_cols: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Optimal matching where leaving a track or a detection alone costs ``limit / 2``.

    Returns ``(pairs (K, 2) of row, column; unmatched rows; unmatched columns)``. A pair is
    worth taking only if it costs less than leaving both alone, and the total is what is
    minimised — not the number of pairs: a track that would fit a detection poorly does not
    take it away from a track that fits it well just so that one more pair is formed (the
    extended assignment of lapjv's ``cost_limit``, as ByteTrack uses it). Infinite costs
    never match.

    ``lone_rows`` (R,) and ``lone_cols`` (C,) replace ``limit / 2`` by each row's and column's own cost
    of being left alone: a track whose person is likely missed this frame is cheap to leave alone, so it
    takes a box only if that box fits it well. A pair then matches only below the sum of its two.
    """
    rows, cols = cost.shape
    if rows == 0 or cols == 0:
        return np.zeros((0, 2), dtype=np.intp), np.arange(rows), np.arange(cols)
    row_alone = np.full(rows, limit / 2.0) if lone_rows is None else np.asarray(lone_rows, dtype=np.float64)
    col_alone = np.full(cols, limit / 2.0) if lone_cols is None else np.asarray(lone_cols, dtype=np.float64)
    worth = row_alone[:, None] + col_alone[None, :]
    never = float(worth.max()) * 4.0 + limit * 4.0 + 1.0
    square = np.zeros((rows + cols, rows + cols))
    square[:rows, :cols] = np.where(np.isfinite(cost) & (cost < worth), cost, never)
    square[:rows, cols:] = row_alone[:, None]       # a track left alone
    square[rows:, :cols] = col_alone[None, :]       # a detection left alone
    r, c = linear_sum_assignment(square)
    real = (r < rows) & (c < cols)
    r, c = r[real], c[real]
    ok = square[r, c] < never
    pairs = np.stack([r[ok], c[ok]], axis=1)
    lone_r = np.ones(rows, dtype=bool)
    lone_r[pairs[:, 0]] = False
    lone_c = np.ones(cols, dtype=bool)
    lone_c[pairs[:, 1]] = False
    return pairs, np.flatnonzero(lone_r), np.flatnonzero(lone_c)
