"""Fixtures of the vision tests."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest


@pytest.fixture(scope="session")
def dlib_faces(shared_data):
    """``{"testing.xml": [(image path, (K, 4) boxes x, y, w, h), ...], "training.xml": ...}``:
    the annotated faces of ``dlib_faces`` (dlib imglab XML)."""
    folder = shared_data / "dlib_faces"
    out = {}
    for name in ("testing.xml", "training.xml"):
        out[name] = [
            (
                folder / image.get("file"),
                np.array(
                    [
                        [int(b.get(k)) for k in ("left", "top", "width", "height")]
                        for b in image.iter("box")
                    ]
                ).reshape(-1, 4),
            )
            for image in ET.parse(folder / name).getroot().iter("image")
        ]
    return out
