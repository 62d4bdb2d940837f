"""The second real recording (``4_cam_recording``, cameras 1 and 2 mounted sideways): its
calibration turned upright, and the cross-view check of a camera pair over the whole recording.

Skipped without ``../shared/data``. The bounds are checks set from what was measured (comments),
with margin; the full table of every pair and tracker is in docs/results.md.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from cuetrack.io.caliscope import read_camera_array, upright_camera, upright_image
from cuetrack.vision.face_search import FaceSearch, FaceSearchConfig

pytestmark = pytest.mark.shared_data

# Cross-view check of cameras 2+3 of 4_cam_recording, measured 2026-12-21: median 4.17 face widths
# (triangulation_kalman) and 3.94 (triangulation_raw), 13 and 9 implausible frames of 48. Cameras
# 0 and 1 see the face mostly in profile: their few face detections are often not the face, so
# every tracker, the raw triangulation too, is about 4 face widths off there, while the ChArUco
# corners put the geometry within 2 px (test below). The bounds guard against a regression of the
# import and geometry (a wrong turn or reference is tens of face widths off), not accuracy.
MEDIAN_BOUND = 6.0  # face widths
IMPLAUSIBLE_BOUND = 20  # frames of 48


@pytest.fixture(scope="module")
def session(shared_data):
    path = shared_data / "caliscope" / "4_cam_recording"
    if not (path / "camera_array.toml").is_file():
        pytest.skip(f"caliscope recording not found in {path}")
    return path


def charuco_corners(session):
    """``{(cam, sync, corner): raw pixel}`` (xy.csv) and ``{(sync, corner): world point}``
    (stereotriangulated_points.csv, the mean over the pairs that triangulated it)."""
    folder = session / "calibration" / "extrinsic"
    with (folder / "xy.csv").open() as handle:
        pixels = {
            (int(r["cam_id"]), int(r["sync_index"]), int(r["keypoint_id"])): (
                float(r["img_loc_x"]),
                float(r["img_loc_y"]),
            )
            for r in csv.DictReader(handle)
        }
    points: dict[tuple[int, int], list[list[float]]] = {}
    with (folder / "stereotriangulated_points.csv").open() as handle:
        for r in csv.DictReader(handle):
            key = (int(r["sync_index"]), int(r["keypoint_id"]))
            points.setdefault(key, []).append([float(r[k]) for k in ("x_pos", "y_pos", "z_pos")])
    return pixels, {k: np.mean(v, axis=0) for k, v in points.items()}


def reprojection(cam, world: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """``(N,)`` pixel distance between the projections of ``world`` points and ``observed``."""
    projected = cam.camera.project(world @ cam.rotation.T + cam.translation)[0]
    return np.linalg.norm(projected - observed, axis=1)


def test_charuco_corners_reproject_as_well_after_turning_upright(session):
    """The triangulated ChArUco corners project onto the turned corner pixels exactly as well as
    the raw calibration projects them onto the raw pixels (measured: 0.49 px median on camera 1,
    0.78 px on camera 2, identical to 1e-13 px)."""
    pixels, points = charuco_corners(session)
    table = read_camera_array(session)
    for cam_id in (1, 2):
        raw = table[cam_id]
        assert raw.rotation_count in (-1, 1)
        up = upright_camera(raw)
        keys = [k for k in pixels if k[0] == cam_id and k[1:] in points]
        assert len(keys) > 300
        world = np.array([points[k[1:]] for k in keys])
        uv = np.array([pixels[k] for k in keys])
        w, h = raw.camera.width, raw.camera.height
        if raw.rotation_count == 1:  # clockwise: (u, v) -> (h - 1 - v, u)
            turned = np.column_stack([h - 1 - uv[:, 1], uv[:, 0]])
        else:  # counter-clockwise: (u, v) -> (v, w - 1 - u)
            turned = np.column_stack([uv[:, 1], w - 1 - uv[:, 0]])

        raw_errors, up_errors = reprojection(raw, world, uv), reprojection(up, world, turned)
        assert np.median(raw_errors) < 1.5
        np.testing.assert_allclose(up_errors, raw_errors, atol=1e-6)


def test_the_pair_rig_puts_the_corners_on_every_camera(session):
    """The rig real_pairs checks with (cameras 2, 3, 0, 1, upright, referenced to camera 2):
    caliscope's triangulated corners land within 2 px of the corners found in every camera
    (measured medians 0.78, 1.58, 0.72, 0.49 px)."""
    from cuetrack.io.caliscope import caliscope_rig

    pixels, points = charuco_corners(session)
    table = read_camera_array(session)
    order = [2, 3, 0, 1]
    rig = caliscope_rig(session, order, upright=True)
    reference = upright_camera(table[2])
    for index, cam_id in enumerate(order):
        raw = table[cam_id]
        keys = [k for k in pixels if k[0] == cam_id and k[1:] in points]
        world = np.array([points[k[1:]] for k in keys])
        uv = np.array([pixels[k] for k in keys])
        w, h = raw.camera.width, raw.camera.height
        if raw.rotation_count == 1:
            uv = np.column_stack([h - 1 - uv[:, 1], uv[:, 0]])
        elif raw.rotation_count == -1:
            uv = np.column_stack([uv[:, 1], w - 1 - uv[:, 0]])
        projected = rig.project(world @ reference.rotation.T + reference.translation)[0][index]
        assert np.median(np.linalg.norm(projected - uv, axis=1)) < 2.0, cam_id


def test_a_frontal_face_detector_sees_camera_2_upright(session):
    """Camera 2 (rotation_count +1): faces in 37 of 48 frames upright, 5 raw (measured, skin
    regions + Viola-Jones); every fourth frame here."""
    from cuetrack.evaluation.real_pairs import camera_frames
    from cuetrack_plugins.skin.default_model import default_skin_model

    search = FaceSearch(FaceSearchConfig(), skin_model=default_skin_model())
    turns = read_camera_array(session)[2].rotation_count
    upright = raw = 0
    for k, (_, image) in enumerate(camera_frames(session, 2, upright=False)):
        if k % 4:
            continue
        raw += len(search.boxes_in(image)) > 0
        upright += len(search.boxes_in(upright_image(image, turns))) > 0
    assert upright >= 8 and raw <= 3, (upright, raw)


def test_cross_view_check_of_the_frontal_pair_over_the_whole_recording(session, tmp_path):
    """Cameras 2 and 3 (the pair that sees the face frontally most often) track, 0 and 1 check,
    all 48 frames. Bounds from the measured values (docs/results.md) with margin: a check that
    the pair is imported upright and triangulated consistently, not a target."""
    from cuetrack.evaluation.real_pairs import evaluate_recording, to_markdown

    rows = evaluate_recording(
        session,
        ["triangulation_kalman", "triangulation_raw"],
        pairs=[(2, 3)],
        work_dir=tmp_path,
        progress=False,
    )
    assert [r.tracker for r in rows] == ["triangulation_kalman", "triangulation_raw"]
    assert "| 2,3 | triangulation_kalman | 48 |" in to_markdown(rows)
    for row in rows:
        assert row.usable and row.frames == 48 and row.frontal_both >= 10
        assert row.events >= 10 and row.coverage >= 0.5
        assert row.median_face_widths < MEDIAN_BOUND, row
        assert row.implausible <= IMPLAUSIBLE_BOUND, row
