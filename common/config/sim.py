"""Configuration of the simulator ([sim]) and of its oracle detector ([oracle]).

The scenario itself (people, paths, lighting, sensor noise) is its own TOML file under
``configs/scenarios/``; these sections say which scenario runs, how the simulated
devices behave, and how noisy the oracle's boxes are.
"""

from __future__ import annotations

from dataclasses import dataclass

from common.config.loader import setting


@dataclass(frozen=True)
class SimSection:
    """Which scenario the simulator runs and how its devices behave."""

    scenario: str = setting("corridor_blue", min_len=1,
                            doc="Scenario: a name in configs/scenarios/ or a path to a scenario TOML file")
    seed: int = setting(-1, ge=-1, le=2**31 - 1, doc="Seed of the run; -1 keeps the scenario's own seed")
    noise: bool = setting(True, doc="Sensor noise (depth noise/holes, color noise, LiDAR noise); false renders exact values")
    time_scale: float = setting(1.0, gt=0.0, le=100.0,
                                doc="Real-time mode: simulated seconds per wall-clock second of base updates")
    wait_for_workstation_s: float = setting(
        0.0, ge=0.0, le=600.0, unit="s",
        doc="Real-time mode: start the world's clock once a workstation is alive, waiting at most this long, so a "
            "scenario starts when its follower can follow (one starting slowly on a loaded machine misses nothing); "
            "0: at once")
    pace_lag_s: float = setting(
        0.0, ge=0.0, le=10.0, unit="s",
        doc="Real-time mode: while the newest frame the workstation has judged (its target messages) is more than "
            "this far behind the world, the world runs at a tenth of real time, so a loaded workstation sees as "
            "much of it as an idle one; everything the robot publishes is then stamped with the world's clock. "
            "0: the world runs on the wall clock whatever the workstation keeps up with")
    robot_radius_m: float = setting(0.25, gt=0.05, le=1.0, unit="m",
                                    doc="Radius of the robot's footprint for collision detection")
    lidar_rate_hz: float = setting(10.0, ge=1.0, le=50.0, unit="Hz", doc="LiDAR revolutions per second (RPLIDAR A2: ~10)")
    lidar_samples: int = setting(720, ge=16, le=8192, doc="LiDAR rays per revolution")
    lidar_height_m: float = setting(0.25, ge=0.02, le=2.0, unit="m", doc="Height of the LiDAR's scan plane (sees legs)")
    lidar_range_min_m: float = setting(0.15, ge=0.0, le=5.0, unit="m", doc="Shortest range the LiDAR reports")
    lidar_range_max_m: float = setting(12.0, gt=0.5, le=60.0, unit="m", doc="Longest range the LiDAR reports")
    lidar_frame: str = setting("laser", min_len=1, doc="header.frame_id of the simulated LaserScan")
    background_scale: int = setting(2, ge=1, le=4,
                                    doc="Walls/floor are rendered at 1/N resolution and upscaled (people always at full)")

    def __post_init__(self) -> None:
        if self.lidar_range_min_m >= self.lidar_range_max_m:
            raise ValueError(f"lidar_range_min_m = {self.lidar_range_min_m} must be below "
                             f"lidar_range_max_m = {self.lidar_range_max_m}")


@dataclass(frozen=True)
class OracleSection:
    """Noise of the oracle detector, which turns the simulator's truth into detector-like boxes.

    The miss model, jitter and false-positive rate are fitted to the packaged SSDLite on simulator frames
    (``python bench/sim_detector.py --fit``); the side-cut logistic to SSDLite on TUD-Stadtmitte
    (``python bench/truncation.py``)."""

    jitter: float = setting(0.029, ge=0.0, le=0.5, doc="Std of each box edge as a fraction of the box height")
    miss_rate: float = setting(0.047, ge=0.0, le=1.0, doc="Probability of missing a fully visible, near person")
    miss_occlusion: float = setting(2.15, ge=0.0, le=4.0,
                                    doc="Extra miss probability as occlusion grows: + miss_occlusion·(1 - unoccluded share)²")
    min_visibility: float = setting(0.15, ge=0.0, le=1.0, doc="People whose unoccluded share (of the part inside the image) is below this are never detected")
    miss_per_m: float = setting(0.92, ge=0.0, le=1.0, unit="1/m",
                                doc="Extra miss probability per metre beyond distance_ref_m")
    distance_ref_m: float = setting(5.7, ge=0.0, le=50.0, unit="m", doc="Distance up to which distance adds no misses")
    miss_near_per_m: float = setting(0.73, ge=0.0, le=1.0, unit="1/m",
                                     doc="Extra miss probability per metre nearer than near_ref_m (a person filling the view)")
    near_ref_m: float = setting(2.0, ge=0.0, le=10.0, unit="m", doc="Distance below which nearness adds misses")
    max_distance_m: float = setting(9.0, gt=0.0, le=50.0, unit="m", doc="People farther than this are never detected")
    min_box_height_px: float = setting(24.0, ge=0.0, le=1000.0, unit="px", doc="Boxes shorter than this are never detected")
    false_positive_rate: float = setting(0.017, ge=0.0, le=5.0, doc="Mean false-positive boxes per frame (Poisson)")
    border_px: float = setting(4.0, ge=0.0, le=200.0, unit="px",
                               doc="A box this close to the image border counts as truncated")
    border_miss: float = setting(0.0, ge=0.0, le=1.0, doc="Extra miss probability of a box cut at the top, or cut at the "
                                                            "bottom with under half the person in view")
    side_cut_share_50: float = setting(0.495, ge=0.0, le=1.0,
                                       doc="A person cut by the image's left or right side is found half the time with this "
                                           "share of their width in the image (SSDLite on TUD-Stadtmitte: bench/truncation.py); "
                                           "0 never misses for a side cut")
    side_cut_spread: float = setting(0.08, ge=0.0, le=1.0,
                                     doc="Width of the logistic of that recall over the share (0: a step at side_cut_share_50)")
    score_noise: float = setting(0.05, ge=0.0, le=1.0, doc="Std of the detection score")
