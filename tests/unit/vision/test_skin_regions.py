"""Skin regions of interest (paper Sec. 6): components, merged boxes, ROI-restricted detection."""

from __future__ import annotations

import cv2
import numpy as np

from cuetrack.vision.face_paste import FaceTemplate, paste_face, textured_background
from cuetrack.vision.faces import FaceDetector, box_iou
from cuetrack.vision.skin_regions import find_faces, merge_intersecting, skin_regions


def _mask(shape, *rects):
    mask = np.zeros(shape, dtype=bool)
    for x, y, w, h in rects:
        mask[y : y + h, x : x + w] = True
    return mask


def test_disjoint_blobs_give_one_box_each():
    mask = _mask((100, 200), (10, 10, 20, 30), (120, 50, 40, 20))
    boxes = skin_regions(mask, min_area=50, pad=0.0)
    assert boxes.dtype == np.int32
    np.testing.assert_array_equal(boxes, [[120, 50, 40, 20], [10, 10, 20, 30]])  # largest first


def test_intersecting_boxes_merge():
    # An L-shaped blob and a square inside its bounding box: two components, one region.
    mask = _mask((100, 100), (10, 10, 40, 6), (10, 10, 6, 40), (30, 30, 10, 10))
    assert cv2.connectedComponents(mask.astype(np.uint8))[0] == 3  # background + 2 blobs
    np.testing.assert_array_equal(skin_regions(mask, min_area=20, pad=0.0), [[10, 10, 40, 40]])


def test_merging_repeats_until_stable():
    # A and B intersect; their union then reaches C, which touched neither.
    boxes = np.array([[0, 0, 10, 10], [8, 8, 10, 10], [16, 0, 10, 9]])
    np.testing.assert_array_equal(merge_intersecting(boxes), [[0, 0, 26, 18]])
    # Touching edges (no shared pixel) do not merge.
    assert merge_intersecting(np.array([[0, 0, 10, 10], [10, 0, 10, 10]])).shape == (2, 4)


def test_padding_joins_nearby_pieces_and_is_clipped():
    mask = _mask((60, 100), (2, 2, 20, 20), (25, 2, 20, 20))
    assert skin_regions(mask, min_area=20, pad=0.0).shape == (2, 4)
    padded = skin_regions(mask, min_area=20, pad=0.1)
    np.testing.assert_array_equal(padded, [[0, 0, 47, 24]])


def test_specks_are_removed():
    rng = np.random.default_rng(3)
    mask = rng.random((120, 160)) < 0.02  # isolated pixels: gone after the opening
    mask |= _mask(mask.shape, (60, 40, 30, 30))
    boxes = skin_regions(mask, min_area=100, pad=0.0)
    assert boxes.shape == (1, 4)
    assert box_iou(boxes, np.array([[60, 40, 30, 30]]))[0, 0] > 0.8
    assert skin_regions(np.zeros((10, 10), bool)).shape == (0, 4)


def test_skin_rois_drop_faces_without_skin_colour(shared_data, skin_model):
    """A grey-level face (a poster) is a Haar hit; the skin regions remove it (paper Sec. 6)."""
    detector = FaceDetector()
    photo = cv2.imread(str(shared_data / "faces" / "grace_hopper.jpg"))
    colour = FaceTemplate.from_photo(photo, detector.detect(photo)[0], context=0.4)
    image = textured_background(360, 640, np.random.default_rng(11))
    image = paste_face(image, colour, np.array([170.0, 180.0]), 80.0)
    image = paste_face(image, colour.grey(), np.array([470.0, 180.0]), 80.0)

    everywhere = find_faces(image, skin_model, detector, use_skin_roi=False)
    in_skin = find_faces(image, skin_model, detector, use_skin_roi=True)
    centres_u = everywhere[:, 0] + everywhere[:, 2] / 2
    assert np.any(np.abs(centres_u - 170) < 10) and np.any(np.abs(centres_u - 470) < 10)
    assert in_skin.shape == (1, 4)
    assert abs(in_skin[0, 0] + in_skin[0, 2] / 2 - 170) < 10


def test_skin_rois_on_a_real_photo(shared_data, skin_model):
    detector = FaceDetector()
    photo = cv2.imread(str(shared_data / "faces" / "astronaut.png"))
    assert box_iou(find_faces(photo, skin_model, detector), detector.detect(photo)).max() > 0.8
