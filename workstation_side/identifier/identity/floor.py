"""Where people stand on the floor when no floor tracker says so: from each box's depth (or, without depth,
its size and a person's height), its angle, and the robot's pose at the frame's stamp.

A floor tracker (``tracker.kind = "floor"``) gives filtered positions with covariances in the odometry
frame, coasting while a person is hidden; this is the per-frame measurement behind such a track, for the
image tracker and for tests. Positions are in the odometry frame when the observation has a pose, else in
the robot's frame (x forward, y left), which is the odometry frame of a robot that does not move.
"""

from __future__ import annotations

import numpy as np

from common.camera import CameraModel
from common.config.identifier import IdentitySection
from workstation_side.identifier.features import Measurements

_MIN_RISE_M = 0.08  # a head this little above the camera gives no usable angle to range from


def ranged_distance(camera: CameraModel, boxes: np.ndarray, height_m: np.ndarray) -> np.ndarray:
    """Forward distance of people ``height_m`` tall from their boxes alone; NaN when it cannot be told.

    Feet in the image: the whole height spans the box, z = h / (tan θtop − tan θbottom); feet cut off (a near
    person): the head top alone, z = (h − H) / tan θtop, H the camera's height. A level floor, as eq. 5.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    h = np.broadcast_to(np.asarray(height_m, dtype=np.float64), (len(b),))
    top = np.tan(np.radians(camera.vertical_angle_deg(b[:, 1])))
    bottom = np.tan(np.radians(camera.vertical_angle_deg(b[:, 3])))
    span = top - bottom
    with np.errstate(divide="ignore", invalid="ignore"):
        whole = np.where(span > 0, h / span, np.nan)
        rise = h - camera.mount_height_m
        head = np.where((np.abs(rise) >= _MIN_RISE_M) & (np.sign(rise) == np.sign(top)) & (top != 0), rise / top,
                        np.nan)
    feet_in = b[:, 3] < camera.intrinsics.height - 2.0
    z = np.where(feet_in, whole, head)
    return np.where((b[:, 1] > 1.0) & (b[:, 3] > b[:, 1]) & (z > 0), z, np.nan)


def place(camera: CameraModel, boxes: np.ndarray, meas: Measurements, pose: tuple[float, float, float] | None,
          height_m: float, cfg: IdentitySection) -> tuple[np.ndarray, np.ndarray]:
    """Floor positions (N, 2) and their covariances (N, 2, 2) of every box; NaN where nothing tells."""
    z = meas.distance_m
    ranged = np.isnan(z)
    if ranged.any():
        z = np.where(ranged, ranged_distance(camera, boxes, height_m if np.isfinite(height_m) else
                                             cfg.nominal_height_m), z)
    bearing = np.radians(meas.angle_h_deg)
    forward, left = z, z * np.tan(bearing)
    sigma_along = np.where(ranged, cfg.range_sigma * z, cfg.floor_sigma_m * (1.0 + 0.25 * z))
    sigma_across = cfg.floor_sigma_m + 0.01 * z  # a few pixels of box jitter at that distance
    yaw = pose[2] if pose is not None else 0.0
    c, s = np.cos(yaw + bearing), np.sin(yaw + bearing)  # the line of sight in the odometry frame
    R = np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)  # (N, 2, 2)
    D = np.zeros((len(z), 2, 2))
    D[:, 0, 0], D[:, 1, 1] = sigma_along ** 2, sigma_across ** 2
    cov = R @ D @ np.swapaxes(R, -1, -2)
    if pose is not None:
        cy, sy = np.cos(yaw), np.sin(yaw)
        xy = np.stack([pose[0] + cy * forward - sy * left, pose[1] + sy * forward + cy * left], axis=1)
    else:
        xy = np.stack([forward, left], axis=1)
    return xy, cov
