"""The baseline on the first frames of the real 4-camera caliscope recording (cross-view check).

There is no 3D ground truth: a face triangulated from some cameras is projected into the others
and compared with the faces detected there (README: about 0.1 face widths).
"""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.interfaces import Frame
from cuetrack.vision.face_search import FaceSearchConfig, eye_points
from cuetrack_plugins.triangulation_kalman.params import TriangulationKalmanParams
from cuetrack_plugins.triangulation_kalman.tracker import TriangulationKalmanTracker
from cuetrack_plugins.triangulation_raw.params import TriangulationRawParams
from cuetrack_plugins.triangulation_raw.tracker import TriangulationRawTracker

N_FRAMES = 3
FPS = 6.0


@pytest.fixture(scope="module")
def recording(shared_data):
    """(rig of cameras 0-3 referenced to camera 0, list of 4-camera Frames).

    The frames are shared by the tests, so each image's face boxes are computed once (cache).
    """
    from cuetrack.config.rigs import load_rig
    from cuetrack.evaluation.face_reprojection import caliscope_frames

    session = shared_data / "caliscope" / "charuco_calibration"
    rig = load_rig(session, cameras=[0, 1, 2, 3])
    frames = []
    for i, views in enumerate(caliscope_frames(session, [0, 1, 2, 3], [0, 1])):
        frames.append(Frame(i, i / FPS, views))
        if len(frames) == N_FRAMES:
            break
    return rig, frames


def _nearest_face_widths(rig, position, boxes):
    """Distance, in face widths, from the projection of ``position`` to the nearest box, per camera."""
    centres, _, _ = rig.project(position[None])
    out = np.full(rig.n_cameras, np.nan)
    for c, b in enumerate(boxes):
        if b is not None and len(b):
            d = (
                np.linalg.norm(eye_points(b, FaceSearchConfig.eye_height) - centres[c, 0], axis=1)
                / b[:, 2]
            )
            out[c] = d.min()
    return out


def test_four_cameras_agree(recording):
    rig, frames = recording
    params = TriangulationRawParams(centre_offset=False)
    tracker = TriangulationRawTracker(rig, params)
    errors = []
    for frame in frames:
        estimate = tracker.step(frame)
        assert estimate.has_position and estimate.extra["n_views"] >= 3
        assert 0.6 < estimate.position[2] < 1.2  # the person sits about 0.9 m away
        errors.append(_nearest_face_widths(rig, estimate.position, tracker.search.full(frame)))
    assert np.nanmedian(errors) < 0.1


def test_two_cameras_predict_the_other_two(recording):
    rig, frames = recording
    pair = rig.subset([0, 1])
    tracker = TriangulationKalmanTracker(pair, TriangulationKalmanParams(centre_offset=False))
    cross, found = [], 0
    for frame in frames:
        # Cameras 0 and 1 only, sharing the 4-camera frame's cache (same camera indices).
        estimate = tracker.step(Frame(frame.index, frame.timestamp, frame.images[:2], frame.cache))
        if estimate.has_position:
            found += 1
            boxes = tracker.search.gated.boxes(frame)
            cross.append(_nearest_face_widths(rig, estimate.position, boxes)[2:])
    assert found >= N_FRAMES - 1  # frames where camera 1 misses the face are coasted
    assert np.median(cross) < 0.15
