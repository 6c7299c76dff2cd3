"""The robot's tf tree (REP-105, REP-103), from the configuration.

::

    <ns>/odom ──(tf, odometry)──▶ <ns>/base_link ──▶ <ns>/laser
                                                 └─▶ <ns>/camera_link ──▶ <ns>/camera_color_optical_frame
                                                                      └─▶ <ns>/camera_depth_optical_frame

``base_link``'s origin is on the floor under the middle of the wheel axle (x ahead, y left,
z up); the laser sits at ``[lidar] mount_*`` (the simulator's at its centre, ``sim.lidar_height_m``
up), the camera body at ``[camera] mount_x_m, mount_y_m, mount_height_m``, level. An optical
frame has z ahead, x right, y down (REP-103). The depth is registered to the colour image
(same pixels, same intrinsics), so its optical frame coincides with the colour one.

With ``[ros] prefix_frames`` every frame id starts with the robot namespace, so the trees of
several robots in one bag or viewer stay apart (tf itself is on each robot's own keys,
``<ns>/tf`` and ``<ns>/tf_static``, as every heeler topic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from common import messages as m
from common.config import HeelerConfig

# camera_link (x ahead, y left, z up) → optical (z ahead, x right, y down): roll -90°, yaw -90°.
OPTICAL_ROTATION = (-0.5, 0.5, -0.5, 0.5)  # x, y, z, w


@dataclass(frozen=True)
class RobotFrames:
    """The frame ids one robot publishes."""

    odom: str
    base: str
    laser: str
    camera_link: str
    color_optical: str
    depth_optical: str

    @classmethod
    def from_config(cls, cfg: HeelerConfig, namespace: str | None = None) -> "RobotFrames":
        ns = (namespace if namespace is not None else cfg.robot.namespace).strip("/")

        def name(frame: str) -> str:
            return f"{ns}/{frame}" if cfg.ros.prefix_frames and ns else frame

        laser = cfg.sim.lidar_frame if cfg.lidar.kind == "sim" else cfg.lidar.frame_id
        return cls(name(cfg.base.odom_frame), name(cfg.base.base_frame), name(laser), name(cfg.camera.link_frame_id),
                   name(cfg.camera.frame_id), name(cfg.camera.depth_frame_id))


def static_transforms(cfg: HeelerConfig, frames: RobotFrames, stamp_ns: int) -> list[Any]:
    """Every fixed transform of the robot: base_link → laser (when it has one), base_link → camera_link,
    camera_link → both optical frames."""
    lidar = cfg.lidar
    lasers = []
    if lidar.kind == "sim":  # the simulator casts from the robot's centre, in its heading
        lasers.append(m.transform(stamp_ns, frames.base, frames.laser, (0.0, 0.0, cfg.sim.lidar_height_m),
                                  m.yaw_quaternion(0.0)))
    elif lidar.kind != "none":
        lasers.append(m.transform(stamp_ns, frames.base, frames.laser,
                                  (lidar.mount_x_m, lidar.mount_y_m, lidar.mount_height_m),
                                  m.yaw_quaternion(math.radians(lidar.mount_yaw_deg))))
    cam = cfg.camera
    optical = m.quaternion(*OPTICAL_ROTATION)
    return [
        *lasers,
        m.transform(stamp_ns, frames.base, frames.camera_link, (cam.mount_x_m, cam.mount_y_m, cam.mount_height_m),
                    m.quaternion()),
        m.transform(stamp_ns, frames.camera_link, frames.color_optical, (0.0, 0.0, 0.0), optical),
        m.transform(stamp_ns, frames.camera_link, frames.depth_optical, (0.0, 0.0, 0.0),
                    m.quaternion(*OPTICAL_ROTATION)),
    ]


def odom_transform(frames: RobotFrames, stamp_ns: int, x: float, y: float, yaw: float) -> Any:
    """odom → base_link at ``stamp_ns`` (the same pose the odometry message carries)."""
    return m.transform(stamp_ns, frames.odom, frames.base, (x, y, 0.0), m.yaw_quaternion(yaw))
