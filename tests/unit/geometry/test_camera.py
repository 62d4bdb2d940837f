"""Camera: pinhole projection, lens distortion round trips, visibility at the edges."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cuetrack.geometry import Camera
from cuetrack.geometry.camera import MIN_DEPTH
from cuetrack.vision import kernels

# Webcam-like calibrations: caliscope's camera 0 (strong barrel) and camera 2 (mixed signs).
CALISCOPE_K0 = [
    [903.550124089999, 0.0, 618.3086297620227],
    [0.0, 907.8788668762852, 394.213230569746],
    [0.0, 0.0, 1.0],
]
CALISCOPE_D0 = [
    -0.3320992998866297,
    0.04641968621160267,
    -0.004295771569519648,
    0.004113240100199701,
    0.0665682301495769,
]
CALISCOPE_K2 = [
    [650.801908585405, 0.0, 647.3391995946636],
    [0.0, 654.4652152401134, 392.19105369229516],
    [0.0, 0.0, 1.0],
]
CALISCOPE_D2 = [
    0.18039827881295703,
    -0.25603810782846814,
    0.003209768150056599,
    0.0022377311012611876,
    0.12402327219756225,
]

FAST = settings(max_examples=60, deadline=None)


def pinhole(fx, fy, cx, cy, points):
    return np.column_stack(
        [fx * points[:, 0] / points[:, 2] + cx, fy * points[:, 1] / points[:, 2] + cy]
    )


@FAST
@given(
    fx=st.floats(200, 2000),
    aspect=st.floats(0.95, 1.05),
    cx=st.floats(200, 700),
    cy=st.floats(150, 450),
    x=st.floats(-3, 3),
    y=st.floats(-3, 3),
    z=st.floats(0.05, 20),
    n_coefficients=st.sampled_from([0, 4, 5, 8]),
)
def test_projection_without_distortion_is_the_pinhole_formula(
    fx, aspect, cx, cy, x, y, z, n_coefficients
):
    fy = fx * aspect
    K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
    cam = Camera(K, np.zeros(n_coefficients), 1280, 720)
    points = np.array([[x, y, z], [0.5 * x, -y, 2 * z]])
    uv, in_front = cam.project(points)
    assert in_front.all()
    np.testing.assert_allclose(uv, pinhole(fx, fy, cx, cy, points), rtol=1e-12, atol=1e-9)
    assert cam.max_radius == np.inf


@FAST
@given(
    k1=st.floats(-0.4, 0.2),
    k2=st.floats(-0.3, 0.3),
    p1=st.floats(-0.005, 0.005),
    p2=st.floats(-0.005, 0.005),
    k3=st.floats(-0.1, 0.15),
    u=st.floats(0, 1279),
    v=st.floats(0, 719),
)
def test_distortion_round_trip(k1, k2, p1, p2, k3, u, v):
    """Project an ideal direction with distortion, undistort the pixel: the direction comes back."""
    cam = Camera(CALISCOPE_K0, [k1, k2, p1, p2, k3], 1280, 720)
    ideal = np.linalg.solve(cam.K, [u, v, 1.0])[:2]  # a direction somewhere in the field of view
    uv, _ = cam.project(np.array([[*ideal, 1.0]]))
    assume(np.isfinite(uv).all() and cam.inside(uv)[0])
    np.testing.assert_allclose(cam.undistort_pixels(uv)[0], ideal, atol=1e-9)


@pytest.mark.parametrize(("K", "D"), [(CALISCOPE_K0, CALISCOPE_D0), (CALISCOPE_K2, CALISCOPE_D2)])
def test_undistortion_is_exact_over_the_whole_image(K, D):
    """Every pixel, corners included, undistorts to a direction that projects back onto it."""
    cam = Camera(K, D, 1280, 720)
    u, v = np.meshgrid(np.linspace(0, 1279, 65), np.linspace(0, 719, 37))
    pixels = np.column_stack([u.ravel(), v.ravel()])
    normalised = cam.undistort_pixels(pixels)
    back, _ = cam.project(np.column_stack([normalised, np.ones(len(normalised))]))
    np.testing.assert_allclose(back, pixels, atol=1e-6)


def test_caliscope_camera0_ideal_grid_round_trip():
    """Ideal normalised coordinates -> distorted pixels -> undistorted: D of caliscope's cam 0."""
    cam = Camera(CALISCOPE_K0, CALISCOPE_D0, 1280, 720)
    x, y = np.meshgrid(np.linspace(-0.9, 0.9, 61), np.linspace(-0.6, 0.6, 41))
    ideal = np.column_stack([x.ravel(), y.ravel()])
    uv, _ = cam.project(np.column_stack([ideal, np.ones(len(ideal))]))
    inside = cam.inside(uv)
    assert inside.mean() > 0.5  # the grid covers the image, corners included
    np.testing.assert_allclose(cam.undistort_pixels(uv[inside]), ideal[inside], atol=1e-9)


def test_points_behind_or_invalid_have_no_projection_and_no_warning():
    cam = Camera(CALISCOPE_K0, CALISCOPE_D0, 1280, 720)
    points = np.array(
        [
            [0.0, 0.0, 1.0],  # in front
            [0.1, 0.1, -1.0],  # behind
            [0.0, 0.0, 0.0],  # on the camera centre
            [0.0, 0.0, 0.5 * MIN_DEPTH],  # too close to the camera plane
            [np.nan, 0.0, 1.0],
            [0.0, 0.0, np.nan],
            [np.inf, 0.0, 1.0],
            [0.0, 0.0, np.inf],
        ]
    )
    uv, in_front = cam.project(points)  # filterwarnings=error: any RuntimeWarning fails here
    assert in_front.tolist() == [True, False, False, False, True, False, True, True]
    assert np.isfinite(uv[0]).all()
    assert np.isnan(uv[1:]).all()
    assert cam.inside(uv).tolist() == [True] + [False] * 7
    assert in_front.dtype == bool and cam.inside(uv).dtype == bool


def test_inside_respects_the_image_border_and_margin():
    cam = Camera(CALISCOPE_K0, CALISCOPE_D0, 1280, 720)
    uv = np.array([[0.0, 0.0], [1279.0, 719.0], [-0.5, 10.0], [10.0, 719.5], [np.nan, 5.0]])
    assert cam.inside(uv).tolist() == [True, True, False, False, False]
    assert cam.inside(uv, margin=1.0).tolist() == [True, True, True, True, False]
    assert cam.inside([[640.0, 360.0]]).tolist() == [True]  # array-like input


def test_lens_model_wrap_around_gives_no_projection():
    """Beyond the turning point of r(1 + k1 r^2) a far-off point would land inside the image."""
    cam = Camera([[500, 0, 320], [0, 500, 240], [0, 0, 1]], [-0.5, 0, 0, 0, 0], 640, 480)
    np.testing.assert_allclose(cam.max_radius, np.sqrt(2 / 3), atol=1e-4)
    # r = 1.2 distorts to 1.2 - 0.5 * 1.728 = 0.336, i.e. 168 px from the centre: a ghost.
    uv, in_front = cam.project(np.array([[1.2, 0.0, 1.0], [0.5, 0.0, 1.0]]))
    assert in_front.all()
    assert np.isnan(uv[0]).all() and not cam.inside(uv)[0]
    np.testing.assert_allclose(uv[1], [320 + 500 * (0.5 - 0.5 * 0.125), 240])
    # Distorted radii above the maximum 0.544 have no undistortion; 0.5 comes from r = 0.618.
    xy = cam.undistort_pixels(np.array([[320 + 0.55 * 500, 240.0], [320 + 0.5 * 500, 240.0]]))
    assert np.isnan(xy[0]).all()
    np.testing.assert_allclose(xy[1], [(np.sqrt(5) - 1) / 2, 0.0], atol=1e-9)


def test_undistort_nan_pixels_stay_nan():
    cam = Camera(CALISCOPE_K0, CALISCOPE_D0, 1280, 720)
    xy = cam.undistort_pixels(np.array([[np.nan, 3.0], [640.0, 360.0], [np.inf, np.inf]]))
    assert np.isnan(xy[[0, 2]]).all() and np.isfinite(xy[1]).all()
    assert cam.undistort_pixels(np.full((3, 2), np.nan)).shape == (3, 2)


def test_focal_is_the_mean_focal_length():
    cam = Camera(CALISCOPE_K0, CALISCOPE_D0, 1280, 720)
    assert cam.focal == pytest.approx((903.550124089999 + 907.8788668762852) / 2)


@pytest.mark.parametrize("n_coefficients", [0, 4, 5, 8, 12, 14])
def test_numpy_projection_is_bit_identical_to_opencv(n_coefficients, rng):
    """Camera.project distorts in numpy for speed; it must give OpenCV's pixels exactly."""
    D = rng.normal(0.0, 0.03, n_coefficients)
    if n_coefficients == 14:
        D[12:] = 0.0  # no sensor tilt: the numpy path (a tilt takes OpenCV's own code)
    K = np.array([[612.3, 0.4, 320.1], [0.0, 615.7, 241.9], [0.0, 0.0, 1.0]])
    cam = Camera(K, D, 640, 480)
    points = np.column_stack([rng.uniform(-0.4, 0.4, (500, 2)), rng.uniform(0.5, 5.0, 500)])
    uv, _ = cam.project(points)
    expected = cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, D)[0].reshape(-1, 2)
    ok = np.isfinite(uv).all(axis=1)
    assert ok.mean() > 0.9
    np.testing.assert_array_equal(uv[ok], expected[ok])


def test_tilted_sensor_uses_opencv(rng):
    D = np.zeros(14)
    D[12:] = (0.01, -0.02)
    K = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
    points = np.column_stack([rng.uniform(-0.3, 0.3, (50, 2)), rng.uniform(1.0, 3.0, 50)])
    uv, _ = Camera(K, D, 640, 480).project(points)
    np.testing.assert_array_equal(
        uv, cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, D)[0].reshape(-1, 2)
    )


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed (optional extra 'fast')")
@pytest.mark.parametrize("n_coefficients", [0, 5, 8, 12])
def test_compiled_projection_is_bit_identical_to_the_numpy_path(n_coefficients, rng, monkeypatch):
    """The compiled loop (numba) and the numpy operations give the same bits, NaN included."""
    D = rng.normal(0.0, 0.1, n_coefficients)
    K = np.array([[612.3, 0.4, 320.1], [0.0, 615.7, 241.9], [0.0, 0.0, 1.0]])
    cam = Camera(K, D, 640, 480)
    points = np.column_stack([rng.normal(0.0, 1.5, (2000, 2)), rng.normal(2.0, 1.5, 2000)])
    points[:4] = [[np.nan, 0, 1], [0, np.inf, 1], [0, 0, -1], [0, 0, MIN_DEPTH]]
    got = []
    for enabled in (True, False):
        monkeypatch.setattr(kernels, "ENABLED", enabled)
        got.append(cam.project(points))
    (uv_c, front_c), (uv_n, front_n) = got
    np.testing.assert_array_equal(uv_c, uv_n)  # NaN where NaN
    np.testing.assert_array_equal(front_c, front_n)
    assert np.isnan(uv_c[:4]).all() and np.isfinite(uv_c).all(axis=1).mean() > 0.5
