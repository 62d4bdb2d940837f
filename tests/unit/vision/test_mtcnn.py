"""MtcnnDetector: the shipped ONNX networks on real photos, its boxes in the Haar convention."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.errors import ConfigError
from cuetrack.vision.detectors import make_face_detector
from cuetrack.vision.face_paste import textured_background
from cuetrack.vision.face_search_config import FaceSearchConfig
from cuetrack.vision.faces import FaceDetector, box_iou
from cuetrack.vision.mtcnn import (
    HAAR_SIDE,
    LANDMARKS_BELOW_CENTRE,
    MODEL_DIR,
    MtcnnDetector,
    haar_boxes,
)

ASSET_FACE = Path(__file__).parents[3] / "framework" / "cuetrack" / "sim" / "assets" / "face.png"


@pytest.fixture(scope="module")
def mtcnn() -> MtcnnDetector:
    return MtcnnDetector()


def _face_scene(scale: float = 1.0) -> tuple[np.ndarray, tuple[float, float]]:
    """The shipped public-domain face crop on a textured background: image and face centre."""
    face = cv2.imread(str(ASSET_FACE))
    if scale != 1.0:
        face = cv2.resize(face, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    image = textured_background(360, 480, np.random.default_rng(3))
    y, x = 100, 200
    image[y : y + face.shape[0], x : x + face.shape[1]] = face
    return image, (x + face.shape[1] / 2, y + face.shape[0] / 2)


def test_models_ship_with_the_package():
    names = sorted(p.name for p in MODEL_DIR.iterdir())
    assert {"pnet.onnx", "rnet.onnx", "onet.onnx", "LICENSE", "NOTICE"} <= set(names)


def test_finds_the_shipped_face_and_nothing_on_texture(mtcnn):
    image, (cx, cy) = _face_scene()
    boxes = mtcnn.detect(image)
    assert boxes.dtype == np.int32 and boxes.shape == (1, 4)
    x, y, w, h = boxes[0]
    assert w == h  # Haar convention: square boxes
    assert abs(x + w / 2 - cx) < 0.15 * w and abs(y + h / 2 - cy) < 0.25 * w
    empty = textured_background(360, 480, np.random.default_rng(4))
    assert mtcnn.detect(empty).shape == (0, 4)


def test_size_limits_and_regions(mtcnn):
    image, (cx, cy) = _face_scene()
    w = mtcnn.detect(image)[0, 2]
    assert mtcnn.detect(image, min_size=int(w * 1.5)).shape == (0, 4)
    assert mtcnn.detect(image, max_size=int(w * 0.6)).shape == (0, 4)
    inside = np.array([[int(cx) - 30, int(cy) - 30, 60, 60]])  # padded by roi_pad around it
    far = np.array([[0, 300, 40, 40]])
    assert mtcnn.detect(image, rois=inside).shape == (1, 4)
    assert mtcnn.detect(image, rois=far).shape == (0, 4)
    assert mtcnn.detect(image, rois=np.zeros((0, 4))).shape == (0, 4)


def test_local_contrast_finds_a_dim_face(mtcnn):
    """A small face at a tenth of its brightness: found with the luminance equalised locally
    (the default), lost without."""
    image, (cx, _) = _face_scene(0.35)
    dim = (image.astype(np.float32) * 0.1).astype(np.uint8)
    found = mtcnn.detect(dim)
    assert found.shape == (1, 4) and abs(found[0, 0] + found[0, 2] / 2 - cx) < 0.2 * found[0, 2]
    plain = MtcnnDetector(FaceSearchConfig(local_contrast=False))
    assert plain.detect(dim).shape == (0, 4)
    assert plain.detect(image).shape == (1, 4)


def test_grey_input_is_read(mtcnn):
    image, _ = _face_scene()
    assert mtcnn.detect(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)).shape == (1, 4)


def test_haar_boxes_convention():
    corners = np.array([[10.0, 20.0, 49.0, 73.0]])  # 40 x 54 pixels
    landmarks = np.array([[[20, 40], [40, 40], [30, 50], [22, 60], [38, 60]]], float)  # mean 30, 50
    x, y, w, h = haar_boxes(corners, landmarks)[0]
    side = np.sqrt(40 * 54)
    assert w == pytest.approx(HAAR_SIDE * side) and w == h
    assert x + w / 2 == pytest.approx(30.0)
    assert y + h / 2 == pytest.approx(50.0 - LANDMARKS_BELOW_CENTRE * side)


def test_two_views_of_a_face_agree_on_its_position(mtcnn):
    """The landmarks' centre moves with the face to within a fraction of a pixel (the box of
    MTCNN within about a pixel: 0.23 vs 1.0 px standard deviation of the disparity measured on
    pasted faces); here the same face pasted at whole-pixel shifts."""
    face = cv2.imread(str(ASSET_FACE))
    errors = []
    for shift in range(0, 24, 3):
        image = textured_background(360, 480, np.random.default_rng(shift))
        x, y = 180 + shift, 100 + shift // 2
        image[y : y + face.shape[0], x : x + face.shape[1]] = face
        bx, by, bw, _ = mtcnn.detect(image)[0]
        errors.append((bx + bw / 2 - x, by + bw / 2 - y))
    spread = np.std(np.array(errors, float), axis=0)
    assert np.all(spread < 1.0), spread


def test_factory_names_the_detector():
    assert isinstance(make_face_detector(FaceSearchConfig()), MtcnnDetector)  # the default
    assert isinstance(make_face_detector(FaceSearchConfig(detector="haar")), FaceDetector)
    assert isinstance(make_face_detector(FaceSearchConfig(detector="mtcnn")), MtcnnDetector)
    assert make_face_detector(FaceSearchConfig(detector="mtcnn"), roi_pad=0.0).roi_pad == 0.0
    with pytest.raises(ConfigError) as err:
        make_face_detector(FaceSearchConfig(detector="yolo"))
    assert "detector='yolo'" in str(err.value) and "mtcnn" in str(err.value)
    assert "\n" not in str(err.value)


def test_dlib_faces_recall_beats_the_cascade(dlib_faces, mtcnn):
    """Measured: MTCNN 25/25 (testing) + 17/18 (training), no false box; Haar 25 + 14, 3 false."""
    found = {"mtcnn": 0, "haar": 0}
    false_pos = {"mtcnn": 0, "haar": 0}
    total = 0
    haar = FaceDetector()
    for name in ("testing.xml", "training.xml"):
        for path, truth in dlib_faces[name]:
            image = cv2.imread(str(path))
            total += truth.shape[0]
            for key, det in (("mtcnn", mtcnn), ("haar", haar)):
                iou = box_iou(truth, det.detect(image))
                found[key] += int(np.sum(iou.max(axis=1, initial=0.0) > 0.3))
                false_pos[key] += int(np.sum(iou.max(axis=0, initial=0.0) <= 0.3))
    assert total == 43
    assert found["mtcnn"] >= 41 and false_pos["mtcnn"] <= 1
    assert found["mtcnn"] >= found["haar"]


def test_boxes_agree_with_the_cascade(shared_data, mtcnn):
    """The conversion to the Haar convention: where both find a face, the boxes agree on average
    (measured over the 66 such faces of the shared photos: size ratio 1.00, sd 0.09)."""
    haar = FaceDetector()
    ratios, offsets = [], []
    paths = sorted((shared_data / "dlib_faces").glob("*.jpg")) + sorted(
        (shared_data / "faces").iterdir()
    )
    for path in paths:
        image = cv2.imread(str(path))
        if image is None:
            continue
        found = mtcnn.detect(image)
        for hx, hy, hw, _ in haar.detect(image):
            centre = np.array([hx + hw / 2, hy + hw / 2])
            if found.shape[0] == 0:
                continue
            mc = found[:, :2] + found[:, 2:] / 2
            j = int(np.argmin(np.linalg.norm(mc - centre, axis=1)))
            if np.linalg.norm(mc[j] - centre) < 0.3 * hw:
                ratios.append(found[j, 2] / hw)
                offsets.append((mc[j] - centre) / hw)
    ratios_arr, offsets_arr = np.array(ratios), np.array(offsets)
    assert len(ratios_arr) >= 40
    assert abs(np.mean(ratios_arr) - 1.0) < 0.05 and np.all(np.abs(ratios_arr - 1.0) < 0.35)
    assert np.all(np.abs(np.mean(offsets_arr, axis=0)) < 0.05)
