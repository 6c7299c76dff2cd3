"""The packaged SSDLite person detector on real images, its config and its failure modes."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from common.config import load_config
from common.config.perception import INT8_MODEL, PACKAGED_MODEL, DetectorSection
from common.errors import ConfigError, ModelError
from conftest import data_path
from workstation_side.detection import EXPORT_COMMAND, make_detector
from workstation_side.detection.boxes import iou_matrix

# The five people of pcl_five_people/rgb.png, labelled by hand on a pixel grid (u_min, v_min, u_max, v_max).
FIVE_PEOPLE = np.array([
    [15, 63, 150, 480],     # green shirt, left
    [143, 97, 243, 480],    # navy top, curly hair
    [280, 103, 373, 440],   # white shirt
    [363, 103, 470, 460],   # grey shirt
    [460, 50, 603, 480],    # dark shirt, right
], dtype=float)


@pytest.fixture(scope="module")
def detector():
    return make_detector(DetectorSection())


@pytest.fixture(scope="module")
def skimage_data(tmp_path_factory) -> Path:
    """skimage's sample images, taken from the scikit-image wheel that pip fetches (no import of skimage)."""
    work = tmp_path_factory.mktemp("skimage")
    try:
        subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--only-binary=:all:", "-q",
                        "-d", str(work), "scikit-image"], check=True, timeout=180, capture_output=True)
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as exc:
        pytest.skip(f"could not fetch the scikit-image wheel with pip: {exc}")
    wheel = next(work.glob("scikit_image-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        for name in ("coffee.png", "chelsea.png", "camera.png"):
            z.extract(f"skimage/data/{name}", work)
    return work / "skimage" / "data"


def test_astronaut_is_one_person_with_a_high_score(detector):
    image = cv2.imread(str(data_path("images", "astronaut.png")))
    found = detector.detect(image)
    assert len(found) == 1
    assert found.scores[0] >= 0.85
    u0, v0, u1, v1 = found.boxes[0]
    # She fills the left two thirds of the 512 x 512 portrait from head to the bottom edge.
    assert u0 < 40 and v0 < 60 and 330 < u1 < 420 and v1 > 480


def test_five_people_in_the_corridor_are_found(detector):
    image = cv2.imread(str(data_path("pcl_five_people", "rgb.png")))
    found = detector.detect(image)
    overlap = iou_matrix(FIVE_PEOPLE, found.boxes)
    matched = (overlap >= 0.5).any(axis=1)
    assert matched.sum() >= 4, f"matched {matched.sum()} of 5; IoU rows {overlap.max(axis=1).round(2)}"
    assert len(found) <= 6


@pytest.mark.parametrize("name", ["coffee.png", "chelsea.png"])
def test_images_without_people_give_no_person(detector, skimage_data, name):
    image = cv2.imread(str(skimage_data / name), cv2.IMREAD_COLOR)
    assert len(detector.detect(image)) == 0


def test_a_grey_photograph_of_a_person_is_found(detector, skimage_data):
    image = cv2.imread(str(skimage_data / "camera.png"), cv2.IMREAD_COLOR)   # the cameraman
    found = detector.detect(image)
    assert len(found) == 1 and found.scores[0] > 0.9


def test_thread_count_does_not_change_the_answer(detector):
    image = cv2.imread(str(data_path("pcl_five_people", "rgb.png")))
    one = make_detector(DetectorSection(threads=1)).detect(image)
    two = detector.detect(image)
    assert len(one) == len(two)
    np.testing.assert_allclose(one.boxes, two.boxes, atol=0.05)
    np.testing.assert_allclose(one.scores, two.scores, atol=1e-4)


def test_threshold_and_stage_split(detector):
    """detect() = postprocess(infer(preprocess)); a higher threshold keeps a subset."""
    image = cv2.imread(str(data_path("pcl_five_people", "rgb.png")))
    tensor, geometry = detector.preprocess(image)
    assert tensor.shape == (1, 300, 300, 3) and tensor.dtype == np.float32
    # Stretched resize, channels swapped to RGB: the top-left pixel's blue is the tensor's last channel.
    assert tensor[0, 0, 0, 2] == pytest.approx(cv2.resize(image, (300, 300))[0, 0, 0])
    assert (geometry.width, geometry.height) == (640, 480)
    strict = make_detector(DetectorSection(score_threshold=0.9))
    everything = detector.detect(image)
    kept = strict.postprocess(detector.infer(tensor), geometry)
    assert 0 < len(kept) < len(everything)
    assert np.all(kept.scores >= 0.9)
    assert np.all(np.isin(kept.scores, everything.scores))


def test_default_model_path_is_the_packaged_file():
    cfg = load_config(None).detector
    assert cfg.kind == "ssdlite" and cfg.model_path == PACKAGED_MODEL and PACKAGED_MODEL.is_file()
    assert cfg.nms_iou == 0.6


def test_a_missing_model_names_the_export_command(tmp_path):
    with pytest.raises(ModelError) as err:
        make_detector(DetectorSection(model=tmp_path / "nope.onnx"))
    assert "not found" in str(err.value) and EXPORT_COMMAND in str(err.value)


def test_a_corrupt_model_names_the_export_command(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(PACKAGED_MODEL.read_bytes()[:5000])
    with pytest.raises(ModelError) as err:
        make_detector(DetectorSection(model=bad))
    assert EXPORT_COMMAND in str(err.value)


def test_a_fixed_size_model_refuses_another_input_size():
    with pytest.raises(ModelError, match="input_width"):
        make_detector(DetectorSection(input_width=320))


def test_config_refuses_yolo_without_a_model_and_bad_values(tmp_path):
    with pytest.raises(ConfigError, match="yolo"):
        load_config(None, overrides=['detector.kind="yolo"'])
    with pytest.raises(ConfigError, match="detector.score_threshold"):
        load_config(None, overrides=["detector.score_threshold=1.5"])
    toml = tmp_path / "h.toml"
    toml.write_text('[detector]\nkind = "yolo"\nmodel = "mine.onnx"\nthreads = 1\n')
    cfg = load_config(toml).detector
    assert cfg.model_path == tmp_path / "mine.onnx" and cfg.threads == 1


def test_oracle_needs_its_factory():
    cfg = DetectorSection(kind="oracle")
    with pytest.raises(ValueError, match="oracle"):
        make_detector(cfg)
    made = []
    assert make_detector(cfg, oracle=lambda c: made.append(c) or "the oracle") == "the oracle"
    assert made == [cfg]


def test_non_image_input_is_refused(detector):
    with pytest.raises(ValueError, match="uint8"):
        detector.detect(np.zeros((10, 10, 3), dtype=np.float32))


def test_int8_is_named_by_config_and_finds_the_five_people():
    cfg = load_config(None, overrides=['detector.model="int8"']).detector
    assert cfg.model_path == INT8_MODEL and INT8_MODEL.is_file()
    found = make_detector(cfg).detect(cv2.imread(str(data_path("pcl_five_people", "rgb.png"))))
    best = iou_matrix(FIVE_PEOPLE, found.boxes).max(axis=1)
    assert len(found) <= 7 and np.all(best >= 0.5), best
    with pytest.raises(ConfigError, match="yolo"):
        load_config(None, overrides=['detector.kind="yolo"', 'detector.model="int8"'])


@pytest.mark.parametrize("spinning", [False, True])
def test_spinning_reaches_the_onnxruntime_session(spinning):
    session = make_detector(DetectorSection(spinning=spinning)).session
    options = session.get_session_options()
    assert options.get_session_config_entry("session.intra_op.allow_spinning") == ("1" if spinning else "0")
