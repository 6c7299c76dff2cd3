"""Build models/ssdlite_person_int8.onnx: the packaged SSDLite detector statically quantised to int8.

    python tools/quantize_detector.py [--data ../shared/data] [--out models/ssdlite_person_int8.onnx]

Static quantisation (onnxruntime.quantization.quantize_static, QDQ format, per-channel int8
weights, uint8 activations) needs calibration images to fix each activation's range. They are
read at export time from the shared evaluation data: every fourth TUD-Stadtmitte frame (2, 6,
10, ...), the PCL corridor frame and the astronaut; they never enter the repository, only the
model does. The other three quarters of TUD-Stadtmitte are never seen by the calibration, so
``bench/detector.py --int8`` can score the two models on frames the calibration did not use
as well as on all 179.

The model is preprocessed first (onnxruntime's ``quant_pre_process``: shape inference and graph
optimisation), as onnxruntime's documentation recommends before static quantisation.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from common.config.perception import INT8_MODEL, PACKAGED_MODEL, DetectorSection  # noqa: E402
from workstation_side.detection.ssdlite import SsdLiteDetector  # noqa: E402

#: TUD-Stadtmitte frames the calibration reads (the rest are held out for scoring).
CALIBRATION_TUD = range(2, 180, 4)


def calibration_images(data: Path) -> list[np.ndarray]:
    """BGR images to calibrate on; ValueError naming the folder if none is there."""
    files = [data / "tud_stadtmitte" / "frames" / f"{f:06d}.jpg" for f in CALIBRATION_TUD]
    files += [data / "pcl_five_people" / "rgb.png", data / "images" / "astronaut.png"]
    images = [img for img in (cv2.imread(str(f)) for f in files if f.is_file()) if img is not None]
    if not images:
        raise ValueError(f"no calibration images under {data} (expected tud_stadtmitte/frames, pcl_five_people)")
    return images


class _Frames:
    """onnxruntime's CalibrationDataReader protocol over heeler's own preprocessing."""

    def __init__(self, images: list[np.ndarray], detector: SsdLiteDetector) -> None:
        self._feeds = iter([{detector.input_name: detector.preprocess(img)[0].copy()} for img in images])

    def get_next(self) -> dict | None:
        return next(self._feeds, None)


def quantize(data: Path, out: Path) -> Path:
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    detector = SsdLiteDetector(DetectorSection())
    images = calibration_images(data)
    with tempfile.TemporaryDirectory() as tmp:
        prepared = Path(tmp) / "prepared.onnx"
        quant_pre_process(str(PACKAGED_MODEL), str(prepared), skip_symbolic_shape=True)  # static shapes
        quantize_static(str(prepared), str(out), _Frames(images, detector), quant_format=QuantFormat.QDQ,
                        per_channel=True, activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
                        calibrate_method=CalibrationMethod.Percentile)
    digest = hashlib.sha256(out.read_bytes()).hexdigest()
    print(f"wrote {out} ({out.stat().st_size} bytes, sha256 {digest}) calibrated on {len(images)} images")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data", help="the shared data folder")
    ap.add_argument("--out", type=Path, default=INT8_MODEL, help="where to write the int8 model")
    args = ap.parse_args()
    quantize(args.data, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
