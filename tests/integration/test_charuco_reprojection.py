"""The caliscope calibration, loaded through the plugin hook, reprojects real ChArUco corners.

Recording: /work/shared/data/caliscope/charuco_calibration (4 synchronised webcams, 1280x720,
111 frames each). Frame i of ``cam_N.mp4`` is the i-th ``sync_index`` of camera N in
``timestamps.csv``. Corners seen by two or more cameras at one sync index are triangulated from
all of them and reprojected into each; shared/data/README.md measured a 0.77 px median over all
frames. Every 5th sync index keeps the test to a few seconds.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.calib.charuco import CharucoBoardSpec, CharucoCornerDetector, CharucoCorners
from cuetrack.config.rigs import load_rig
from cuetrack.geometry.triangulation import reprojection_errors, triangulate_rays
from cuetrack.io.caliscope import read_caliscope_timestamps

CAMERAS = [0, 1, 2, 3]
EVERY = 5


def detect_at(video: Path, positions: set[int], detector: CharucoCornerDetector):
    """``{frame position: CharucoCorners}`` for the wanted frames of one video."""
    found = {}
    capture = cv2.VideoCapture(str(video))
    assert capture.isOpened(), video
    try:
        position = 0
        while positions - found.keys():
            if position in positions:
                ok, frame = capture.read()
                if not ok:
                    break
                found[position] = detector.detect(frame)
            elif not capture.grab():
                break
            position += 1
    finally:
        capture.release()
    return found


@pytest.fixture(scope="module")
def session(shared_data) -> Path:
    folder = shared_data / "caliscope" / "charuco_calibration"
    if not (folder / "camera_array.toml").is_file():
        pytest.skip(f"{folder} not present")
    return folder


def test_triangulated_corners_reproject_within_a_pixel(session):
    rig = load_rig(session / "camera_array.toml", cameras=CAMERAS)
    assert rig.n_cameras == 4
    spec = CharucoBoardSpec.from_caliscope(session / "charuco.toml")
    assert (spec.columns, spec.rows, spec.inverted) == (4, 5, True)
    assert spec.square == pytest.approx(0.054)
    detector = CharucoCornerDetector(spec)

    videos = session / "calibration" / "extrinsic"
    frames = read_caliscope_timestamps(videos / "timestamps.csv")
    shared = sorted(set.intersection(*(set(frames[c].sync_index.tolist()) for c in CAMERAS)))
    sampled = shared[::EVERY]
    # Per camera: sync index -> position in its video (the i-th sync index is frame i).
    position_of = {c: {int(s): i for i, s in enumerate(frames[c].sync_index)} for c in CAMERAS}
    detections = {}
    for c in CAMERAS:
        wanted = {position_of[c][s] for s in sampled}
        detections[c] = detect_at(videos / f"cam_{c}.mp4", wanted, detector)

    empty = CharucoCorners(np.zeros(0, np.int64), np.zeros((0, 2)))
    errors, points_used, frames_used = [], 0, 0
    for s in sampled:
        seen = [detections[c].get(position_of[c][s], empty) for c in CAMERAS]
        pixels = detector.corner_table(seen)  # (C, 12, 2), NaN where unseen
        views = np.isfinite(pixels[..., 0]).sum(axis=0)
        if not np.any(views >= 2):
            continue
        points = triangulate_rays(rig, pixels[:, views >= 2])
        reprojected = reprojection_errors(rig, points, pixels[:, views >= 2])
        errors.append(reprojected[np.isfinite(reprojected)])
        points_used += int(np.isfinite(points).all(axis=1).sum())
        frames_used += 1

    all_errors = np.concatenate(errors)
    median = float(np.median(all_errors))
    print(
        f"ChArUco reprojection: median {median:.3f} px, p90 {np.percentile(all_errors, 90):.3f} px "
        f"over {all_errors.size} observations of {points_used} corners in {frames_used} frames"
    )
    assert frames_used >= 5 and points_used >= 40
    assert median < 1.0
