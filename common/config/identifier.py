"""Configuration of the target identifier (paper §3 and §4.1, with heeler's corrections)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from common.config.loader import section, setting


@dataclass(frozen=True)
class IdentitySection:
    """The identity mode (DESIGN §3b): where a person can be, what they look like, who they are not."""

    walk_speed_max: float = setting(2.0, gt=0.0, le=10.0, unit="m/s",
                                    doc="A hidden target walks at most this fast: after a loss, only people within "
                                        "this speed times the time elapsed (plus noise) of where it was can be it")
    walk_accel_max: float = setting(1.5, gt=0.0, le=20.0, unit="m/s²",
                                    doc="A walker changes velocity at most this fast (see velocity_change_max)")
    velocity_change_max: float = setting(1.0, gt=0.0, le=10.0, unit="m/s",
                                         doc="A walker's velocity differs from its last measured one by at most this "
                                             "(stopping, turning a corner, speeding up): after a loss, only people "
                                             "within this times the time elapsed (early on: half walk_accel_max "
                                             "times its square) of where its course would have taken it can be it")
    velocity_noise: float = setting(0.3, ge=0.0, le=5.0, unit="m/s",
                                    doc="Uncertainty of the target's last measured velocity (its share of the "
                                        "reachable region grows with the time elapsed)")
    reach_sigmas: float = setting(3.0, gt=0.0, le=10.0,
                                  doc="Measurement noise allowed on top of the walking limits, in standard "
                                      "deviations of the positions' covariances")
    window_s: float = setting(0.3, gt=0.0, le=10.0, unit="s",
                              doc="Appearance evidence is averaged over about this long (time, not frames: the "
                                  "frame rate varies); a candidate is decided on only after this much of it")
    min_evidence_frames: int = setting(2, ge=1, le=100, unit="frames",
                                       doc="...and at least this many frames of it")
    accept_score: float = setting(0.5, ge=0.0, le=1.0,
                                  doc="The followed track looks like the target as usual (is learnt from, and the "
                                      "people beside it are proven somebody else) when its score reaches this, or "
                                      "(if less) the target's own usual score less the margin")
    usual_s: float = setting(3.0, gt=0.0, le=600.0, unit="s",
                             doc="The target's own usual score is the median score the model gives its looks of the "
                                 "last this long (followed, seen clearly): beside a look-alike the model is less sure "
                                 "of the target too")
    margin: float = setting(0.15, ge=0.0, le=1.0,
                            doc="A candidate's windowed score must beat every other reachable candidate's by this, "
                                "and not be refuted by its looks (reject_score); otherwise nobody is named and the "
                                "robot searches")
    meet_s: float = setting(1.0, gt=0.0, le=10.0, unit="s",
                            doc="People within reach of the target's place within this long are near enough for a "
                                "tracker to swap them with it: when the target's track is refuted by its looks, those "
                                "met in the last usual_s are no longer proven somebody else")
    reject_score: float = setting(0.2, ge=0.0, le=1.0,
                                  doc="The followed track whose windowed appearance score, seen clear of others, is "
                                      "below this (and below the target's usual score less the margin) is someone "
                                      "else (the tracker gave them the target's track); a candidate below that bar is "
                                      "never re-identified")
    height_bound_m: float = setting(0.1, gt=0.0, le=2.0, unit="m",
                                    doc="Height difference at which the height similarity reaches 0")
    height_span_s: float = setting(1.0, gt=0.0, le=60.0, unit="s",
                                   doc="A person's height is the median of their measured heights over this long "
                                       "(one frame's is a few cm off; a look-alike may differ by 3)")
    init_thresholds: tuple[float, float, float, float] = setting(
        (0.5, 0.5, 0.5, 0.8), ge=0.0, le=1.0,
        doc="Initial samples: similarities >= these (head, torso, legs, height: within 2 cm) are the target")
    floor_sigma_m: float = setting(0.1, gt=0.0, le=5.0, unit="m",
                                   doc="Without a floor tracker: standard deviation of a position measured from depth")
    range_sigma: float = setting(0.15, gt=0.0, le=1.0,
                                 doc="Without a floor tracker or depth: relative standard deviation of a distance "
                                     "ranged from the box's height and a person's height")
    nominal_height_m: float = setting(1.7, gt=0.5, le=2.5, unit="m",
                                      doc="Height assumed to range a person without depth before the target's is known")
    brightness: Literal["absolute", "relative"] = setting(
        "absolute", doc="How the appearance bins achromatic pixels (black, grey, white clothes, hair): absolute: by "
                        "their brightness; relative: by their brightness over the person's own brightest tenth "
                        "(skin, a light shirt), so the same cloth under another light falls in the same bins")


@dataclass(frozen=True)
class IdentifierSection:
    """Features, the online-boosting classifier and the decision rules of the target identifier."""

    mode: Literal["paper", "identity"] = setting(
        "identity", doc="paper: OzaBoost over color, height, location and IoU with heeler's rules (the paper's "
                     "comparison); identity: continuity of the floor track, reachability after a loss, "
                     "re-identification by appearance (DESIGN §3b)")
    identity: IdentitySection = section(IdentitySection, doc="The identity mode's reachability and appearance decisions")
    learners: int = setting(40, ge=1, le=1000, doc="Weak learners (decision stumps) in the OzaBoost classifier")
    seed: int = setting(0, ge=0, doc="Seed of the initial samples and of OzaBoost's Poisson draws")
    two_features: bool = setting(False,
                                 doc="Classify on color + height only (the paper's comparison with Koide et al.)")
    init_thresholds: tuple[float, float, float, float] = setting(
        (0.3, 0.7, 0.85, 0.5), ge=0.0, le=1.0,
        doc="Initial samples: f >= these (color, height, location, IoU) are the target (paper §4.1)")
    init_positives: int = setting(100, ge=0, le=100000, doc="Random target samples the classifier starts from")
    init_negatives: int = setting(100, ge=0, le=100000, doc="Random non-target samples the classifier starts from")
    height_bound_m: float = setting(0.20, gt=0.0, le=2.0, unit="m",
                                    doc="Height difference at which f2 reaches 0 (eq. 7)")
    angle_bound_deg: float = setting(30.0, gt=0.0, le=180.0, unit="deg",
                                     doc="Horizontal-angle difference at which f3 reaches 0 (eq. 9)")
    training_frames: int = setting(10, ge=1, le=10000, unit="frames",
                                   doc="Frames after selection in which the selected track is taken as the target")
    window_frames: int = setting(8, ge=1, le=1000, unit="frames",
                                 doc="Per-track height and color matches are averaged over about this many frames")
    switch_margin: float = setting(0.25, ge=0.0, le=1.0,
                                   doc="A track whose windowed height match beats the followed one's by this takes over")
    accept_score: float = setting(0.5, ge=0.0, le=1.0, doc="Minimum classifier score for a person to be the target")
    reid_frames: int = setting(3, ge=1, le=1000, unit="frames",
                               doc="Consecutive frames a candidate must score as the target to be re-identified")
    lost_angle_rate_deg: float = setting(0.5, ge=0.0, le=30.0, unit="deg/frame",
                                         doc="While lost, the target may have moved this much further per frame unseen")
    lost_location_frames: int = setting(90, ge=1, le=100000, unit="frames",
                                        doc="After this long lost, location and IoU no longer count")
    lost_range_rate_m: float = setting(0.1, gt=0.0, le=10.0, unit="m/frame",
                                       doc="While lost, the target's distance may have changed this much per frame "
                                           "(plus 0.3 m; walking and the robot's own motion, at 30 fps): its own track "
                                           "coming back farther off than that is someone else the tracker gave its id")
    color_veto: float = setting(0.1, ge=0.0, le=1.0,
                                doc="A followed track, clear of other boxes, whose color matches the target's less "
                                    "than this is someone else (the tracker moved the id onto another shirt); 0 = off")
    color_veto_frames: float = setting(6.0, ge=1.0, le=10000.0, unit="frames",
                                       doc="For this long (nominal 30 fps frames) before the veto applies")
    update_margin: float = setting(0.15, ge=0.0, le=1.0,
                                   doc="Learn a frame only if the target outscores everyone else by this")
    overlap_ambiguous: float = setting(0.3, ge=0.0, le=1.0,
                                       doc="A frame whose target box overlaps another box more than this (mIoU) is not learnt")
    height_memory: int = setting(60, ge=1, le=100000, unit="frames",
                                 doc="The target's height is the median of its last this-many confirmed heights")
    roi: tuple[float, float, float, float] = setting(
        (0.25, 0.18, 0.75, 0.5), ge=0.0, le=1.0,
        doc="Upper-body color ROI as fractions of the box: u_min, v_min, u_max, v_max")
    roi_size: tuple[int, int] = setting((16, 24), ge=2, le=256, unit="px",
                                        doc="Every ROI is resampled to this width, height before the color test")
    saturation_min: int = setting(60, ge=0, le=255,
                                  doc="Pixels less saturated than this are achromatic (black/grey/white)")
    value_min: int = setting(50, ge=0, le=255, doc="Pixels darker than this are achromatic whatever their hue")
    hue_bins: int = setting(18, ge=2, le=180, doc="Hue bins of the chromatic part of the color model")
    value_bins: int = setting(8, ge=2, le=256, doc="Brightness bins of the achromatic part of the color model")
    color_min_mass: float = setting(0.15, gt=0.0, le=1.0,
                                    doc="A color bin belongs to the target if it holds at least this share of its ROI "
                                        "(much less lets the skin-hued bins of hands and neck match red and orange shirts)")
    color_rate: float = setting(0.05, ge=0.0, le=1.0, doc="Online update rate of the color model per confirmed frame")
    depth_stride: int = setting(2, ge=1, le=16, unit="px",
                                doc="Distances read every n-th depth pixel of a box's torso patch (1 = all)")
    min_box_px: float = setting(8.0, ge=1.0, le=1000.0, unit="px",
                                doc="Boxes narrower or lower than this have no color feature")

    def __post_init__(self) -> None:
        u0, v0, u1, v1 = self.roi
        if not (u0 < u1 and v0 < v1):
            raise ValueError(f"roi = {list(self.roi)}: needs u_min < u_max and v_min < v_max")
