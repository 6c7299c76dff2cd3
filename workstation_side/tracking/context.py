"""What a tracker may need of a frame besides its boxes: one small typed object per frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.floor import Pose2D


@dataclass(frozen=True)
class FrameContext:
    """The frame's stamp, images and the base's pose at that stamp.

    ``pose`` is the base in the odometry frame (None: a camera that does not move, at the origin);
    ``depth_mm`` None for a colour-only camera; ``color`` None when no appearance is wanted.
    """

    stamp_ns: int
    color: np.ndarray | None = None
    depth_mm: np.ndarray | None = None
    pose: Pose2D | None = None
