"""What a detector is, and the onnxruntime part every ONNX detector shares.

An ONNX detector is three steps, kept apart so ``bench/detector.py`` can time each:
``preprocess`` (image → network tensor, plus the geometry that maps network pixels back),
``infer`` (one onnxruntime run) and ``postprocess`` (numpy: clip, threshold, NMS).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np

from common.config.perception import DetectorSection
from common.errors import ModelError
from workstation_side.detection.boxes import nms
from workstation_side.detection.types import Detections

EXPORT_COMMAND = 'pip install -e ".[export]" && python tools/export_detector.py'


class Detector(Protocol):
    """Finds people in a BGR uint8 image."""

    def detect(self, bgr: np.ndarray) -> Detections:
        ...


@dataclass(frozen=True)
class InputGeometry:
    """How the network input relates to the image: ``u = (x_net - pad_x) / scale_x`` (same for v)."""

    width: int
    height: int
    scale_x: float
    scale_y: float
    pad_x: float = 0.0
    pad_y: float = 0.0

    def to_image(self, net_boxes: np.ndarray) -> np.ndarray:
        """Boxes (N, 4) in network-input pixels → image pixels, clipped to the image."""
        b = np.asarray(net_boxes, dtype=np.float64).reshape(-1, 4)
        scale = np.array([self.scale_x, self.scale_y, self.scale_x, self.scale_y])
        pad = np.array([self.pad_x, self.pad_y, self.pad_x, self.pad_y])
        out = (b - pad) / scale
        limit = np.array([self.width, self.height, self.width, self.height], dtype=np.float64)
        return np.clip(out, 0.0, limit)


def open_session(path: Path, threads: int, *, hint: str, spinning: bool = False):
    """An onnxruntime CPU session on ``path``; ModelError (with ``hint``) if it is missing or unreadable.

    ``spinning``: whether onnxruntime's intra-op worker threads busy-wait for work between and
    after runs (``session.intra_op.allow_spinning``, onnxruntime's default on). Spinning trades CPU
    for wake-up latency; on a two-core machine the spinning worker takes the core the decoders and
    the rest of perception need (bench/detector.py measures both).
    """
    import onnxruntime as ort

    if not path.is_file():
        raise ModelError(f"{path}: model file not found; {hint}")
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3
    options.add_session_config_entry("session.intra_op.allow_spinning", "1" if spinning else "0")
    options.add_session_config_entry("session.inter_op.allow_spinning", "1" if spinning else "0")
    try:
        return ort.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own pybind types for bad files
        raise ModelError(f"{path}: not a readable ONNX model ({type(exc).__name__}: {exc}); {hint}") from None


def check_bgr(image: np.ndarray) -> np.ndarray:
    """The image itself if it is an (H, W, 3) uint8 BGR array; ValueError otherwise."""
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        got = f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray) else type(image).__name__
        raise ValueError(f"expected an (H, W, 3) uint8 BGR image, got {got}")
    return image


class OnnxDetector:
    """Shared by the ONNX detectors: the session, the input size and the final NMS."""

    #: What to tell a user whose model file is missing or wrong.
    hint = EXPORT_COMMAND
    #: Input layout: [1, H, W, 3] (TensorFlow's) or [1, 3, H, W] (PyTorch's).
    channels_last = True

    def __init__(self, cfg: DetectorSection) -> None:
        self.cfg = cfg
        self.path = cfg.model_path
        self.session = open_session(self.path, cfg.threads, hint=self.hint, spinning=cfg.spinning)
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        self.input_width, self.input_height = self._input_size(inp.shape)

    # -- the three steps; subclasses provide the two that depend on the model's layout --

    def preprocess(self, bgr: np.ndarray) -> tuple[np.ndarray, InputGeometry]:
        raise NotImplementedError

    def infer(self, tensor: np.ndarray) -> Sequence[np.ndarray]:
        """One onnxruntime run; the model's outputs in declaration order."""
        return self.session.run(None, {self.input_name: tensor})

    def postprocess(self, outputs: Sequence[np.ndarray], geometry: InputGeometry) -> Detections:
        raise NotImplementedError

    def detect(self, bgr: np.ndarray) -> Detections:
        """People in one BGR uint8 image: boxes in image pixels and person scores."""
        tensor, geometry = self.preprocess(check_bgr(bgr))
        return self.postprocess(self.infer(tensor), geometry)

    # -- helpers --

    def _spatial_dims(self, shape: Sequence) -> tuple[object, object]:
        """(height, width) entries of the model's input shape, after checking its 3 colour channels."""
        channel, height, width = (3, 1, 2) if self.channels_last else (1, 2, 3)
        if shape[channel] != 3:
            layout = "[1, H, W, 3] (RGB, channels last)" if self.channels_last else "[1, 3, H, W] (RGB, channels first)"
            raise self.wrong_model(f"input shape {shape} is not {layout}")
        return shape[height], shape[width]

    def _input_size(self, shape: Sequence) -> tuple[int, int]:
        if len(shape) != 4:
            raise self.wrong_model(f"input {self.input_name!r} has shape {shape}, expected 4 dimensions")
        model_h, model_w = self._spatial_dims(shape)
        size = []
        for model_dim, wanted, key in ((model_w, self.cfg.input_width, "input_width"),
                                       (model_h, self.cfg.input_height, "input_height")):
            static = isinstance(model_dim, int) and model_dim > 0
            if static and wanted and wanted != model_dim:
                raise self.wrong_model(f"the model takes {model_dim} px but detector.{key} = {wanted}")
            if not static and not wanted:
                raise self.wrong_model(f"the model's input size is not fixed; set detector.{key}")
            size.append(int(model_dim) if static else wanted)
        return size[0], size[1]

    def wrong_model(self, why: str) -> ModelError:
        return ModelError(f"{self.path}: not the model {type(self).__name__} expects: {why}; {self.hint}")

    def select(self, net_boxes: np.ndarray, scores: np.ndarray, geometry: InputGeometry) -> Detections:
        """Threshold, map to image pixels and suppress overlaps: the common end of postprocessing."""
        keep = scores >= self.cfg.score_threshold
        boxes = geometry.to_image(net_boxes[keep])
        kept_scores = scores[keep].astype(np.float64)
        order = nms(boxes, kept_scores, self.cfg.nms_iou, self.cfg.max_detections)
        return Detections(boxes[order], kept_scores[order])
