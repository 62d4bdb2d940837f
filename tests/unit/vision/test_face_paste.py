"""Pasting a real face photo into a rig's views at a known 3D position."""

from __future__ import annotations

import cv2
import numpy as np

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.vision.face_paste import (
    FaceTemplate,
    face_point_of_head,
    render_head_views,
    textured_background,
)
from cuetrack.vision.face_search import FaceSearchConfig, eye_points
from cuetrack.vision.faces import FaceDetector


def test_pasted_face_is_detected_where_it_was_projected(shared_data, rng):
    detector = FaceDetector()
    photo = cv2.imread(str(shared_data / "faces" / "grace_hopper.jpg"))
    template = FaceTemplate.from_photo(photo, detector.detect(photo)[0])
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 640, 480)
    rig = Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))
    head, radius = np.array([0.1, 0.05, 1.2]), 0.1
    backgrounds = [textured_background(480, 640, rng) for _ in range(2)]
    views = render_head_views(rig, template, head, radius, backgrounds)
    face = face_point_of_head(rig, head, radius)
    assert abs(np.linalg.norm(face - head) - radius) < 1e-12
    centres, widths, _ = rig.project(face[None], np.array([2 * radius]))
    for c, view in enumerate(views):
        assert view.shape == (480, 640, 3) and view.dtype == np.uint8
        boxes = FaceDetector(FaceSearchConfig(roi_pad=0.0)).detect(
            view, rois=np.array([[200, 120, 300, 260]])
        )
        assert boxes.shape == (1, 4)
        x, y, w, h = boxes[0]
        # The face point is the box's eye point (FaceSearchConfig.eye_height above its centre).
        assert np.linalg.norm(eye_points(boxes, FaceSearchConfig.eye_height)[0] - centres[c, 0]) < 3
        assert abs(w - widths[c, 0]) < 0.15 * widths[c, 0]  # the cascade scales in 10 % steps
    # The background outside the pasted rectangle is untouched.
    np.testing.assert_array_equal(views[0][:40], backgrounds[0][:40])
