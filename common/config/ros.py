"""Configuration of how heeler appears to ROS 2 ([ros]): key expressions and frames."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from common.config.loader import setting


@dataclass(frozen=True)
class RosSection:
    """Which ROS 2 Zenoh convention heeler's keys follow, and how its tf frames are named."""

    keys: Literal["bridge", "rmw_zenoh"] = setting(
        "bridge", doc='bridge: the ROS topic name without its leading slash (zenoh-bridge-ros2dds); rmw_zenoh: '
                      '"<domain_id>/<topic>/<type>/<type hash>" with attachments and graph liveliness tokens, as '
                      "rmw_zenoh_cpp (ROS 2 Jazzy ≥ 0.2.4 and Kilted) speaks")
    domain_id: int = setting(0, ge=0, le=232, doc="ROS_DOMAIN_ID of the graph (rmw_zenoh keys only)")
    node_prefix: str = setting("heeler_", min_len=1, doc="ROS node name of a process: this + its role "
                                                         "(heeler_robot, heeler_workstation, ...)")
    prefix_frames: bool = setting(True, doc="Prefix every tf frame id with the robot namespace (robot1/base_link), "
                                            "so the trees of several robots never collide")
