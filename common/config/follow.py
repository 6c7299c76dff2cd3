"""Configuration of following a person: the perception stage's selection and the follow controller."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from common.config.loader import setting


@dataclass(frozen=True)
class PerceptionSection:
    """How perception picks the target when nobody clicks, and which tracks the identifier sees."""

    auto_select: Literal["off", "nearest"] = setting(
        "off", doc="off: wait for target/select; nearest: at start, select the nearest person near the image centre")
    auto_select_frames: int = setting(15, ge=1, le=10000, unit="frames",
                                      doc="Auto-select once the same person has been the candidate this many frames "
                                          "in a row (its track is steady)")
    centre_band: float = setting(0.5, gt=0.0, le=1.0,
                                 doc="\"Near the image centre\": box centre within this fraction of the image width "
                                     "around the middle (wider: the most central person is taken)")
    confirmed_only: bool = setting(True, doc="Give the identifier only confirmed tracks (min_hits matches), "
                                             "not tentative ones that may be false positives")
    coast_frames: int = setting(2, ge=0, le=30, unit="frames",
                                doc="When the detector misses the target for up to this many frames, report where its "
                                    "coasting track is predicted (TargetState predicted = true; state stays lost)")
    select_retry_frames: int = setting(5, ge=0, le=300, unit="frames",
                                       doc="A selection that finds nobody (a click where the detector missed the "
                                           "person in that one frame) is tried on this many more frames before it "
                                           "is refused")
    reconfirm_gap_s: float = setting(0.5, gt=0.0, le=60.0, unit="s",
                                     doc="After no frame for this long (a lost link), the first frame that tracks the "
                                         "target again is a re-confirmation: a Resume, so a robot that latched its "
                                         "link-loss stop follows again")


@dataclass(frozen=True)
class ControlSection:
    """The follow controller: distance keeping, turning toward the target, limits and the search behaviour."""

    follow_distance_m: float = setting(2.0, ge=0.3, le=10.0, unit="m",
                                       doc="Distance to keep from the target (along its trail), as the paper's "
                                           "robot (~2 m): beyond the LiDAR slow-down zone (1.25 m), and far enough "
                                           "back that a person crossing between passes ahead of the robot")
    speed_feedforward: float = setting(1.0, ge=0.0, le=1.5,
                                       doc="Share of the target's own walking speed (from its trail) added to the "
                                           "forward command, so the distance is kept without a lag growing with speed")
    distance_gain: float = setting(1.0, gt=0.0, le=10.0, unit="1/s",
                                   doc="Forward speed per metre of distance beyond follow_distance_m")
    angle_gain: float = setting(2.0, gt=0.0, le=20.0, unit="1/s",
                                doc="Turn rate per radian of target angle")
    angle_deadband_deg: float = setting(1.0, ge=0.0, le=30.0, unit="deg",
                                        doc="Target angles smaller than this give no turn (box jitter)")
    slow_turn_deg: float = setting(35.0, gt=0.0, le=90.0, unit="deg",
                                   doc="Forward speed shrinks linearly to 0 as the target angle grows to this")
    max_linear: float = setting(1.0, gt=0.0, le=5.0, unit="m/s", doc="Forward speed limit")
    max_reverse: float = setting(0.0, ge=0.0, le=2.0, unit="m/s",
                                 doc="Backing-off speed limit when the target is nearer than follow_distance_m (0: never back up)")
    max_angular: float = setting(1.2, gt=0.0, le=10.0, unit="rad/s", doc="Turn rate limit")
    accel_linear: float = setting(0.8, gt=0.0, le=20.0, unit="m/s²", doc="Commanded forward speed rises at most this fast")
    decel_linear: float = setting(2.0, gt=0.0, le=50.0, unit="m/s²", doc="Commanded forward speed falls at most this fast")
    accel_angular: float = setting(3.0, gt=0.0, le=50.0, unit="rad/s²", doc="Commanded turn rate changes at most this fast")
    trail: bool = setting(True, doc="Drive along the target's trail (sightings put in the odometry frame) instead of "
                                    "straight at the target, which cuts corners into walls")
    lookahead_m: float = setting(0.8, gt=0.05, le=5.0, unit="m",
                                 doc="Steer at the trail point this far ahead of the robot (pure pursuit of the trail)")
    max_target_speed: float = setting(2.0, gt=0.0, le=10.0, unit="m/s",
                                      doc="A sighting implying the target moved faster than this (plus 0.3 m) since the "
                                          "last one is a bad depth reading (a wall behind a half-hidden person): not used")
    estimate_distance: bool = setting(True, doc="Without valid depth, estimate the distance from the box and the "
                                                "target's learnt height instead of stopping")
    hold_distance_s: float = setting(0.5, ge=0.0, le=10.0, unit="s",
                                     doc="Without depth or an estimate, keep using the last distance for this long")
    lost_coast_s: float = setting(0.25, ge=0.0, le=5.0, unit="s",
                                  doc="A target lost for less than this is still steered at (one-frame misses); "
                                      "forward speed drops to zero at once after it")
    coast_walking_s: float = setting(2.0, ge=0.0, le=30.0, unit="s",
                                     doc="A target lost while walking (hidden behind someone passing) is followed on "
                                         "where its walk leads, at its pace, for up to this long, so the robot keeps "
                                         "its distance instead of stopping and falling behind (0: stop at once)")
    search: bool = setting(True, doc="After losing the target, turn slowly toward where it was last seen")
    search_delay_s: float = setting(0.5, ge=0.0, le=60.0, unit="s", doc="Stand still this long before searching")
    search_rate: float = setting(0.35, gt=0.0, le=3.0, unit="rad/s", doc="Turn rate while searching")
    search_speed: float = setting(0.5, ge=0.0, le=2.0, unit="m/s",
                                  doc="While searching, also drive along the trail to where the target was last seen "
                                      "at this speed, or at the target's own walking pace when that was faster "
                                      "(within max_linear), then look the way it was going (0: only turn); a target "
                                      "that turned a corner is found again only from the corner")
    search_blocked_s: float = setting(2.0, gt=0.0, le=60.0, unit="s",
                                      doc="Searching along the trail, a robot that came no nearer where the target was "
                                          "last seen (by 0.1 m) for this long is blocked (a wall, someone standing "
                                          "there, the safety layer holding it): it turns and looks from there instead")
    search_scan_age_s: float = setting(0.5, gt=0.0, le=10.0, unit="s",
                                       doc="Searching, the LiDAR scan is read when it is at most this old (by the "
                                           "robot's stamps): the walk-on toward where the target was walking stops "
                                           "asking to drive where the scan shows the way closed inside the stop "
                                           "zone, and the turn after it is toward where the target can be, walked "
                                           "on past the wall; with no scan that fresh, as without a LiDAR")
    search_max_s: float = setting(15.0, ge=0.0, le=600.0, unit="s",
                                  doc="Give up searching after this long of the robot's stamps (then stand still)")
    target_timeout_s: float = setting(0.5, gt=0.0, le=10.0, unit="s",
                                      doc="No verdict on a frame newer than this, by the robot's stamps (the frames' against odometry's): perception is gone or too far behind, stand still")
    rate_hz: float = setting(20.0, ge=5.0, le=200.0, unit="Hz",
                             doc="cmd_vel is published at least this often (on odometry and on every target message); "
                                 "the robot's watchdog stops the base when it stops coming")

    def __post_init__(self) -> None:
        if self.search_delay_s >= self.search_max_s and self.search and self.search_max_s > 0:
            raise ValueError(f"search_delay_s = {self.search_delay_s} must be below search_max_s = {self.search_max_s}")
