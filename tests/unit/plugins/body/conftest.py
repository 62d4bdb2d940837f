"""A real face: the astronaut photo and its Haar face box (skipped without shared data)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest


@pytest.fixture(scope="module")
def astronaut(shared_data) -> tuple[np.ndarray, np.ndarray]:
    """The photo (512 x 512 BGR) and its largest Haar frontal-face box ``(x, y, w, h)``."""
    image = cv2.imread(str(shared_data / "faces" / "astronaut.png"))
    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
    boxes = cascade.detectMultiScale(
        cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), 1.1, 4, minSize=(40, 40)
    )
    assert len(boxes) >= 1
    return image, np.asarray(max(boxes, key=lambda b: b[2]))
