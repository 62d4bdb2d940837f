"""Rig: projection of points and radii, re-referencing, camera centres, world extrinsics."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuetrack.geometry import Camera, Rig
from cuetrack.vision import kernels

from .conftest import CALISCOPE, build_caliscope_rig, caliscope_camera

FAST = settings(max_examples=40, deadline=None)
rotation_vectors = st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3)
translations = st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3)


def rotation(rvec) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))[0]


def test_radii_project_as_f_r_over_z(caliscope_rig, rng):
    rig = caliscope_rig([0, 1, 2])
    points = rng.uniform([-0.3, -0.3, 0.6], [0.3, 0.3, 1.5], size=(200, 3))
    radii = rng.uniform(0.05, 0.15, size=200)
    centres, image_radii, visible = rig.project(points, radii)
    assert (
        centres.shape == (3, 200, 2) and image_radii.shape == (3, 200) and visible.shape == (3, 200)
    )
    for c, cam in enumerate(rig.cameras):
        z = (points @ rig.R[c].T + rig.T[c])[:, 2]
        front = z > 0
        np.testing.assert_allclose(image_radii[c, front], cam.focal * radii[front] / z[front])
        assert np.isnan(image_radii[c, ~front]).all()
        assert not visible[c, ~front].any()


def test_project_without_radii_gives_zero_radii(parallel_rig):
    _, image_radii, visible = parallel_rig.project(np.array([[0.0, 0.0, 1.0]]))
    assert image_radii.tolist() == [[0.0], [0.0]] and visible.all()


def test_points_behind_every_camera_are_invisible_without_warnings(caliscope_rig):
    rig = caliscope_rig([0, 1])
    behind = np.array([rig.camera_centre(0) - 0.5 * rig.R[0][2], [np.nan, np.nan, np.nan]])
    centres, image_radii, visible = rig.project(behind, np.array([0.1, 0.1]))
    assert not visible[0].any() and np.isnan(centres[0]).all() and np.isnan(image_radii[0]).all()
    assert visible.dtype == bool


@FAST
@given(
    rvecs=st.lists(rotation_vectors, min_size=3, max_size=3),
    tvecs=st.lists(translations, min_size=3, max_size=3),
    order=st.permutations([0, 1, 2]),
)
def test_subset_re_references_without_changing_projections(rvecs, tvecs, order):
    cams = tuple(caliscope_camera(i) for i in range(3))
    rig = Rig(
        cams,
        np.stack([np.eye(3)] + [rotation(r) for r in rvecs[1:]]),
        np.stack([np.zeros(3)] + [np.asarray(t) for t in tvecs[1:]]),
    )
    points = np.array([[0.1, -0.2, 1.5], [0.0, 0.0, 1.0], [-0.3, 0.1, 2.0]])
    sub = rig.subset(order)
    # The same physical points in the new reference frame (camera order[0]'s coordinates).
    points_sub = rig.to_camera(points, order[0])
    full, radii_full, vis_full = rig.project(points, np.full(3, 0.1))
    part, radii_part, vis_part = sub.project(points_sub, np.full(3, 0.1))
    np.testing.assert_allclose(part, full[list(order)], atol=1e-8)
    np.testing.assert_allclose(radii_part, radii_full[list(order)], rtol=1e-12)
    assert (vis_part == vis_full[list(order)]).all()
    np.testing.assert_array_equal(sub.R[0], np.eye(3))
    np.testing.assert_array_equal(sub.T[0], np.zeros(3))
    for k, c in enumerate(order):
        np.testing.assert_allclose(
            sub.camera_centre(k), rig.to_camera(rig.camera_centre(c)[None], order[0])[0], atol=1e-12
        )


@FAST
@given(rvec=rotation_vectors, tvec=translations)
def test_camera_centre_maps_to_the_origin(rvec, tvec):
    cam = caliscope_camera(0)
    rig = Rig.stereo(cam, cam, rotation(rvec), tvec)
    centre = rig.camera_centre(1)
    np.testing.assert_allclose(rig.to_camera(centre[None], 1)[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(centre, -rotation(rvec).T @ np.asarray(tvec), atol=1e-12)
    np.testing.assert_array_equal(rig.camera_centre(0), np.zeros(3))
    # A point along the optical axis lies straight ahead of the camera (its camera x = y = 0).
    ahead = rig.to_camera((centre + 2.0 * rig.optical_axis(1))[None], 1)[0]
    np.testing.assert_allclose(ahead, [0.0, 0.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(rig.optical_axis(0), [0.0, 0.0, 1.0])
    # A step along the image-down axis moves straight down in that camera (camera y only).
    below = rig.to_camera((centre + 2.0 * rig.optical_axis(1) + 0.5 * rig.image_down(1))[None], 1)[
        0
    ]
    np.testing.assert_allclose(below, [0.0, 0.5, 2.0], atol=1e-9)


def test_stereo_baseline(parallel_rig):
    np.testing.assert_allclose(parallel_rig.camera_centre(1), [0.2, 0.0, 0.0])
    # A point straight ahead of the right camera projects onto its principal point.
    centres, _, _ = parallel_rig.project(np.array([[0.2, 0.0, 2.0]]))
    np.testing.assert_allclose(centres[1, 0], parallel_rig.cameras[1].K[:2, 2], atol=1e-9)


def test_from_world_matches_the_pairwise_formula():
    cams = [caliscope_camera(i) for i in range(4)]
    R = [np.array(CALISCOPE[i]["rotation"]) for i in range(4)]
    t = [np.array(CALISCOPE[i]["translation"]) for i in range(4)]
    rig = Rig.from_world(cams, R, t, reference=2)
    expected = build_caliscope_rig([2, 0, 1, 3])
    np.testing.assert_allclose(rig.R, expected.R, atol=1e-12)
    np.testing.assert_allclose(rig.T, expected.T, atol=1e-12)
    assert rig.cameras[0] is cams[2] and rig.cameras[1] is cams[0]
    # A world point projects the same whether taken through the world extrinsics or the rig.
    world = np.array([[0.1, 0.2, 0.3]])
    direct = cams[1].project(world @ R[1].T + t[1])[0]
    via_rig = rig.project(world @ R[2].T + t[2])[0][2]
    np.testing.assert_allclose(via_rig, direct, atol=1e-9)


def test_caliscope_rig_geometry(caliscope_rig):
    """Cameras 0 and 1 converge on a point about 0.93 m in front of camera 0."""
    rig = caliscope_rig([0, 1])
    baseline = np.linalg.norm(rig.camera_centre(1))
    angle = np.degrees(np.arccos(rig.R[1][2] @ np.array([0.0, 0.0, 1.0])))
    assert baseline == pytest.approx(1.132, abs=1e-3)
    assert angle == pytest.approx(83.0, abs=0.1)


def test_rig_rejects_mismatched_extrinsics():
    cam = caliscope_camera(0)
    with pytest.raises(ValueError, match="one R and one T"):
        Rig((cam, cam), np.stack([np.eye(3)] * 3), np.zeros((2, 3)))


def test_hard_coded_caliscope_values_match_the_file(shared_data):
    import tomllib

    path = shared_data / "caliscope" / "charuco_calibration" / "camera_array.toml"
    cameras = tomllib.loads(path.read_text())["cameras"]
    for i, entry in CALISCOPE.items():
        for key, value in entry.items():
            np.testing.assert_array_equal(np.array(cameras[str(i)][key]), np.array(value))
        assert cameras[str(i)]["size"] == [1280, 720]
        assert isinstance(caliscope_camera(i), Camera)


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed (optional extra 'fast')")
@pytest.mark.parametrize("margin", [0.0, 25.0])
def test_compiled_projection_is_bit_identical_to_the_numpy_path(
    caliscope_rig, rng, monkeypatch, margin
):
    """Centres, image radii and visibility: the same bits with and without the compiled loops."""
    rig = caliscope_rig([0, 1])
    points = np.column_stack([rng.normal(0.0, 1.0, (1000, 2)), rng.normal(2.0, 1.5, 1000)])
    points[:3] = [[np.nan, 0, 2], [0, 0, -1], [5, 0, 0.1]]
    radii = rng.uniform(0.05, 0.15, 1000)
    got = []
    for enabled in (True, False):
        monkeypatch.setattr(kernels, "ENABLED", enabled)
        got.append(rig.project(points, radii, margin=margin))
    for compiled, numpy_path in zip(*got):
        np.testing.assert_array_equal(compiled, numpy_path)
    visible = got[0][2]
    assert visible.any() and not visible.all() and not visible[:, :2].any()
