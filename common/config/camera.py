"""Configuration of the RGB-D camera model and of the image codecs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from common.config.loader import setting


@dataclass(frozen=True)
class CameraSection:
    """The camera's image size and intrinsics (defaults: Orbbec Astra as on the paper's robot)."""

    width: int = setting(640, ge=16, le=8192, unit="px", doc="Image width")
    height: int = setting(480, ge=16, le=8192, unit="px", doc="Image height")
    hfov_deg: float = setting(60.0, gt=1.0, lt=179.0, unit="deg", doc="Horizontal field of view (used when fx = 0)")
    vfov_deg: float = setting(49.5, gt=1.0, lt=179.0, unit="deg", doc="Vertical field of view (used when fy = 0)")
    fx: float = setting(0.0, ge=0.0, unit="px", doc="Focal length x; 0 derives it from hfov_deg")
    fy: float = setting(0.0, ge=0.0, unit="px", doc="Focal length y; 0 derives it from vfov_deg")
    cx: float = setting(-1.0, ge=-1.0, unit="px", doc="Principal point x; -1 = image centre")
    cy: float = setting(-1.0, ge=-1.0, unit="px", doc="Principal point y; -1 = image centre")
    mount_height_m: float = setting(1.47, ge=0.0, le=5.0, unit="m", doc="Camera height above the floor")
    pitch_deg: float = setting(0.0, ge=-60.0, le=60.0, unit="deg",
                               doc="Downward tilt of the optical axis from level (a recorded sequence's camera, "
                                   "e.g. from its calib.xml; the robot's camera is level)")
    roll_deg: float = setting(0.0, ge=-45.0, le=45.0, unit="deg",
                              doc="Rotation about the optical axis; positive makes the floor's horizon rise to "
                                  "the image's right")
    mount_x_m: float = setting(0.0, ge=-5.0, le=5.0, unit="m",
                               doc="Camera position ahead of the base's origin (base_link x; the simulator's camera is at 0)")
    mount_y_m: float = setting(0.0, ge=-5.0, le=5.0, unit="m",
                               doc="Camera position left of the base's origin (base_link y)")
    angle_model: Literal["pinhole", "linear"] = setting(
        "pinhole", doc="How pixel columns/rows become angles: atan through the intrinsics, or the paper's eq. 4")
    fps: float = setting(30.0, gt=0.0, le=240.0, unit="Hz", doc="Frame rate the camera (or its stand-in) delivers")
    frame_id: str = setting("camera_color_optical_frame", min_len=1,
                            doc="header.frame_id of the colour images and their camera_info (REP-103 optical frame)")
    depth_frame_id: str = setting("camera_depth_optical_frame", min_len=1,
                                  doc="header.frame_id of the depth images and their camera_info; the depth is "
                                      "registered to colour (same pixels), so tf puts it where the colour frame is")
    link_frame_id: str = setting("camera_link", min_len=1,
                                 doc="The camera body frame in tf (x ahead, z up), parent of the optical frames")


@dataclass(frozen=True)
class CodecSection:
    """Compression of the camera streams on the wire."""

    jpeg_quality: int = setting(80, ge=1, le=100, doc="JPEG quality of the color stream")
    depth_format: Literal["png", "rvl", "zstd"] = setting(
        "png", doc="Depth compression: png (every ROS 2 compressedDepth subscriber decodes it), rvl (ROS 2 Jazzy "
                   "and later, ROS 1 Noetic), zstd (heeler only); docs/network.md has the measurements")
    png_level: int = setting(2, ge=0, le=12, doc="png: deflate level of the depth PNG (libdeflate: 0 stored, "
                                                 "1 fastest … 12 smallest)")
    zstd_level: int = setting(1, ge=-7, le=22, doc="zstd: Zstandard level of the depth stream (negative: faster)")
    depth_max_m: float = setting(10.0, gt=0.0, le=65.535, unit="m",
                                 doc="Depth beyond this is sent as 0 (invalid), as compressed_depth_image_transport does")
