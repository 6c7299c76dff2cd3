"""heeler's configuration: one schema for every process, loaded from TOML and validated.

``load_config("configs/robot.toml")`` returns a frozen :class:`HeelerConfig`; every
section has documented defaults, so a file only states what differs. The README's
configuration reference is generated from this schema (``python tools/config_reference.py``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from common.config.access import AccessControlSection
from common.config.appearance import AppearanceSection
from common.config.camera import CameraSection, CodecSection
from common.config.follow import ControlSection, PerceptionSection
from common.config.identifier import IdentifierSection
from common.config.loader import build, describe, given_keys, load, section, with_given
from common.config.perception import DetectorSection, TrackerSection
from common.config.recording import RecordingSection
from common.config.ros import RosSection
from common.config.robot import BaseSection, CameraSourceSection, LidarSection, RoboClawSection, SafetySection
from common.config.sim import OracleSection, SimSection
from common.config.transport import EndpointsSection, RobotSection, ZenohSection
from common.config.ui import UiSection
from common.config.workstation import PlacementSection, StatusSection, StreamsSection


@dataclass(frozen=True)
class HeelerConfig:
    """Everything a heeler process can be told; each process reads the sections it needs."""

    robot: RobotSection = section(RobotSection, doc="Identity of the robot")
    zenoh: ZenohSection = section(ZenohSection, doc="Zenoh sessions")
    placement: PlacementSection = section(PlacementSection, doc="Which process runs which stage")
    camera: CameraSection = section(CameraSection, doc="Camera model")
    codecs: CodecSection = section(CodecSection, doc="Image compression on the wire")
    camera_source: CameraSourceSection = section(CameraSourceSection, doc="Frames the robot publishes")
    base: BaseSection = section(BaseSection, doc="Mobile base")
    roboclaw: RoboClawSection = section(RoboClawSection, doc="RoboClaw motor controller (base.kind = \"roboclaw\")")
    lidar: LidarSection = section(LidarSection, doc="2-D LiDAR")
    safety: SafetySection = section(SafetySection, doc="Robot-side safety")
    streams: StreamsSection = section(StreamsSection, doc="Stream pairing and reporting")
    status: StatusSection = section(StatusSection, doc="Diagnostics")
    detector: DetectorSection = section(DetectorSection, doc="Person detector")
    tracker: TrackerSection = section(TrackerSection, doc="Multi-person tracker")
    appearance: AppearanceSection = section(AppearanceSection, doc="Appearance descriptor shared by tracker and identifier")
    sim: SimSection = section(SimSection, doc="Simulator (camera, LiDAR and base of the embedded default)")
    oracle: OracleSection = section(OracleSection, doc="Oracle detector: boxes from the simulator's truth")
    access_control: AccessControlSection = section(AccessControlSection, doc="Who may drive or watch which robot")
    identifier: IdentifierSection = section(IdentifierSection, doc="Target identifier: features, online boosting, decisions")
    recording: RecordingSection = section(RecordingSection, doc="Recording to rosbag2/MCAP and replay")
    perception: PerceptionSection = section(PerceptionSection, doc="Perception stage: target selection and what the identifier sees")
    control: ControlSection = section(ControlSection, doc="Follow controller: distance, turning, limits, search")
    ui: UiSection = section(UiSection, doc="Browser UI: live view, target selection, e-stop")
    ros: RosSection = section(RosSection, doc="How heeler appears to ROS 2: key expressions, graph, tf frames")
    # The dotted keys the file and the overrides stated (not a setting): whether the user chose a value
    # (camera.fps for a video) or it is the default. Set by load_config; after dataclasses.replace(), set it
    # again with common.config.loader.with_given.
    given: frozenset[str] = dataclasses.field(default=frozenset(), init=False, repr=False, compare=False)

    def is_given(self, key: str) -> bool:
        """Whether the configuration stated ``key`` (e.g. "camera.fps") rather than leaving its default."""
        return key in self.given


def load_config(path: str | Path | None, *, overrides: Sequence[str] = ()) -> HeelerConfig:
    """Load a config file (or the built-in defaults when ``path`` is None) plus overrides."""
    if path is None:
        from common.config.loader import apply_overrides

        data: dict = {}
        apply_overrides(data, overrides)
        return with_given(build(HeelerConfig, data, path="--set", base_dir=Path.cwd()), given_keys(data))
    return load(HeelerConfig, path, overrides=overrides)


__all__ = ["HeelerConfig", "load_config", "describe", "EndpointsSection"]
