"""Configuration of the robot process: its camera source, base and safety."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from common.config.loader import setting


@dataclass(frozen=True)
class CameraSourceSection:
    """Where the robot's color and depth frames come from."""

    kind: Literal["generated", "folder", "video", "sim"] = setting(
        "generated", doc="generated: synthetic moving pattern; folder: image files; video: a file OpenCV reads; "
                         "sim: the simulator's camera ([sim])")
    color: Path | None = setting(None, doc="Folder of color images (sorted by name) or a video file")
    depth: Path | None = setting(None, doc="Optional folder of 16-bit depth PNGs in mm, paired by sort order")
    loop: bool = setting(True, doc="Start again at the first frame after the last")
    max_frames: int = setting(0, ge=0, doc="Stop after this many frames (0 = no limit)")

    def __post_init__(self) -> None:
        if self.kind in ("folder", "video") and self.color is None:
            raise ValueError(f'kind = "{self.kind}" needs color = "<path>"')


@dataclass(frozen=True)
class BaseSection:
    """The mobile base: which one, and its speed and acceleration limits."""

    kind: Literal["kinematic", "roboclaw", "sim"] = setting(
        "kinematic", doc="kinematic: integrate cmd_vel (no hardware); roboclaw: a RoboClaw in packet serial "
                         "([roboclaw]); sim: the simulator's base (collisions, LiDAR)")
    max_linear: float = setting(1.0, gt=0.0, le=5.0, unit="m/s", doc="Forward/backward speed limit")
    max_angular: float = setting(1.5, gt=0.0, le=10.0, unit="rad/s", doc="Turn rate limit")
    accel_linear: float = setting(1.0, gt=0.0, le=20.0, unit="m/s²",
                                  doc="Linear acceleration the kinematic/sim base can achieve (its physics; "
                                      "command smoothing is safety.accel_*)")
    accel_angular: float = setting(3.0, gt=0.0, le=50.0, unit="rad/s²",
                                   doc="Angular acceleration the kinematic/sim base can achieve")
    stop_decel: float = setting(4.0, gt=0.0, le=50.0, unit="m/s²", doc="Braking of the kinematic/sim base in a safety stop")
    rate_hz: float = setting(50.0, ge=5.0, le=1000.0, unit="Hz", doc="Control loop rate of the base")
    odom_rate_hz: float = setting(20.0, gt=0.0, le=200.0, unit="Hz", doc="Odometry publishing rate")
    odom_frame: str = setting("odom", min_len=1, doc="header.frame_id of odometry and parent of base_frame in tf")
    base_frame: str = setting("base_link", min_len=1,
                              doc="child_frame_id of odometry; its origin is on the floor under the wheel axle's middle")
    odom_wheel_sigma_m: float = setting(
        0.01, gt=0.0, le=1.0, unit="m",
        doc="Standard deviation of a wheel's travelled distance after 1 m (slip, tyre wear; it grows with the square "
            "root of the distance): with roboclaw.wheel_base_m and the encoder resolution, the odometry covariance")


@dataclass(frozen=True)
class RoboClawSection:
    """A differential-drive base behind a Basicmicro RoboClaw in packet-serial mode (M1/M2 = the two wheels)."""

    port: str = setting("/dev/ttyACM0", min_len=1, doc="Serial port of the RoboClaw (a /dev/serial/by-id/ link is stabler)")
    baud: int = setting(115200, ge=2400, le=460800, unit="baud", doc="Packet-serial baud rate set on the controller")
    address: int = setting(0x80, ge=0x80, le=0x87, doc="Packet-serial address of the controller (128-135)")
    wheel_radius_m: float = setting(0.0625, gt=0.0, le=1.0, unit="m", doc="Drive wheel radius")
    wheel_base_m: float = setting(0.40, gt=0.0, le=3.0, unit="m", doc="Distance between the two drive wheels' contact points")
    counts_per_rev: int = setting(4096, ge=1, le=10_000_000, doc="Quadrature encoder counts per wheel revolution (after gearing)")
    max_qpps: int = setting(20000, ge=1, le=100_000_000, unit="counts/s",
                            doc="Top wheel speed (the QPPS tuned on the controller); wheel commands are scaled to stay below it")
    left_motor: Literal["M1", "M2"] = setting("M1", doc="Channel driving the left wheel (the other one drives the right)")
    invert_left: bool = setting(False, doc="Left wheel turns backwards for positive counts")
    invert_right: bool = setting(False, doc="Right wheel turns backwards for positive counts")
    serial_timeout_s: float = setting(0.5, ge=0.1, le=25.5, unit="s",
                                      doc="Controller's own serial timeout (0.1 s steps): it stops the motors when packets stop coming")
    reply_timeout_s: float = setting(0.03, gt=0.0, le=1.0, unit="s", doc="Wait this long for a reply before a retry")
    retries: int = setting(3, ge=1, le=10, doc="Attempts per command before it counts as failed")
    fault_after: int = setting(3, ge=1, le=100, doc="Consecutive failed control cycles before the driver stops and reports a fault")
    recover_period_s: float = setting(1.0, gt=0.0, le=60.0, unit="s", doc="While faulted, probe the controller this often")
    battery_period_s: float = setting(1.0, gt=0.0, le=60.0, unit="s", doc="Read the main battery voltage this often")
    battery_low_v: float = setting(10.5, ge=0.0, le=60.0, unit="V", doc="Below this main battery voltage the status warns")


@dataclass(frozen=True)
class LidarSection:
    """The 2-D LiDAR: which one, where it sits on the base and how its scans are laid out."""

    kind: Literal["none", "rplidar", "sim"] = setting(
        "none", doc="none: no LiDAR (no stop zone); rplidar: SLAMTEC RPLIDAR A2 over serial; sim: the simulator's ray caster")
    port: str = setting("/dev/ttyUSB0", min_len=1, doc="Serial port of the RPLIDAR (a /dev/serial/by-id/ link survives replugging)")
    baud: int = setting(115200, ge=9600, le=1_000_000, unit="baud", doc="Serial baud rate (115200 for the A2M8)")
    motor_pwm: int = setting(660, ge=0, le=1023, doc="Motor PWM sent with SET_MOTOR_PWM (660 ≈ 10 Hz on an A2)")
    scan_mode: Literal["standard", "express"] = setting(
        "standard", doc="standard: SCAN, 5-byte nodes with quality; express: EXPRESS_SCAN legacy capsules (twice the samples)")
    beams: int = setting(360, ge=16, le=8192, doc="Beams per LaserScan; each node goes to the nearest beam (choose ≈ samples per revolution)")
    range_min_m: float = setting(0.15, ge=0.0, le=5.0, unit="m", doc="LaserScan range_min (shorter returns are dropped)")
    range_max_m: float = setting(12.0, gt=0.0, le=100.0, unit="m", doc="LaserScan range_max (longer returns are dropped)")
    frame_id: str = setting("laser", min_len=1, doc="header.frame_id of the scans")
    mount_x_m: float = setting(0.0, ge=-5.0, le=5.0, unit="m", doc="LiDAR position ahead of the base origin")
    mount_y_m: float = setting(0.0, ge=-5.0, le=5.0, unit="m", doc="LiDAR position left of the base origin")
    mount_yaw_deg: float = setting(0.0, ge=-360.0, le=360.0, unit="deg",
                                   doc="Yaw of the LiDAR's 0° direction in the base frame (counter-clockwise)")
    mount_height_m: float = setting(0.20, ge=0.0, le=5.0, unit="m",
                                    doc="Height of the scan plane above the floor (tf z of the laser frame; the "
                                        "simulator's is sim.lidar_height_m)")
    sector_deg: float = setting(30.0, ge=1.0, le=360.0, unit="deg",
                                doc="Hand each arc this wide to the safety layer as soon as it is decoded (not once per revolution)")
    read_timeout_s: float = setting(0.02, gt=0.0, le=1.0, unit="s", doc="Serial read timeout of the driver loop")
    stall_timeout_s: float = setting(1.0, gt=0.0, le=30.0, unit="s", doc="No byte for this long while scanning: restart the scan")
    reconnect_period_s: float = setting(0.5, gt=0.0, le=30.0, unit="s", doc="Retry opening a missing port this often")

    def __post_init__(self) -> None:
        if self.range_min_m >= self.range_max_m:
            raise ValueError(f"range_min_m = {self.range_min_m} must be below range_max_m = {self.range_max_m}")


@dataclass(frozen=True)
class SafetySection:
    """What keeps the robot safe on its own, whatever the network does."""

    watchdog_s: float = setting(0.3, gt=0.0, le=5.0, unit="s", doc="Stop the base when no cmd_vel arrived for this long")
    footprint_front_m: float = setting(0.25, ge=0.0, le=5.0, unit="m", doc="Base origin to the front edge of the footprint")
    footprint_rear_m: float = setting(0.25, ge=0.0, le=5.0, unit="m", doc="Base origin to the rear edge of the footprint")
    footprint_width_m: float = setting(0.50, gt=0.0, le=5.0, unit="m", doc="Width of the footprint")
    zone_margin_m: float = setting(0.05, ge=0.0, le=1.0, unit="m", doc="Zones are this much wider than the footprint on each side")
    stop_zone_m: float = setting(0.50, gt=0.0, le=5.0, unit="m",
                                 doc="Depth of the stop zone beyond the footprint edge in the direction of travel: no motion that way")
    slow_zone_m: float = setting(1.00, gt=0.0, le=10.0, unit="m",
                                 doc="Depth of the slow-down zone (includes the stop zone) in the direction of travel")
    slow_speed: float = setting(0.25, ge=0.0, le=5.0, unit="m/s", doc="Speed limit while something is in the slow-down zone")
    scan_timeout_s: float = setting(0.5, gt=0.0, le=10.0, unit="s",
                                    doc="With a LiDAR: stop when no scan came for this long; older returns are forgotten")
    accel_linear: float = setting(1.0, gt=0.0, le=20.0, unit="m/s²", doc="Commanded forward speed rises at most this fast")
    decel_linear: float = setting(2.0, gt=0.0, le=50.0, unit="m/s²",
                                  doc="Commanded speed falls at most this fast (safety stops and zones act at once)")
    accel_angular: float = setting(3.0, gt=0.0, le=50.0, unit="rad/s²", doc="Commanded turn rate changes at most this fast")
    joystick: Path | None = setting(None, doc="Linux joystick device (/dev/input/js0) whose buttons engage/release the e-stop")
    estop_button: int = setting(0, ge=0, le=255, doc="Joystick button that engages the e-stop")
    release_button: int = setting(1, ge=0, le=255, doc="Joystick button that releases the e-stop")
    estop_on_joystick_loss: bool = setting(True, doc="Engage the e-stop when a joystick that was connected goes away")
    joystick_retry_s: float = setting(1.0, gt=0.0, le=60.0, unit="s", doc="Retry opening a missing joystick this often")

    def __post_init__(self) -> None:
        if self.slow_zone_m < self.stop_zone_m:
            raise ValueError(f"slow_zone_m = {self.slow_zone_m} must be at least stop_zone_m = {self.stop_zone_m}")
        if self.estop_button == self.release_button:
            raise ValueError("estop_button and release_button must differ (one press must not both engage and release)")
