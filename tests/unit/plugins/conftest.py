"""A stereo rig and real face pixels pasted at known 3D positions (skipped without shared data)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.vision.face_paste import FaceTemplate
from cuetrack.vision.faces import FaceDetector


@pytest.fixture(scope="module")
def stereo_rig() -> Rig:
    """The paper's setup: two 640x480 cameras 20 cm apart (f = 500 px)."""
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 640, 480)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


@pytest.fixture(scope="module")
def face_template(shared_data) -> FaceTemplate:
    photo = cv2.imread(str(shared_data / "faces" / "grace_hopper.jpg"))
    return FaceTemplate.from_photo(photo, FaceDetector().detect(photo)[0], context=0.5)


@pytest.fixture(scope="module")
def poster_template(shared_data) -> FaceTemplate:
    photo = cv2.imread(str(shared_data / "faces" / "astronaut.png"))
    return FaceTemplate.from_photo(photo, FaceDetector().detect(photo)[0], context=0.4)
