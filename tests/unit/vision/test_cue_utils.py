"""Combining cameras (unseen particles) and sampling the projected head disk."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.vision.cue_utils import sample_pixels, sum_over_cameras, unit_disk_pattern


def test_unseen_particles_get_the_unseen_value():
    values = np.array([[-1.0, -2.0, -3.0], [-0.5, np.nan, -np.inf]])
    visible = np.array([[True, False, True], [True, True, True]])
    out = sum_over_cameras(values, visible, unseen_log_lik=-9.0)
    np.testing.assert_allclose(out, [-1.5, -9.0 - 9.0, -3.0 - 9.0])  # NaN and -inf count as unseen


@pytest.mark.parametrize("n_cams, n", [(2, 1), (3, 400)])
def test_never_nan_and_shapes(rng, n_cams, n):
    values = rng.normal(size=(n_cams, n))
    values[rng.random((n_cams, n)) < 0.2] = np.nan
    out = sum_over_cameras(values, rng.random((n_cams, n)) < 0.5, -4.0)
    assert out.shape == (n,) and np.all(np.isfinite(out))


def test_unseen_value_must_be_finite_and_shapes_must_agree():
    with pytest.raises(ValueError, match="finite"):
        sum_over_cameras(np.zeros((2, 3)), np.ones((2, 3), bool), -np.inf)
    with pytest.raises(ValueError, match="shape"):
        sum_over_cameras(np.zeros((2, 3)), np.ones((3, 2), bool), -1.0)


def test_disk_pattern_is_in_the_unit_disk_and_starts_at_the_centre():
    pattern = unit_disk_pattern(16)
    assert pattern.shape == (16, 2)
    np.testing.assert_array_equal(pattern[0], [0.0, 0.0])
    assert np.all(np.hypot(*pattern.T) < 1.0)
    np.testing.assert_array_equal(unit_disk_pattern(1), [[0.0, 0.0]])


def test_sample_pixels_scale_and_clip():
    pattern = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -1.0]])
    flat, inside = sample_pixels(
        np.array([[5.0, 5.0], [0.2, 0.2], [np.nan, 1.0]]),
        np.array([2.0, 3.0, 1.0]),
        pattern,
        (10, 20),
    )
    np.testing.assert_array_equal(flat[0], [5 * 20 + 5, 5 * 20 + 7, 3 * 20 + 5])
    np.testing.assert_array_equal(
        inside, [[True, True, True], [True, True, False], [False, False, False]]
    )
