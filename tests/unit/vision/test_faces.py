"""FaceDetector: real OpenCV Haar cascade on real photos, regions of interest, duplicates."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.errors import ConfigError
from cuetrack.vision.face_paste import FaceTemplate, paste_face, textured_background
from cuetrack.vision.face_search_config import FaceSearchConfig
from cuetrack.vision.faces import FaceDetector, box_iou, merge_duplicates, pad_boxes


@pytest.fixture(scope="module")
def detector() -> FaceDetector:
    return FaceDetector()


def test_missing_cascade_is_a_one_line_config_error():
    with pytest.raises(ConfigError) as err:
        FaceDetector(FaceSearchConfig(cascade="no_such_cascade.xml"))
    msg = str(err.value)
    assert "no_such_cascade.xml" in msg and "opencv-python-headless<5" in msg
    assert "\n" not in msg


def test_cascade_by_path(detector):
    path = cv2.data.haarcascades + "haarcascade_frontalface_default.xml"
    assert FaceDetector(FaceSearchConfig(cascade=path)).cascade_name == path


def test_dlib_testing_faces_recall(dlib_faces, detector):
    """README: 25/25 faces with 5 false positives at scale 1.1, minNeighbors 4 (IoU > 0.3)."""
    found = total = false_pos = 0
    for path, truth in dlib_faces["testing.xml"]:
        boxes = detector.detect(cv2.imread(str(path)))
        assert boxes.dtype == np.int32 and boxes.shape[1] == 4
        iou = box_iou(truth, boxes)
        found += int(np.sum(iou.max(axis=1, initial=0.0) > 0.3))
        false_pos += int(np.sum(iou.max(axis=0, initial=0.0) <= 0.3))
        total += truth.shape[0]
    assert total == 25
    assert found / total >= 0.9
    assert false_pos <= 6


@pytest.mark.parametrize(
    "name, centre",
    [("astronaut.png", (223, 113)), ("grace_hopper.jpg", (264, 215))],
)
def test_single_portraits(shared_data, detector, name, centre):
    boxes = detector.detect(cv2.imread(str(shared_data / "faces" / name)))
    assert boxes.shape == (1, 4)
    x, y, w, h = boxes[0]
    assert abs(x + w / 2 - centre[0]) < 0.15 * w and abs(y + h / 2 - centre[1]) < 0.15 * h


@pytest.fixture(scope="module")
def two_faces(shared_data, detector):
    """A textured background with Grace Hopper on the left and the astronaut on the right."""
    rng = np.random.default_rng(5)
    image = textured_background(360, 640, rng)
    for name, u in (("grace_hopper.jpg", 160.0), ("astronaut.png", 480.0)):
        photo = cv2.imread(str(shared_data / "faces" / name))
        template = FaceTemplate.from_photo(photo, detector.detect(photo)[0], context=0.4)
        image = paste_face(image, template, np.array([u, 180.0]), 90.0)
    return image


def test_rois_restrict_detection_and_map_back(two_faces, detector):
    everywhere = detector.detect(two_faces)
    exact = FaceDetector(FaceSearchConfig(roi_pad=0.0))  # search exactly inside the given regions
    right = exact.detect(two_faces, rois=np.array([[400, 100, 160, 160]]))
    assert right.shape == (1, 4)
    x, y, w, h = right[0]
    assert abs(x + (w - 1) / 2 - 480) < 8 and abs(y + (h - 1) / 2 - 180) < 8
    # The same face as the whole-image search, in full-image coordinates.
    assert box_iou(right, everywhere).max() > 0.7


def test_padding_gives_the_cascade_the_whole_face(two_faces, detector):
    """A region around the face's central skin only: the padded search still finds the face."""
    centre_only = np.array([[455, 160, 50, 45]])
    assert FaceDetector(FaceSearchConfig(roi_pad=0.0)).detect(
        two_faces, rois=centre_only
    ).shape == (0, 4)
    found = detector.detect(two_faces, rois=centre_only)
    assert found.shape[0] >= 1
    assert np.min(np.abs(found[:, 0] + found[:, 2] / 2 - 480)) < 8


def test_overlapping_rois_give_one_face(two_faces):
    rois = np.array([[400, 100, 160, 160], [410, 110, 150, 150], [100, 100, 130, 160]])
    boxes = FaceDetector(FaceSearchConfig(roi_pad=0.0)).detect(two_faces, rois=rois)
    assert boxes.shape == (2, 4)
    centres_u = sorted(boxes[:, 0] + boxes[:, 2] / 2)
    assert abs(centres_u[0] - 160) < 10 and abs(centres_u[1] - 480) < 10


def test_empty_rois_find_nothing(two_faces, detector):
    assert detector.detect(two_faces, rois=np.zeros((0, 4), int)).shape == (0, 4)
    # A region smaller than the smallest face cannot hold one.
    assert detector.detect(two_faces, rois=np.array([[470, 170, 5, 5]])).shape == (0, 4)


def test_box_helpers():
    a = np.array([[0, 0, 10, 10]])
    b = np.array([[5, 0, 10, 10], [20, 20, 5, 5]])
    np.testing.assert_allclose(box_iou(a, b), [[50 / 150, 0.0]])
    merged = merge_duplicates(np.array([[0, 0, 10, 10], [1, 1, 10, 10], [50, 50, 4, 4]]))
    np.testing.assert_array_equal(merged, [[0, 0, 10, 10], [50, 50, 4, 4]])
    padded = pad_boxes(np.array([[2, 2, 10, 4]]), 0.5, width=14, height=100)
    np.testing.assert_array_equal(padded, [[0, 0, 14, 11]])
