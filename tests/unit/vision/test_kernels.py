"""The cues' inner loops: compiled (numba) and numpy twins agree; lazy region images are exact.

The core's loops (:mod:`cuetrack.vision.kernels`) and the plugins' own (stereo, outline), all
switched by the core's ``kernels.ENABLED``.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.interfaces import Frame
from cuetrack.vision import kernels
from cuetrack.vision.colour import (
    HsvBinning,
    LazyImage,
    frame_bins_lazy,
    frame_hsv,
    frame_hsv_lazy,
    hsv_to_bins,
)
from cuetrack_plugins.outline import kernels as outline_kernels
from cuetrack_plugins.stereo import kernels as stereo_kernels

needs_numba = pytest.mark.skipif(
    not kernels.HAVE_NUMBA, reason="numba is not installed (optional extra 'fast')"
)


def both_paths(monkeypatch, fn):
    """``fn()`` with the compiled loops, then with the numpy twins."""
    out = []
    for enabled in (True, False):
        monkeypatch.setattr(kernels, "ENABLED", enabled)
        out.append(fn())
    return out


def random_image(rng, h=60, w=80):
    return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)


def test_lazy_image_equals_the_full_conversion_whatever_the_requests(rng):
    image = random_image(rng)
    full = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    lazy = LazyImage(
        image.shape[:2],
        3,
        np.uint8,
        lambda y0, y1, x0, x1, out: cv2.cvtColor(image[y0:y1, x0:x1], cv2.COLOR_BGR2HSV),
    )
    covered = np.zeros(image.shape[:2], bool)
    for _ in range(12):
        y0, x0 = rng.integers(-5, 60), rng.integers(-5, 80)
        y1, x1 = y0 + rng.integers(0, 30), x0 + rng.integers(0, 30)
        buffer = lazy.ensure(y0, y1, x0, x1)
        covered[max(y0, 0) : max(y1, 0), max(x0, 0) : max(x1, 0)] = True
        np.testing.assert_array_equal(buffer[covered], full[covered])
    by0, by1, bx0, bx1 = lazy.box
    np.testing.assert_array_equal(lazy.buffer[by0:by1, bx0:bx1], full[by0:by1, bx0:bx1])
    np.testing.assert_array_equal(lazy.full(), full)


def test_padded_bin_image_has_the_out_of_range_bin_on_its_border(rng):
    image = random_image(rng)
    binning = HsvBinning()
    frame = Frame(0, 0.0, (image,))
    bins = frame_bins_lazy(frame, 0, binning)
    assert bins.buffer.shape == (62, 82) and bins.buffer.dtype == np.uint16
    full = bins.full()
    np.testing.assert_array_equal(
        full, hsv_to_bins(cv2.cvtColor(image, cv2.COLOR_BGR2HSV), binning)
    )
    border = np.ones(bins.buffer.shape, bool)
    border[1:-1, 1:-1] = False
    assert np.all(bins.buffer[border] == binning.n_bins)
    assert frame_hsv(frame, 0) is frame_hsv_lazy(frame, 0).buffer  # the full HSV shares the buffer


@needs_numba
def test_hsv_bins_compiled_equals_opencv_path(rng, monkeypatch):
    hsv = cv2.cvtColor(random_image(rng, 90, 70), cv2.COLOR_BGR2HSV)
    for binning in (HsvBinning(), HsvBinning(8, 8, 4, 0.3, 0.05)):
        compiled, opencv = both_paths(monkeypatch, lambda b=binning: hsv_to_bins(hsv, b, np.uint16))
        np.testing.assert_array_equal(compiled, opencv)


def grid_inputs(rng, n=300, h=60, w=80):
    cu = rng.uniform(-30, w + 30, n)
    cv = rng.uniform(-30, h + 30, n)
    hh = rng.uniform(0, 25, n)
    cu[:5], cv[:5], hh[:5] = -1e9, -1e9, 0.0  # non-regions
    return cu, cv, hh, (2.0 * np.arange(7) + 1.0) / 7 - 1.0


@needs_numba
def test_grid_kernels_agree(rng, monkeypatch):
    cu, cv, hh, offsets = grid_inputs(rng)
    coords = both_paths(monkeypatch, lambda: kernels.grid_coords(cu, cv, hh, offsets, 60, 80))
    for a, b in zip(coords[0][:3], coords[1][:3]):
        np.testing.assert_array_equal(a, b)
    assert coords[0][3] == coords[1][3]
    rows, cols, n_inside, _ = coords[1]
    buffer = np.full((62, 82), 970, np.uint16)
    buffer[1:-1, 1:-1] = rng.integers(0, 970, (60, 80))
    q = rng.random(970)
    q /= q.sum()
    compiled, numpy_twin = both_paths(
        monkeypatch, lambda: kernels.grid_bhattacharyya(buffer, rows, cols, n_inside, q)
    )
    np.testing.assert_allclose(compiled, numpy_twin, rtol=0, atol=1e-13)
    assert np.all(numpy_twin[n_inside == 0] == 0) and numpy_twin.max() > 0.1


@needs_numba
def test_disk_kernel_agrees(rng, monkeypatch):
    image = random_image(rng)
    table = rng.random(65536).astype(np.float32)
    n = 200
    centres = np.column_stack([rng.uniform(-20, 100, n), rng.uniform(-20, 80, n)])
    centres[0] = np.nan
    radii = rng.uniform(0, 15, n)
    radii[1] = np.nan
    pattern = (
        np.column_stack([np.cos(np.arange(16)), np.sin(np.arange(16))])
        * np.sqrt(np.arange(16) / 16)[:, None]
    )

    def run():
        lazy = frame_hsv_lazy(Frame(0, 0.0, (image,)), 0)
        return kernels.disk_table_mean(lazy, centres, radii, pattern, table)

    compiled, numpy_twin = both_paths(monkeypatch, run)
    np.testing.assert_array_equal(compiled, numpy_twin)
    assert numpy_twin[0] == 0 and numpy_twin[1] == 0 and numpy_twin.max() > 0


@needs_numba
def test_patch_kernels_agree(rng, monkeypatch):
    n, s = 150, 30
    uv0 = np.column_stack([rng.uniform(-10, 90, n), rng.uniform(-10, 70, n)]).astype(np.float32)
    uv0[0] = np.nan
    axes = rng.normal(0, 6, (n, 2, 2)).astype(np.float32)
    offsets = rng.uniform(-1, 3, (s, 2)).astype(np.float32)
    grey = cv2.GaussianBlur(random_image(rng)[..., 0], (0, 0), 1.5).astype(np.float32)
    view = (uv0, axes, grey, (0, 0), 80, 60)
    other = (uv0 + np.float32(1.5), axes * np.float32(1.1), grey[::-1].copy(), (0, 0), 80, 60)
    slices = [slice(0, 12), slice(12, 30)]
    compiled, numpy_twin = both_paths(
        monkeypatch, lambda: stereo_kernels.pair_ncc(view, other, offsets, slices, 0.5)
    )
    np.testing.assert_allclose(compiled, numpy_twin, rtol=0, atol=1e-12)
    assert np.isnan(numpy_twin[:, 0]).all() and np.isfinite(numpy_twin).sum() > 100
    box = stereo_kernels.patch_box(uv0, axes, offsets, 80, 60)
    u, v = stereo_kernels.patch_coordinates(uv0, axes, offsets)
    with np.errstate(invalid="ignore"):
        inside = (u >= 0) & (u <= 79) & (v >= 0) & (v <= 59)
    ui, vi = (u[inside] + np.float32(0.5)).astype(int), (v[inside] + np.float32(0.5)).astype(int)
    assert box[0] <= vi.min() and vi.max() < box[1] and box[2] <= ui.min() and ui.max() < box[3]


@needs_numba
def test_outline_kernels_agree(rng, monkeypatch):
    n, k = 150, 24
    uv0 = np.column_stack([rng.uniform(-10, 90, n), rng.uniform(-10, 70, n)])
    uv0[0] = np.nan
    down = np.column_stack([rng.normal(0, 2, n), rng.uniform(3, 15, n)])
    down[1] = 0.0  # a degenerate outline: no points counted
    theta = np.arange(k) * 2 * np.pi / k
    points = np.column_stack([np.cos(theta), 1.2 * np.sin(theta)])
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    grey = cv2.GaussianBlur(random_image(rng)[..., 0], (0, 0), 1.0).astype(np.float32)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    compiled, numpy_twin = both_paths(
        monkeypatch,
        lambda: outline_kernels.outline_sums(uv0, down, points, normals, gx, gy, (5, 3)),
    )
    np.testing.assert_allclose(compiled, numpy_twin, rtol=1e-9, atol=1e-9)
    assert (numpy_twin[:2] == 0).all()
    counted = numpy_twin[2:, 2]
    assert counted.max() == k and counted.min() < k  # outlines inside the crop and across its edge
    # |n . g| never exceeds |g|: the alignment share is in [0, 1].
    assert np.all(numpy_twin[:, 0] <= numpy_twin[:, 1] + 1e-9)


@needs_numba
@pytest.mark.parametrize("dims", [2, 3])
def test_patch_box_compiled_equals_numpy(rng, monkeypatch, dims):
    """The stereo cue's crop box: the compiled loop gives the numpy twin's box (NaN patches,
    patches off the image, and none meeting it)."""
    n, s = 300, 40
    uv0 = np.column_stack([rng.uniform(-60, 140, n), rng.uniform(-60, 120, n)]).astype(np.float32)
    uv0[:3] = np.nan
    axes = rng.normal(0, 6, (n, dims, 2)).astype(np.float32)
    axes[3:6] = np.nan
    offsets = rng.uniform(-1, 3, (s, dims)).astype(np.float32)
    for centres in (uv0, uv0 + np.float32(1000.0)):  # the second: no patch meets the image
        compiled, numpy_twin = both_paths(
            monkeypatch, lambda c=centres: stereo_kernels.patch_box(c, axes, offsets, 80, 60)
        )
        assert compiled == numpy_twin
    assert numpy_twin is None and compiled is None
