"""The cross-view check: distance and signed offset of a projected estimate to the detected face."""

from __future__ import annotations

import cv2
import numpy as np

from cuetrack.evaluation.face_reprojection import nearest_face_distances
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.vision.face_paste import (
    FaceTemplate,
    face_point_of_head,
    render_head_views,
    textured_background,
)
from cuetrack.vision.face_search import FaceSearch, FaceSearchConfig
from cuetrack.vision.faces import FaceDetector


def _views(shared_data, rng):
    photo = cv2.imread(str(shared_data / "faces" / "grace_hopper.jpg"))
    template = FaceTemplate.from_photo(photo, FaceDetector().detect(photo)[0])
    cam = Camera(np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]]), np.zeros(5), 640, 480)
    rig = Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))
    head, radius = np.array([0.05, 0.0, 1.2]), 0.1
    views = render_head_views(
        rig, template, head, radius, [textured_background(480, 640, rng) for _ in range(2)]
    )
    return rig, face_point_of_head(rig, head, radius), radius, tuple(views)


def test_a_point_on_the_face_is_near_and_a_point_below_it_is_offset_down(shared_data, rng):
    rig, face, radius, views = _views(shared_data, rng)
    search = FaceSearch(FaceSearchConfig(use_skin_roi=False))
    below = face + np.array([0.0, 0.5 * radius, 0.0])  # half a head radius lower (y is down)
    pixels, widths, offsets = nearest_face_distances(
        rig, np.stack([face, below, [np.nan] * 3]), [views] * 3, search
    )
    assert pixels.shape == widths.shape == (2, 3) and offsets.shape == (2, 3, 2)
    assert np.all(widths[:, 0] < 0.1)  # the face point projects onto the box centre
    # 5 cm lower is a quarter of a 20 cm face box, straight down.
    np.testing.assert_allclose(offsets[:, 1, 1], 0.25, atol=0.08)
    assert np.all(np.abs(offsets[:, 1, 0]) < 0.08)
    assert np.all(np.isnan(widths[:, 2])) and np.all(np.isnan(offsets[:, 2]))  # no estimate
    # Compared with the eye line (eye_height) the face point itself is below it by that much.
    eyes = FaceSearch(FaceSearchConfig(use_skin_roi=False, eye_height=0.116))
    _, _, eye_offsets = nearest_face_distances(rig, face[None], [views], eyes)
    np.testing.assert_allclose(eye_offsets[:, 0, 1] - offsets[:, 0, 1], 0.116, atol=1e-9)
