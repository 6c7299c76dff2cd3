"""Where the target is when depth says nothing: its distance from its box and its learnt height."""

from __future__ import annotations

import math

import numpy as np

from common.camera import CameraModel

MIN_RISE_M = 0.08     # a head this little above the camera gives no usable angle
MIN_SPAN_DEG = 0.5    # the head-top angle must be at least this far from the horizon


def distance_from_box(camera: CameraModel, box: tuple[float, float, float, float] | np.ndarray,
                      height_m: float) -> float:
    """Forward distance (m) of a person ``height_m`` tall whose box is ``box``; NaN when it cannot be told.

    With the feet in the image, the whole height spans the box: z = h / (tan θtop − tan θbottom).
    With the feet cut off (a near person), the head top alone: z = (h − H) / tan θtop, H the camera
    height. Both assume a level floor, as the height feature does (eq. 5).
    """
    if not math.isfinite(height_m) or height_m <= 0:
        return math.nan
    u0, v0, u1, v1 = (float(x) for x in box)
    if v1 <= v0 or v0 <= 1.0:  # no box, or the head is cut off too
        return math.nan
    top = math.radians(float(camera.vertical_angle_deg(v0)))
    if v1 < camera.intrinsics.height - 2.0:
        bottom = math.radians(float(camera.vertical_angle_deg(v1)))
        span = math.tan(top) - math.tan(bottom)
        return height_m / span if span > 0 else math.nan
    rise = height_m - camera.mount_height_m
    if abs(rise) < MIN_RISE_M or abs(math.degrees(top)) < MIN_SPAN_DEG or (rise > 0) != (top > 0):
        return math.nan
    return rise / math.tan(top)
