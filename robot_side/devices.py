"""Build the robot's devices — camera source, base and LiDAR — from configuration.

Each device kind is chosen by config (`camera_source.kind`, `base.kind`, `lidar.kind`); this module is
the one place that maps a kind to its implementation, so the process stays the same
whether it drives hardware, the simulator or nothing at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol

from common import messages as m
from common.config import HeelerConfig
from common.config.robot import LidarSection
from robot_side.base import Base
from robot_side.base.kinematic import KinematicBase
from robot_side.camera.sources import FrameSource, make_source
from robot_side.safety.zones import Pose2D


class Lidar(Protocol):
    """A 2-D laser scanner that calls ``on_scan(msg)`` with a sensor_msgs/LaserScan per revolution."""

    def start(self, on_scan: Callable[[Any], None]) -> None: ...

    def stop(self) -> None: ...

    def status(self) -> Any: ...  # a diagnostic_msgs/DiagnosticStatus


class SectorLidar(Lidar, Protocol):
    """A Lidar that can also hand over each arc as soon as it is measured (for the safety layer)."""

    def on_sector(self, callback: Callable[[Any], None]) -> None: ...


@dataclass
class Devices:
    source: FrameSource
    base: Base
    lidar: Lidar | None = None
    sim: Any = None  # the SimWorld when the simulator is the robot (robot_side.sim)
    clock_ns: Callable[[], int] = m.now_ns  # what the devices stamp their measurements with
    pace: Any = None  # a paced simulator's ConsumerPace (robot_side.sim.pacing), fed the workstation's verdicts

    def close(self) -> None:
        if self.lidar is not None:
            self.lidar.stop()
        self.base.close()


def build_devices(cfg: HeelerConfig, *, config_path: str = "config") -> Devices:
    """The devices the configuration asks for."""
    if "sim" in (cfg.camera_source.kind, cfg.base.kind, cfg.lidar.kind):
        from robot_side.sim.devices import sim_devices

        return sim_devices(cfg, config_path=config_path)
    return Devices(source=make_source(cfg, config_path=config_path), base=make_base(cfg), lidar=make_lidar(cfg))


def make_base(cfg: HeelerConfig) -> Base:
    """The real base of ``base.kind`` (the simulated one is the simulator's: robot_side.sim.devices)."""
    if cfg.base.kind == "roboclaw":
        from robot_side.drivers.roboclaw.base import RoboClawBase

        return RoboClawBase(cfg.roboclaw, cfg.base)
    return KinematicBase(cfg.base)


def make_lidar(cfg: HeelerConfig) -> Lidar | None:
    """The real LiDAR of ``lidar.kind``, or None (the simulated one is the simulator's)."""
    if cfg.lidar.kind == "rplidar":
        from robot_side.drivers.rplidar.driver import RPLidarDriver

        return RPLidarDriver(cfg.lidar)
    return None


def lidar_mount(cfg: LidarSection) -> Pose2D:
    """Where the LiDAR sits on the base (its scans are in its own frame)."""
    return Pose2D(cfg.mount_x_m, cfg.mount_y_m, math.radians(cfg.mount_yaw_deg))
