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
