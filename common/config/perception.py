"""Configuration of the person detector and the multi-person tracker."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from common.config.loader import setting

REPO = Path(__file__).resolve().parents[2]
PACKAGED_MODEL = REPO / "models" / "ssdlite_person.onnx"
INT8_MODEL = REPO / "models" / "ssdlite_person_int8.onnx"  # tools/quantize_detector.py


@dataclass(frozen=True)
class DetectorSection:
    """Which person detector runs, on how many threads, and how its raw output is filtered."""

    kind: Literal["ssdlite", "yolo", "oracle"] = setting(
        "ssdlite", doc="ssdlite: the packaged SSDLite-MobileNetV2 person model; yolo: your own YOLOv8-style "
                       "ONNX model; oracle: the simulator's truth boxes with noise")
    model: Path | None = setting(None, doc="ONNX model file; none = the packaged models/ssdlite_person.onnx; "
                                           "\"int8\" = its int8 quantisation models/ssdlite_person_int8.onnx "
                                           "(docs/detection.md); yolo needs a path")
    threads: int = setting(2, ge=1, le=64, doc="onnxruntime intra-op threads (bench/detector.py measures 1 and 2)")
    spinning: bool = setting(False, doc="onnxruntime's worker threads busy-wait for work "
                                        "(session.intra_op.allow_spinning); off leaves the cores to the rest")
    overlap: bool = setting(False, doc="Live (frames from the wire, not lockstep): detect the newest frame on a "
                                       "thread of its own while the frame detected before it is tracked and "
                                       "identified on another. Off by default: on the shared two-core machine at "
                                       "load 11-17 it cost more CPU a frame and its frames per second moved both "
                                       "ways with the load (bench/detector.py --live-only; docs/detection.md); "
                                       "it pays where a core is idle while the detector runs")
    score_threshold: float = setting(0.3, gt=0.0, lt=1.0, doc="Keep boxes whose person score is at least this")
    nms_iou: float = setting(0.6, gt=0.0, le=1.0, doc="Non-maximum suppression drops a box overlapping a "
                                                      "better one by more than this IoU (0.6 as the original graph)")
    max_detections: int = setting(100, ge=1, le=10000, doc="Keep at most this many boxes per image, best first")
    input_width: int = setting(0, ge=0, le=8192, unit="px", doc="Network input width; 0 = the model's own")
    input_height: int = setting(0, ge=0, le=8192, unit="px", doc="Network input height; 0 = the model's own")
    class_index: int = setting(0, ge=0, le=9999, doc="yolo: the class column that means person (0 in COCO)")

    def __post_init__(self) -> None:
        if self.kind == "yolo" and (self.model is None or self.names_int8):
            raise ValueError('kind = "yolo" needs model = "<path to your .onnx>"')

    @property
    def names_int8(self) -> bool:
        """``model = "int8"``: the packaged model's int8 quantisation (a bare name, not a file)."""
        return self.model is not None and self.model.name == "int8" and not self.model.suffix

    @property
    def model_path(self) -> Path:
        """The model file this section names, the packaged SSDLite model by default."""
        if self.names_int8:
            return INT8_MODEL
        return self.model if self.model is not None else PACKAGED_MODEL


@dataclass(frozen=True)
class TrackerSection:
    """How detections are linked into tracks whose ids survive short misses and crossings."""

    kind: Literal["image", "floor"] = setting(
        "floor", doc="image: boxes tracked in the image (a Kalman filter on the box); floor: people tracked on the "
                     "floor in the odometry frame (metres, constant velocity), associated by floor distance, image "
                     "overlap and appearance, coasting while hidden or out of view (docs/tracking.md)")
    cost: Literal["iou", "centre"] = setting(
        "iou", doc="Association cost between a track's predicted box and a detection: 1 − IoU, or the "
                   "centre distance in units of the predicted box height")
    min_iou: float = setting(0.2, gt=0.0, le=1.0, doc="iou: a pair overlapping less than this is never matched")
    max_centre_distance: float = setting(0.6, gt=0.0, le=10.0, unit="box heights",
                                         doc="centre: a pair farther apart than this is never matched")
    new_track_score: float = setting(0.5, gt=0.0, le=1.0,
                                     doc="Detections below this score only continue tracks, matched after the "
                                         "confident ones; they never start a track")
    min_hits: int = setting(2, ge=1, le=100,
                            doc="A track is confirmed after this many matched frames (2 is enough against one-frame "
                                "false positives; each more delays every re-entering person by a frame)")
    max_misses: int = setting(10, ge=0, le=1000, unit="frames",
                              doc="A confirmed track survives this many frames without a detection")
    position_noise: float = setting(0.05, gt=0.0, le=10.0, unit="box sizes",
                                    doc="Kalman process noise of the box centre and size per frame")
    velocity_noise: float = setting(0.00625, gt=0.0, le=10.0, unit="box sizes/frame",
                                    doc="Kalman process noise of the box velocity per frame")
    measurement_noise: float = setting(0.15, gt=0.0, le=10.0, unit="box sizes",
                                       doc="Kalman measurement noise of a detected box")
    # -- the floor tracker (kind = "floor") ---------------------------------------------------------------
    coast_s: float = setting(2.0, ge=0.0, le=60.0, unit="s",
                             doc="floor: a confirmed track unseen (hidden or out of view) survives this long, coasting "
                                 "on the floor, and is given back to the person who reappears where it could be")
    accel_sigma: float = setting(1.5, gt=0.0, le=20.0, unit="m/s²",
                                 doc="floor: how hard a person may change their velocity (white-acceleration noise of the "
                                     "constant-velocity filter); sets how fast a coasting track's gate grows")
    initial_speed_sigma: float = setting(1.0, gt=0.0, le=10.0, unit="m/s",
                                         doc="floor: velocity uncertainty of a new track (a walker's speed)")
    max_speed: float = setting(2.5, gt=0.0, le=20.0, unit="m/s",
                               doc="floor: a track's speed is held to this (a brisk walk; a jump in position is not a run)")
    gate_chi2: float = setting(9.21, gt=0.0, le=1000.0,
                               doc="floor: a detection farther than this squared Mahalanobis distance from a track's "
                                   "predicted floor position never continues it (9.21 = 99 % for 2 dof)")
    floor_weight: float = setting(1.0, ge=0.0, le=10.0, doc="floor: weight of the floor distance in the association cost")
    overlap_weight: float = setting(1.0, ge=0.0, le=10.0,
                                    doc="floor: weight of 1 − IoU with the track's predicted box in the association cost")
    appearance_weight: float = setting(1.0, ge=0.0, le=10.0,
                                       doc="floor: weight of the appearance distance in the association cost")
    continue_limit: float = setting(0.55, gt=0.0, le=10.0,
                                    doc="floor: a recent track continues with a detection only if their mean of "
                                        "1 − IoU and appearance distance is below this")
    cost_limit: float = setting(0.5, gt=0.0, le=10.0,
                                doc="floor: a track is given a detection by floor distance and appearance only if "
                                    "their weighted mean is below this")
    reid_distance: float = setting(0.45, gt=0.0, le=1.0,
                                   doc="floor: a track not seen for max_misses frames is given back only to a "
                                       "detection whose appearance distance is below this")
    depth_noise_k: float = setting(0.0015, ge=0.0, le=0.1, unit="1/m",
                                   doc="floor: depth noise σ = k·z² of the camera (structured light)")
    body_sigma_m: float = setting(0.08, gt=0.0, le=1.0, unit="m",
                                  doc="floor: spread of a person's visible surface around their axis (σ of every cue)")
    body_radius_m: float = setting(0.12, ge=0.0, le=1.0, unit="m",
                                   doc="floor: a person's axis lies this far behind the surface the camera sees")
    edge_sigma: float = setting(0.04, gt=0.0, le=1.0, unit="box heights",
                                doc="floor: σ of a box's top or bottom edge (foot-point and head-top cues)")
    centre_sigma: float = setting(0.08, gt=0.0, le=1.0, unit="box widths", doc="floor: σ of a box's centre column")
    nominal_height_m: float = setting(1.70, gt=0.5, le=2.5, unit="m",
                                      doc="floor: height of a person whose own is not learnt yet (head-top cue)")
    nominal_height_sigma_m: float = setting(0.09, gt=0.0, le=1.0, unit="m",
                                            doc="floor: σ of the nominal height (adults)")
    learnt_height_sigma_m: float = setting(0.04, gt=0.0, le=1.0, unit="m", doc="floor: σ of a track's learnt height")
    cut_margin_px: float = setting(2.0, ge=0.0, le=100.0, unit="px",
                                   doc="floor: a box edge this close to the image border is cut (no foot point or head top)")
    separation_m: float = setting(0.4, gt=0.0, le=2.0, unit="m",
                                  doc="floor: two people side by side have their axes at least this far apart "
                                      "(shoulders); overlapping boxes closer than this at one depth read one person's "
                                      "depth, so neither depth is trusted as the box's own")
    max_width_m: float = setting(0.9, gt=0.1, le=5.0, unit="m",
                                 doc="floor: no one person is wider (arms and bag included): a depth that makes a box "
                                     "wider than this is the background's, not the person's")
    height_samples: int = setting(30, ge=1, le=10000,
                                  doc="floor: a track's height is the median of its last this-many measured heights")
    detection_rate_prior: float = setting(0.8, gt=0.0, lt=1.0,
                                          doc="floor: how often the detector finds a person in full view, before a "
                                              "track has shown its own rate (its frames seen, weighted by how visible it was)")
    detection_rate_gain: float = setting(0.1, gt=0.0, le=1.0,
                                         doc="floor: how fast a track's detection rate follows its fully visible frames "
                                             "(the weight of one frame in the running rate)")
    miss_weight: float = setting(0.1, ge=0.0, le=10.0, unit="cost per unit log-odds",
                                 doc="floor: how much a track's chance of being missed this frame (hidden behind a nearer "
                                     "person, cut by the image border, seldom detected) lowers its cost of taking no box; "
                                     "a track likely missed takes only a box that fits it well. 0: every track alike")
