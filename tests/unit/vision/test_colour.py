"""HSV binning (Eq. 12), region histograms and the Bhattacharyya distance (Eq. 17)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.interfaces import Frame
from cuetrack.vision.colour import (
    HsvBinning,
    bhattacharyya_distance,
    frame_bins,
    frame_hsv,
    histogram,
    hsv_bin_image,
    hsv_to_bins,
    region_histograms,
    sample_bins_from_hsv,
    sample_histograms,
    sampled_bhattacharyya,
    square_sample_points,
)


def reference_bin(
    h: int, s: int, v: int, n_h: int, n_s: int, n_v: int, s_min: float, v_min: float
) -> int:
    """Eq. 12 for one pixel, written out plainly."""
    if s > s_min * 255 and v > v_min * 255:
        return (h * n_h // 180) * n_s + s * n_s // 256
    return n_h * n_s + v * n_v // 256


def reference_bin_image(hsv: np.ndarray, *args) -> np.ndarray:
    out = np.empty(hsv.shape[:2], dtype=np.int64)
    for i in range(hsv.shape[0]):
        for j in range(hsv.shape[1]):
            out[i, j] = reference_bin(*(int(x) for x in hsv[i, j]), *args)
    return out


def edge_hsv(rng: np.random.Generator) -> np.ndarray:
    """An HSV image holding the edge values: H = 0 and 179, S and V at and next to the thresholds."""
    hues = np.array([0, 1, 5, 6, 89, 90, 174, 179])
    sats = np.array([0, 25, 26, 27, 127, 128, 254, 255])  # 0.1 * 255 = 25.5
    vals = np.array([0, 50, 51, 52, 53, 128, 254, 255])  # 0.2 * 255 = 51 (strict: 51 is grey)
    grid = np.stack(np.meshgrid(hues, sats, vals, indexing="ij"), axis=-1).reshape(-1, 3)
    random = np.stack(
        [rng.integers(0, 180, 64), rng.integers(0, 256, 64), rng.integers(0, 256, 64)], axis=1
    )
    return np.concatenate([grid, random]).astype(np.uint8).reshape(8, -1, 3)


@pytest.mark.parametrize(
    "n_h, n_s, n_v, s_min, v_min",
    [
        (30, 32, 10, 0.1, 0.2),
        (8, 8, 4, 0.1, 0.2),
        (7, 5, 3, 0.3, 0.05),
        (1, 1, 1, 0.1, 0.2),
        (180, 256, 200, 0.1, 0.2),
    ],
)
def test_bins_match_a_per_pixel_loop_including_edge_values(rng, n_h, n_s, n_v, s_min, v_min):
    hsv = edge_hsv(rng)
    binning = HsvBinning(n_h, n_s, n_v, s_min, v_min)
    expected = reference_bin_image(hsv, n_h, n_s, n_v, s_min, v_min)
    out = hsv_to_bins(hsv, binning)
    assert out.dtype == np.int32 and out.shape == hsv.shape[:2]
    np.testing.assert_array_equal(out, expected)
    assert out.min() >= 0 and out.max() < binning.n_bins


def test_thresholds_are_strict_and_hue_179_is_the_last_bin():
    binning = HsvBinning(30, 32, 10)
    hsv = np.array(
        [[[179, 255, 255], [90, 25, 255], [90, 26, 255], [90, 255, 51], [90, 255, 52]]], np.uint8
    )
    out = hsv_to_bins(hsv, binning)[0]
    assert out[0] == 29 * 32 + 31
    assert out[1] == 960 + 9  # S = 25 <= 25.5: grey, value bin of V = 255
    assert out[2] == 15 * 32 + 3
    assert out[3] == 960 + 1  # V = 51 is not > 51: dark
    assert out[4] == 15 * 32 + 31


def test_bin_image_of_bgr_matches_the_loop_on_a_random_image(rng):
    bgr = rng.integers(0, 256, (12, 17, 3), dtype=np.uint8)
    expected = reference_bin_image(cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV), 30, 32, 10, 0.1, 0.2)
    np.testing.assert_array_equal(hsv_bin_image(bgr, 30, 32, 10), expected)


def test_frame_bins_are_memoised_and_none_without_an_image(rng):
    bgr = rng.integers(0, 256, (20, 30, 3), dtype=np.uint8)
    frame = Frame(0, 0.0, (bgr, None))
    first = frame_bins(frame, 0, 30, 32, 10)
    assert frame_bins(frame, 0, 30, 32, 10) is first
    assert frame_hsv(frame, 0) is frame_hsv(frame, 0)
    np.testing.assert_array_equal(first, hsv_bin_image(bgr, 30, 32, 10))
    assert frame_bins(frame, 0, 8, 8, 4) is not first  # another binning is another entry
    assert frame_bins(frame, 1, 30, 32, 10) is None and frame_hsv(frame, 1) is None


def test_histograms_sum_to_one(rng):
    bins = hsv_bin_image(rng.integers(0, 256, (40, 50, 3), dtype=np.uint8), 30, 32, 10)
    assert histogram(bins, 970).sum() == pytest.approx(1.0)
    centres = rng.uniform(-20, 70, (50, 2))
    hist, valid = region_histograms(bins, centres, rng.uniform(1, 15, 50), 970, 6)
    np.testing.assert_allclose(hist[valid].sum(axis=1), 1.0)
    assert np.all(hist[~valid] == 0)


def test_bhattacharyya_is_zero_for_identical_and_one_for_disjoint(rng):
    p = rng.random(970)
    p /= p.sum()
    disjoint = np.zeros(970)
    disjoint[0] = 1.0
    p_without_0 = p.copy()
    p_without_0[0] = 0
    p_without_0 /= p_without_0.sum()
    assert float(bhattacharyya_distance(p, p)) == pytest.approx(0.0, abs=1e-7)
    assert float(bhattacharyya_distance(disjoint, p_without_0)) == pytest.approx(1.0)
    d = bhattacharyya_distance(np.stack([p, p_without_0, np.zeros(970)]), p)
    assert d.shape == (3,) and d[0] == pytest.approx(0.0, abs=1e-7) and 0 < d[1] < 1 and d[2] == 1.0


def _calc_hist_reference(bins, flat, inside, n_bins):
    """cv2.calcHist of each region's in-image samples, one region at a time."""
    out = np.zeros((flat.shape[0], n_bins))
    values = bins.reshape(-1)
    for i in range(flat.shape[0]):
        picked = values[flat[i][inside[i]]].astype(np.float32).reshape(-1, 1)
        if picked.size == 0:
            continue
        hist = cv2.calcHist([picked], [0], None, [n_bins], [0, n_bins]).ravel().astype(np.float64)
        out[i] = hist / hist.sum()
    return out


def test_region_histograms_equal_calc_hist_on_the_same_samples(rng):
    bins = hsv_bin_image(rng.integers(0, 256, (48, 64, 3), dtype=np.uint8), 30, 32, 10)
    n = 60
    centres = rng.uniform(-30, 90, (n, 2))
    centres[0] = [-500, -500]  # entirely outside
    centres[1] = [np.nan, 10]  # no region
    half = rng.uniform(0.3, 25, n)
    flat, inside = square_sample_points(centres, half, 7, bins.shape)
    assert flat.shape == inside.shape == (n, 49)
    hist, valid = region_histograms(bins, centres, half, 970, 7)
    np.testing.assert_allclose(
        hist, _calc_hist_reference(bins, flat, inside, 970), atol=1e-9, rtol=0
    )
    assert not valid[0] and not valid[1] and np.all(hist[:2] == 0)
    np.testing.assert_array_equal(valid, inside.any(axis=1))


def test_square_grid_is_centred_and_clipped():
    flat, inside = square_sample_points(
        np.array([[10.0, 20.0], [0.0, 0.0]]), np.array([4.0, 4.0]), 2, (30, 40)
    )
    rows, cols = np.divmod(flat, 40)
    np.testing.assert_array_equal(rows[0], [18, 18, 22, 22])  # cell centres at +-h/2
    np.testing.assert_array_equal(cols[0], [8, 12, 8, 12])
    np.testing.assert_array_equal(inside[1], [False, False, False, True])  # (-2, -2) ... (2, 2)


def test_sampled_bhattacharyya_equals_the_dense_histograms(rng):
    bgr = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    binning = HsvBinning()
    bins = hsv_to_bins(hsv, binning)
    centres = rng.uniform(-40, 120, (80, 2))
    half = rng.uniform(0.5, 30, 80)
    flat, inside = square_sample_points(centres, half, 9, bins.shape)
    sampled = sample_bins_from_hsv(hsv, flat, binning)
    np.testing.assert_array_equal(sampled, bins.reshape(-1)[flat])
    dense, _ = sample_histograms(sampled, inside, 970)
    q = histogram(bins[10:30, 20:50], 970)
    np.testing.assert_allclose(
        sampled_bhattacharyya(sampled, inside, q), np.sqrt(dense) @ np.sqrt(q), atol=1e-12
    )
