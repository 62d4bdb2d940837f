"""Triangulation: rays, least-squares ray intersection, DLT, reprojection errors."""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cuetrack.geometry import (
    Camera,
    Rig,
    rays,
    reprojection_errors,
    triangulate_dlt,
    triangulate_rays,
)

from .conftest import build_caliscope_rig, sample_visible_points

METHODS = [triangulate_rays, triangulate_dlt]
RIGS = {
    "parallel": None,  # the parallel_rig fixture
    "caliscope_01": [0, 1],  # 1.13 m apart, optical axes 83 deg apart
    "caliscope_02": [0, 2],  # 0.55 m apart, 32 deg
    "caliscope_012": [0, 1, 2],
}
SIGMA = 0.5  # pixels


@pytest.fixture(params=list(RIGS))
def rig(request, parallel_rig) -> Rig:
    indices = RIGS[request.param]
    return parallel_rig if indices is None else build_caliscope_rig(indices)


def project_all(rig: Rig, points: np.ndarray) -> np.ndarray:
    centres, _, visible = rig.project(points)
    assert visible.all()
    return centres


# --- rays -------------------------------------------------------------------------------------


def test_rays_pass_through_the_points(caliscope_rig, rng):
    rig = caliscope_rig([0, 1, 2])
    points = sample_visible_points(rig, rng, 300)
    pixels = project_all(rig, points)
    for c in range(rig.n_cameras):
        origins, directions = rays(rig, c, pixels[c])
        assert origins.shape == directions.shape == (300, 3)
        np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0)
        np.testing.assert_allclose(origins, np.tile(rig.camera_centre(c), (300, 1)))
        along = np.einsum("ni,ni->n", points - origins, directions)
        assert (along > 0).all()  # the points lie ahead, not behind
        closest = origins + along[:, None] * directions
        np.testing.assert_allclose(closest, points, atol=1e-9)


def test_rays_of_unseen_pixels_are_nan(parallel_rig):
    origins, directions = rays(parallel_rig, 1, np.array([[np.nan, np.nan], [300.0, 200.0]]))
    assert np.isnan(origins[0]).all() and np.isnan(directions[0]).all()
    assert np.isfinite(origins[1]).all() and np.isfinite(directions[1]).all()


# --- noise-free acceptance ----------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_noise_free_points_come_back_exactly(rig, method, rng):
    points = sample_visible_points(rig, rng, 2000)
    pixels = project_all(rig, points)
    estimate = method(rig, pixels)
    assert estimate.shape == (2000, 3)
    assert np.abs(estimate - points).max() < 1e-6
    errors = reprojection_errors(rig, estimate, pixels)
    assert errors.shape == (rig.n_cameras, 2000) and errors.max() < 1e-4


@pytest.mark.parametrize("method", METHODS)
def test_three_cameras_with_missing_views(caliscope_rig, method, rng):
    """Each point seen by two or three of three cameras; one view only gives NaN."""
    rig = caliscope_rig([0, 1, 2])
    points = sample_visible_points(rig, rng, 900)
    pixels = project_all(rig, points)
    hidden = rng.integers(-1, 3, size=900)  # the camera that missed each point; -1: none did
    rows = np.flatnonzero(hidden >= 0)
    pixels[hidden[rows], rows] = np.nan
    pixels[:, :10] = np.nan
    pixels[2, :10] = project_all(rig, points[:10])[2]  # the first ten: camera 2 only
    estimate = method(rig, pixels)
    assert np.isnan(estimate[:10]).all()
    assert np.abs(estimate[10:] - points[10:]).max() < 1e-6
    errors = reprojection_errors(rig, estimate, pixels)
    assert np.isnan(errors[:, :10]).all()
    assert (np.isnan(errors[:, 10:]) == np.isnan(pixels[:, 10:, 0])).all()


@pytest.mark.parametrize("method", METHODS)
def test_parallel_and_diverging_rays_give_nan(parallel_rig, method):
    cam = parallel_rig.cameras[0]
    # The same pixel in both cameras of a parallel rig: parallel rays, the point is at infinity.
    same = np.array([[300.0, 200.0], [342.4, 235.5]])
    # The right camera's pixel left of the left camera's: the rays meet behind the cameras.
    diverging = np.array([[300.0, 200.0], [330.0, 200.0]])
    assert np.isfinite(cam.undistort_pixels(diverging)).all()
    pixels = np.stack([np.vstack([same, diverging[:1]]), np.vstack([same, diverging[1:]])])
    estimate = method(parallel_rig, pixels)
    assert np.isnan(estimate).all()
    # A point 5 m away (disparity ~21 px) is fine; one 2 km away is below MIN_ANGLE.
    near_far = np.array([[0.1, 0.0, 5.0], [0.1, 0.0, 3000.0]])
    estimate = method(parallel_rig, parallel_rig.project(near_far)[0])
    np.testing.assert_allclose(estimate[0], near_far[0], atol=1e-6)
    assert np.isnan(estimate[1]).all()
    assert method(parallel_rig, np.zeros((2, 0, 2))).shape == (0, 3)


def test_wrong_pixel_shape_is_rejected(parallel_rig):
    with pytest.raises(ValueError, match=r"shape \(C=2, N, 2\)"):
        triangulate_rays(parallel_rig, np.zeros((3, 5, 2)))


def test_two_view_rays_give_the_midpoint_of_the_closest_points(parallel_rig, rng):
    """With noise the rays miss each other; the estimate is halfway between their closest points."""
    points = sample_visible_points(parallel_rig, rng, 200)
    pixels = project_all(parallel_rig, points) + rng.normal(0, 2.0, size=(2, 200, 2))
    (o1, d1), (o2, d2) = rays(parallel_rig, 0, pixels[0]), rays(parallel_rig, 1, pixels[1])
    # Closest points o1 + a d1, o2 + b d2 (the paper's Eq. 22 in closed form).
    w = o1 - o2
    b_ = np.einsum("ni,ni->n", d1, d2)
    d = np.einsum("ni,ni->n", d1, w)
    e = np.einsum("ni,ni->n", d2, w)
    a = (b_ * e - d) / (1 - b_**2)
    b = (e - b_ * d) / (1 - b_**2)
    midpoint = 0.5 * (o1 + a[:, None] * d1 + o2 + b[:, None] * d2)
    np.testing.assert_allclose(triangulate_rays(parallel_rig, pixels), midpoint, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    rvec=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    baseline=st.floats(0.1, 1.0),
    point=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.8, 3.0)),
)
def test_random_rigs_round_trip(rvec, baseline, point):
    """Any convergent or parallel two-camera rig gives the point back through both methods."""
    cam = Camera(
        [[800, 0, 640], [0, 800, 360], [0, 0, 1]], [-0.2, 0.05, 0.001, 0.001, 0.0], 1280, 720
    )
    R = cv2.Rodrigues(np.asarray(rvec))[0]
    # The second camera sits at x = baseline, looking at the point through rotation R.
    T = -R @ np.array([baseline, 0.0, 0.0])
    rig = Rig.stereo(cam, cam, R, T)
    p = np.array([point])
    centres, _, visible = rig.project(p)
    assume(visible.all())
    for method in METHODS:
        np.testing.assert_allclose(method(rig, centres), p, atol=1e-6)


# --- pixel noise: first-order error propagation -------------------------------------------------


def triangulation_jacobian(
    method: Callable, rig: Rig, pixels: np.ndarray, h: float = 1e-3
) -> np.ndarray:
    """``(N, 3, 2C)`` central-difference Jacobian of ``method`` with respect to every pixel coordinate.

    The loop is over the 2C coordinates; each evaluation is vectorised over all points.
    """
    C, N, _ = pixels.shape
    jac = np.empty((N, 3, 2 * C))
    for c in range(C):
        for k in range(2):
            step = np.zeros_like(pixels)
            step[c, :, k] = h
            jac[:, :, 2 * c + k] = (method(rig, pixels + step) - method(rig, pixels - step)) / (
                2 * h
            )
    return jac


def projection_jacobian(rig: Rig, points: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """``(N, 2C, 3)`` Jacobian of all cameras' pixels with respect to the point."""
    C, N = rig.n_cameras, points.shape[0]
    jac = np.empty((N, 2 * C, 3))
    for i in range(3):
        step = np.zeros(3)
        step[i] = h
        diff = (rig.project(points + step)[0] - rig.project(points - step)[0]) / (
            2 * h
        )  # (C, N, 2)
        jac[:, :, i] = diff.transpose(1, 0, 2).reshape(N, 2 * C)
    return jac


@pytest.mark.parametrize("method", METHODS)
def test_pixel_noise_matches_first_order_prediction(rig, method, rng):
    n = 3000
    points = sample_visible_points(rig, rng, n, depth=(0.5, 3.0))
    truth_pixels = project_all(rig, points)
    noisy = truth_pixels + rng.normal(0.0, SIGMA, size=truth_pixels.shape)
    estimate = method(rig, noisy)
    assert np.isfinite(estimate).all()
    error = estimate - points  # against the noise-free truth

    G = triangulation_jacobian(method, rig, truth_pixels)
    cov = SIGMA**2 * G @ G.transpose(0, 2, 1)  # (N, 3, 3), first-order covariance of the estimator
    J = projection_jacobian(rig, points)
    cov_ml = SIGMA**2 * np.linalg.inv(J.transpose(0, 2, 1) @ J)  # optimal (ML) estimator's bound

    # Point classes: thirds by predicted error (near/well-conditioned to far/ill-conditioned).
    predicted_sq = np.trace(cov, axis1=1, axis2=2)
    classes = np.digitize(predicted_sq, np.quantile(predicted_sq, [1 / 3, 2 / 3]))
    mahalanobis = np.einsum("ni,nij,nj->n", error, np.linalg.inv(cov), error)
    other = (triangulate_dlt if method is triangulate_rays else triangulate_rays)(rig, noisy)
    for k in range(3):
        in_class = classes == k
        measured = np.sqrt(np.mean(np.sum(error[in_class] ** 2, axis=1)))
        predicted = np.sqrt(np.mean(predicted_sq[in_class]))
        bound = np.sqrt(np.mean(np.trace(cov_ml[in_class], axis1=1, axis2=2)))
        between = np.sqrt(np.mean(np.sum((estimate - other)[in_class] ** 2, axis=1)))
        assert measured == pytest.approx(predicted, rel=0.2)
        assert np.mean(mahalanobis[in_class]) == pytest.approx(3.0, rel=0.15)
        assert predicted >= 0.999 * bound  # no linear estimator beats the ML bound
        # Both are within a few % of the ML bound, but weight the views slightly differently
        # (perpendicular ray distance vs. distance in planes parallel to each image), so they
        # differ at first order; measured: 2-12 % of the error.
        assert between < 0.15 * predicted


def test_reprojection_errors_measure_pixel_distance(parallel_rig, rng):
    points = sample_visible_points(parallel_rig, rng, 50)
    pixels = project_all(parallel_rig, points)
    offset = rng.normal(size=(2, 50, 2))
    pixels_off = pixels + offset
    pixels_off[1, :5] = np.nan
    errors = reprojection_errors(parallel_rig, points, pixels_off)
    np.testing.assert_allclose(errors[0], np.linalg.norm(offset[0], axis=1), atol=1e-9)
    assert np.isnan(errors[1, :5]).all()
    np.testing.assert_allclose(errors[1, 5:], np.linalg.norm(offset[1, 5:], axis=1), atol=1e-9)
    behind = reprojection_errors(parallel_rig, np.array([[0.0, 0.0, -1.0]]), pixels[:, :1])
    assert np.isnan(behind).all()
