"""HSV colour histograms of the paper's Sec. 5 (Eqs. 12-14), vectorised over particles.

Bins (Eq. 12, with the paper's misprint ``Nh*Nh + Nh`` corrected to ``Nh*Ns + Nv``): a pixel whose
saturation and value are both above the thresholds falls into one of ``n_h * n_s`` hue-saturation
bins, ``bin = h_bin * n_s + s_bin``; every other pixel (grey, dark: its hue is noise) falls into one
of ``n_v`` value bins, ``bin = n_h * n_s + v_bin``. OpenCV's 8-bit HSV is used: H in [0, 180),
S and V in [0, 255]; the thresholds are fractions of 255 and strict (``S > s_min * 255``).

Bin images are computed once per image and frame and memoised in :attr:`Frame.cache`
(:func:`frame_bins`), so every cue and every particle share them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from cuetrack.interfaces import Frame
from cuetrack.vision import kernels

HUE_RANGE = 180  # OpenCV 8-bit hue is degrees / 2


def hue_bin(h: np.ndarray, n_h: int) -> np.ndarray:
    """Hue bin of OpenCV 8-bit hues (any integer array); hue is circular, so 180.. wraps to 0."""
    return (np.asarray(h, dtype=np.int64) % HUE_RANGE) * n_h // HUE_RANGE


def level_bin(x: np.ndarray, n: int) -> np.ndarray:
    """Bin of 8-bit saturations or values in [0, 255] into ``n`` equal bins."""
    return np.asarray(x, dtype=np.int64) * n // 256


@dataclass(frozen=True)
class HsvBinning:
    """The bin layout of Eq. 12 and lookup tables that apply it fast.

    Attributes
    ----------
    n_h, n_s, n_v : int
        Hue, saturation and value bins; ``n_bins = n_h * n_s + n_v``.
    s_min, v_min : float
        Saturation and value thresholds as fractions of 255 (paper: 0.1 and 0.2).
    """

    n_h: int = 30
    n_s: int = 32
    n_v: int = 10
    s_min: float = 0.1
    v_min: float = 0.2

    def __post_init__(self) -> None:
        for name in ("n_h", "n_s", "n_v"):
            value = getattr(self, name)
            if not 1 <= value <= 256 or int(value) != value:
                raise ValueError(f"{name} must be an integer in [1, 256], got {value!r}")
        if not (0.0 <= self.s_min <= 1.0 and 0.0 <= self.v_min <= 1.0):
            raise ValueError(f"s_min, v_min must be in [0, 1], got {self.s_min}, {self.v_min}")

    @property
    def n_bins(self) -> int:
        return self.n_h * self.n_s + self.n_v

    def chromatic(self, s: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``bool`` mask of pixels that go to a hue-saturation bin (strict thresholds)."""
        s = np.asarray(s, dtype=np.int64)
        v = np.asarray(v, dtype=np.int64)
        return (s > self.s_min * 255.0) & (v > self.v_min * 255.0)

    def bins_of(self, h: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bin index (int64, same shape) of HSV triples given as three integer arrays."""
        hs = hue_bin(h, self.n_h) * self.n_s + level_bin(s, self.n_s)
        return np.where(self.chromatic(s, v), hs, self.n_h * self.n_s + level_bin(v, self.n_v))

    # -- fast full-image path ------------------------------------------------------------------
    # cv2.LUT maps each channel to a small code (hue bin; saturation bin or "too grey"; value bin
    # and "too dark"), cv2.transform packs the three codes into one uint16 key, and a table maps
    # the key to the bin. Five passes over the image in C instead of numpy's strided channel
    # arithmetic: about 2.5x faster on a 640x480 image.

    @property
    def _n_s_codes(self) -> int:
        return self.n_s + 1  # code n_s: saturation at or below the threshold

    @property
    def _n_v_codes(self) -> int:
        return 2 * self.n_v  # code 2 * v_bin + (value above the threshold)

    @property
    def n_keys(self) -> int:
        """Number of packed channel-code keys (the fast path needs them to fit uint16)."""
        return self.n_h * self._n_s_codes * self._n_v_codes

    def channel_lut(self) -> np.ndarray:
        """``(1, 256, 3) uint8`` per-channel code table for ``cv2.LUT``."""
        x = np.arange(256)
        lut = np.empty((1, 256, 3), dtype=np.uint8)
        lut[0, :, 0] = hue_bin(x, self.n_h)
        lut[0, :, 1] = np.where(x > self.s_min * 255.0, level_bin(x, self.n_s), self.n_s)
        lut[0, :, 2] = 2 * level_bin(x, self.n_v) + (x > self.v_min * 255.0)
        return lut

    def code_weights(self) -> np.ndarray:
        """``(1, 3) float32`` matrix packing the channel codes into one key (``cv2.transform``)."""
        nsc, nvc = self._n_s_codes, self._n_v_codes
        return np.array([[nsc * nvc, nvc, 1]], dtype=np.float32)

    def key_table(self) -> np.ndarray:
        """``(n_h * (n_s + 1) * 2 n_v,) int32``: packed channel codes -> bin index."""
        hq, sq, vq = np.meshgrid(
            np.arange(self.n_h),
            np.arange(self._n_s_codes),
            np.arange(self._n_v_codes),
            indexing="ij",
        )
        chromatic = (sq < self.n_s) & (vq % 2 == 1)
        bins = np.where(
            chromatic, hq * self.n_s + np.minimum(sq, self.n_s - 1), self.n_h * self.n_s + vq // 2
        )
        return bins.ravel().astype(np.int32)


@lru_cache(maxsize=16)
def _tables(binning: HsvBinning) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return binning.channel_lut(), binning.code_weights(), binning.key_table()


@lru_cache(maxsize=16)
def _key_table_as(binning: HsvBinning, dtype: np.dtype) -> np.ndarray:
    return _tables(binning)[2].astype(dtype)


def hsv_to_bins(
    hsv: np.ndarray, binning: HsvBinning, dtype: type = np.int32, out: np.ndarray | None = None
) -> np.ndarray:
    """Bin index image of an OpenCV 8-bit HSV image.

    Parameters
    ----------
    hsv : (H, W, 3) uint8
        H in [0, 180), S and V in [0, 255] (``cv2.COLOR_BGR2HSV``).
    binning : HsvBinning

    dtype : integer type of the result (``np.uint16`` holds any binning of up to 65536 bins)
    out : (H, W) array of ``dtype``, optional
        Where the compiled loop may write the result (it is returned either way).

    Returns
    -------
    (H, W) int32 (or ``dtype``)
        Bin index in ``[0, binning.n_bins)``.
    """
    hsv = np.asarray(hsv, dtype=np.uint8)
    if hsv.ndim != 3 or hsv.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) HSV image, got shape {hsv.shape}")
    if hsv.size == 0:
        return np.zeros(hsv.shape[:2], dtype=dtype)
    if binning.n_keys > 65536:  # keys would not fit uint16: fine binnings take the plain numpy path
        return binning.bins_of(hsv[..., 0], hsv[..., 1], hsv[..., 2]).astype(dtype)
    lut, weights, table = _tables(binning)
    compiled = kernels.hsv_bins(hsv, lut, weights, _key_table_as(binning, np.dtype(dtype)), out)
    if compiled is not None:
        return compiled
    hsv = np.ascontiguousarray(hsv)
    codes = cv2.LUT(hsv, lut)
    # uint16 input keeps cv2.transform's output in uint16 (keys < 65536; exact small integers).
    keys = cv2.transform(codes.astype(np.uint16), weights)
    return np.take(_key_table_as(binning, np.dtype(dtype)), keys.reshape(hsv.shape[:2]))  # type: ignore[arg-type]


def hsv_bin_image(
    bgr: np.ndarray,
    n_h: int,
    n_s: int,
    n_v: int,
    s_min: float = 0.1,
    v_min: float = 0.2,
) -> np.ndarray:
    """Bin index of every pixel of a BGR image (Eq. 12).

    Parameters
    ----------
    bgr : (H, W, 3) uint8 BGR
    n_h, n_s, n_v : int
        Hue, saturation and value bins.
    s_min, v_min : float
        Pixels with ``S > s_min * 255`` and ``V > v_min * 255`` get a hue-saturation bin; the
        others a value bin offset by ``n_h * n_s``.

    Returns
    -------
    (H, W) int32
        Bin index in ``[0, n_h * n_s + n_v)``.
    """
    binning = HsvBinning(n_h, n_s, n_v, s_min, v_min)
    return hsv_to_bins(cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV), binning)


class LazyImage:
    """A per-pixel derived image of one camera frame, computed only inside the rectangles asked for.

    The tracking cues look at the part of the image the particle cloud covers, typically a few
    percent of it; converting and binning only that part keeps their cost independent of the
    image size. The image is a full-size buffer (optionally with a ``pad``-pixel border of
    ``fill``, where samples outside the image can land harmlessly) whose computed part is always
    one rectangle: a request outside it grows the rectangle to the union, computing only the
    (at most four) new strips. Because ``compute`` is per-pixel (colour conversion, table
    look-ups), every pixel has the same value whichever rectangles were asked for, in whatever
    order: results never depend on the restriction.

    Parameters
    ----------
    shape : (height, width) of the image (without the border)
    channels : int
        0 for a 2-d image, else the size of the last axis.
    dtype : numpy dtype of the buffer
    compute : callable ``(y0, y1, x0, x1, out) -> (y1 - y0, x1 - x0[, channels]) array``
        The values of image rows ``y0:y1``, columns ``x0:x1``; it may write them into ``out``
        (a view of the buffer) and return it.
    pad : int
        Border width around the image (buffer index ``[pad + row, pad + col]``).
    fill : int
        Value of the border.
    """

    def __init__(
        self,
        shape: tuple[int, int],
        channels: int,
        dtype: np.dtype | type,
        compute,
        pad: int = 0,
        fill: int = 0,
    ) -> None:
        self.height, self.width = int(shape[0]), int(shape[1])
        self.pad = int(pad)
        self._compute = compute
        full = (self.height + 2 * self.pad, self.width + 2 * self.pad) + (
            (channels,) if channels else ()
        )
        self.buffer = np.empty(
            full, dtype=dtype
        )  # np.empty: pages outside the region stay untouched
        if self.pad:
            p = self.pad
            self.buffer[:p] = fill
            self.buffer[-p:] = fill
            self.buffer[:, :p] = fill
            self.buffer[:, -p:] = fill
        self.box: tuple[int, int, int, int] | None = None  # computed rows y0:y1, columns x0:x1

    def ensure(self, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
        """Compute rows ``y0:y1`` and columns ``x0:x1`` (clipped to the image); return :attr:`buffer`."""
        y0, y1 = max(int(y0), 0), min(int(y1), self.height)
        x0, x1 = max(int(x0), 0), min(int(x1), self.width)
        if y0 >= y1 or x0 >= x1:
            return self.buffer
        if self.box is None:
            self._fill(y0, y1, x0, x1)
            self.box = (y0, y1, x0, x1)
            return self.buffer
        oy0, oy1, ox0, ox1 = self.box
        if y0 >= oy0 and y1 <= oy1 and x0 >= ox0 and x1 <= ox1:
            return self.buffer
        uy0, uy1, ux0, ux1 = min(y0, oy0), max(y1, oy1), min(x0, ox0), max(x1, ox1)
        # The union minus the old rectangle: full-width strips above and below, and the
        # left and right parts beside the old rectangle.
        for strip in (
            (uy0, oy0, ux0, ux1),
            (oy1, uy1, ux0, ux1),
            (oy0, oy1, ux0, ox0),
            (oy0, oy1, ox1, ux1),
        ):
            if strip[0] < strip[1] and strip[2] < strip[3]:
                self._fill(*strip)
        self.box = (uy0, uy1, ux0, ux1)
        return self.buffer

    def full(self) -> np.ndarray:
        """The whole image (computed), without the border."""
        self.ensure(0, self.height, 0, self.width)
        p = self.pad
        return self.buffer[p : p + self.height, p : p + self.width] if p else self.buffer

    def _fill(self, y0: int, y1: int, x0: int, x1: int) -> None:
        p = self.pad
        target = self.buffer[p + y0 : p + y1, p + x0 : p + x1]
        values = self._compute(y0, y1, x0, x1, target)
        if values is not target:  # computed elsewhere: copy in
            target[...] = values


def frame_hsv_lazy(frame: Frame, cam: int) -> LazyImage | None:
    """The camera's HSV image as a :class:`LazyImage` (``(H, W, 3) uint8``), one per frame; None if absent."""
    image = frame.images[cam] if cam < frame.n_cameras else None
    if image is None:
        return None

    def make() -> LazyImage:
        def convert(y0: int, y1: int, x0: int, x1: int, out: np.ndarray) -> np.ndarray:
            return cv2.cvtColor(image[y0:y1, x0:x1], cv2.COLOR_BGR2HSV, dst=out)

        return LazyImage(image.shape[:2], 3, np.uint8, convert)

    return frame.cache.get(("hsv_lazy", cam), make)


def frame_bins_lazy(frame: Frame, cam: int, binning: HsvBinning) -> LazyImage | None:
    """The camera's bin image as a :class:`LazyImage` ``(H + 2, W + 2) uint16`` with a 1-pixel border.

    The border holds the out-of-range bin ``binning.n_bins``: a sample clipped to one pixel
    outside the image lands there and counts in no bin. Computed from :func:`frame_hsv_lazy`, so
    the colour conversion is shared with every other cue. None where the camera has no image.
    """
    hsv = frame_hsv_lazy(frame, cam)
    if hsv is None:
        return None

    def make() -> LazyImage:
        def convert(y0: int, y1: int, x0: int, x1: int, out: np.ndarray) -> np.ndarray:
            return hsv_to_bins(
                hsv.ensure(y0, y1, x0, x1)[y0:y1, x0:x1], binning, np.uint16, out=out
            )

        return LazyImage((hsv.height, hsv.width), 0, np.uint16, convert, pad=1, fill=binning.n_bins)

    return frame.cache.get(("hsv_bins_lazy", cam, binning), make)


def frame_hsv(frame: Frame, cam: int) -> np.ndarray | None:
    """The ``(H, W, 3) uint8`` HSV image of camera ``cam``, computed once per frame; None if absent.

    Shares its buffer with :func:`frame_hsv_lazy` (the cues' region-restricted conversion).
    """
    lazy = frame_hsv_lazy(frame, cam)
    return None if lazy is None else lazy.full()


def frame_bins(
    frame: Frame,
    cam: int,
    n_h: int,
    n_s: int,
    n_v: int,
    s_min: float = 0.1,
    v_min: float = 0.2,
) -> np.ndarray | None:
    """The ``(H, W) int32`` bin image of camera ``cam`` (see :func:`hsv_bin_image`), memoised.

    Returns None where the camera has no image this frame.
    """
    binning = HsvBinning(n_h, n_s, n_v, s_min, v_min)

    def compute() -> np.ndarray | None:
        hsv = frame_hsv(frame, cam)
        return None if hsv is None else hsv_to_bins(hsv, binning)

    return frame.cache.get(("hsv_bins", cam, n_h, n_s, n_v, float(s_min), float(v_min)), compute)


def histogram(bins: np.ndarray, n_bins: int) -> np.ndarray:
    """Normalised ``(n_bins,) float64`` histogram of any array of bin indices (zeros if empty)."""
    counts = np.bincount(np.asarray(bins).ravel(), minlength=n_bins).astype(np.float64)
    total = counts.sum()
    return counts / total if total > 0 else counts


def square_sample_points(
    centres: np.ndarray,
    half_sizes: np.ndarray,
    samples_per_side: int,
    image_shape: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of a fixed ``S x S`` grid inside each square region.

    The grid points are the centres of an ``S x S`` tiling of the square
    ``[u - h, u + h] x [v - h, v + h]``, rounded to the nearest pixel (pixel centres at integer
    coordinates, as in OpenCV). Sample ``k = i * S + j`` is grid row ``i``, column ``j``.

    Parameters
    ----------
    centres : (N, 2) float64
        Square centres (u, v) in pixels; NaN marks a region that does not exist.
    half_sizes : (N,) float64
        Half side length in pixels (NaN or negative: no region).
    samples_per_side : int
        ``S``; each region gets ``S * S`` samples.
    image_shape : (height, width)

    Returns
    -------
    flat : (N, S*S) intp
        Flat pixel index ``row * width + col``, clipped into the image (meaningful only where
        ``inside``).
    inside : (N, S*S) bool
        The sample lies inside the image.
    """
    height, width = int(image_shape[0]), int(image_shape[1])
    s = int(samples_per_side)
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    half = np.asarray(half_sizes, dtype=np.float64).reshape(-1)
    n = centres.shape[0]
    offsets = (2.0 * np.arange(s) + 1.0) / s - 1.0  # (S,) in (-1, 1)
    ok = np.isfinite(centres).all(axis=1) & np.isfinite(half) & (half >= 0)
    cu = np.where(ok, centres[:, 0], -1e9)  # a non-region lands far outside: no sample inside
    cv = np.where(ok, centres[:, 1], -1e9)
    hh = np.where(ok, half, 0.0)
    # Work on the (N, S) row and column coordinates; only the final combination is (N, S, S).
    cols = np.floor(cu[:, None] + hh[:, None] * offsets[None, :] + 0.5)
    rows = np.floor(cv[:, None] + hh[:, None] * offsets[None, :] + 0.5)
    col_in = (cols >= 0) & (cols < width)
    row_in = (rows >= 0) & (rows < height)
    col_i = np.clip(cols, 0, width - 1).astype(np.intp)
    row_i = np.clip(rows, 0, height - 1).astype(np.intp)
    flat = (row_i * width)[:, :, None] + col_i[:, None, :]
    inside = row_in[:, :, None] & col_in[:, None, :]
    return flat.reshape(n, s * s), inside.reshape(n, s * s)


def sample_bins_from_hsv(hsv: np.ndarray, flat: np.ndarray, binning: HsvBinning) -> np.ndarray:
    """Bins of the sampled pixels only: ``(N, K) int32`` from an HSV image and flat indices.

    Cheaper than a full bin image when the samples are fewer than the pixels (400 particles with
    12 x 12 samples are 19 % of a 640 x 480 image).
    """
    pixels = np.take(hsv.reshape(-1, 3), flat.reshape(-1), axis=0).reshape(flat.shape + (3,))
    return hsv_to_bins(pixels, binning)


def sample_histograms(
    sample_bins: np.ndarray, inside: np.ndarray, n_bins: int
) -> tuple[np.ndarray, np.ndarray]:
    """Normalised histograms of per-region samples, all regions in one ``np.bincount``.

    Parameters
    ----------
    sample_bins : (N, K) integer
        Bin index of each region's samples.
    inside : (N, K) bool
        Samples to count (inside the image).
    n_bins : int

    Returns
    -------
    histograms : (N, n_bins) float64
        Rows sum to 1; all zeros where no sample counts.
    valid : (N,) bool
        At least one sample counts.
    """
    n = sample_bins.shape[0]
    # Per-region offsets put every region in its own block; uncounted samples go to one extra
    # dump slot past the last block.
    keys = np.where(
        inside, sample_bins + (np.arange(n, dtype=np.intp) * n_bins)[:, None], n * n_bins
    )
    counts = np.bincount(keys.ravel(), minlength=n * n_bins + 1)[: n * n_bins]
    n_inside = inside.sum(axis=1)
    hist = counts.reshape(n, n_bins) / np.maximum(n_inside, 1)[:, None]
    return hist, n_inside > 0


def region_histograms(
    bins: np.ndarray,
    centres: np.ndarray,
    half_sizes: np.ndarray,
    n_bins: int,
    samples_per_side: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Normalised colour histograms of many square regions at once.

    Each region is sampled on the fixed grid of :func:`square_sample_points`; samples outside the
    image are dropped and the histogram is normalised by the number that fell inside.

    Parameters
    ----------
    bins : (H, W) integer
        Bin image (:func:`hsv_bin_image`).
    centres : (N, 2) float64
        Region centres (u, v) in pixels.
    half_sizes : (N,) float64
        Half side lengths in pixels.
    n_bins : int
        Number of bins (``n_h * n_s + n_v``).
    samples_per_side : int

    Returns
    -------
    histograms : (N, n_bins) float64
        Rows sum to 1; all zeros where the region is invalid.
    valid : (N,) bool
        At least one sample of the region fell inside the image.
    """
    flat, inside = square_sample_points(centres, half_sizes, samples_per_side, bins.shape[:2])
    return sample_histograms(np.take(bins.reshape(-1), flat), inside, n_bins)


def sampled_bhattacharyya(sample_bins: np.ndarray, inside: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Bhattacharyya coefficients of per-region samples against ``q``, without dense histograms.

    ``BC_i = sum_b sqrt(p_ib q_b)`` with ``p_ib = n_ib / n_i``; only the (at most K) bins a
    region's samples hit contribute, so the cost is ``O(N K log K)`` instead of ``O(N B)``
    (allocating and square-rooting an ``(N, B)`` array dominates the dense path: 400 x 970).

    Parameters
    ----------
    sample_bins : (N, K) integer, in ``[0, B)``
    inside : (N, K) bool
    q : (B,) float64 normalised reference histogram

    Returns
    -------
    (N,) float64 in [0, 1]; 0 where no sample counts.
    """
    n, k = sample_bins.shape
    n_bins = q.shape[0]
    sqrt_q = np.append(np.sqrt(np.maximum(np.asarray(q, dtype=np.float64), 0.0)), 0.0)
    ordered = np.sort(np.where(inside, sample_bins, n_bins), axis=1)  # uncounted -> sqrt_q = 0
    run_start = np.empty(ordered.shape, dtype=bool)
    run_start[:, 0] = True
    np.not_equal(ordered[:, 1:], ordered[:, :-1], out=run_start[:, 1:])
    starts = np.flatnonzero(run_start)  # every row starts a run, so runs never span rows
    run_length = np.diff(np.append(starts, n * k))
    contribution = np.sqrt(run_length) * sqrt_q[ordered.reshape(-1)[starts]]
    total = np.bincount(starts // k, weights=contribution, minlength=n)
    n_inside = inside.sum(axis=1)
    return total / np.sqrt(np.maximum(n_inside, 1))


def bhattacharyya_coefficient(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``sum_i sqrt(p_i q_i)`` of histograms ``p`` (N, B) or (B,) and ``q`` (B,): (N,) or ()."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    return np.sqrt(np.maximum(p, 0.0)) @ np.sqrt(np.maximum(q, 0.0))


def bhattacharyya_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Bhattacharyya distance ``sqrt(max(0, 1 - sum_i sqrt(p_i q_i)))`` (Eq. 17).

    Parameters
    ----------
    p : (N, B) or (B,) float64
        Normalised histograms (an all-zero row gives distance 1).
    q : (B,) float64
        The reference histogram.

    Returns
    -------
    (N,) float64 (or a 0-d array for 1-d ``p``), in [0, 1].
    """
    coefficient = bhattacharyya_coefficient(p, q)
    return np.sqrt(np.maximum(0.0, 1.0 - coefficient))


def _grid_inputs(centres: np.ndarray, half_sizes: np.ndarray, samples_per_side: int):
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    half = np.asarray(half_sizes, dtype=np.float64).reshape(-1)
    s = int(samples_per_side)
    offsets = (2.0 * np.arange(s) + 1.0) / s - 1.0
    ok = np.isfinite(centres).all(axis=1) & np.isfinite(half) & (half >= 0)
    # The same substitutions as square_sample_points: a non-region lands far outside.
    cu = np.where(ok, centres[:, 0], -1e9)
    cv = np.where(ok, centres[:, 1], -1e9)
    hh = np.where(ok, half, 0.0)
    return cu, cv, hh, offsets


def grid_sample_bins(
    bins: LazyImage,
    centres: np.ndarray,
    half_sizes: np.ndarray,
    samples_per_side: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Bins of the :func:`square_sample_points` grids, read from a padded lazy bin image.

    The same pixels as :func:`square_sample_points`, but a sample outside the image is clipped
    onto the 1-pixel border of ``bins`` (which holds the out-of-range bin) instead of being
    masked, and only the rectangle the in-image samples cover is binned
    (:meth:`LazyImage.ensure`).

    Parameters
    ----------
    bins : LazyImage
        From :func:`frame_bins_lazy` (``pad = 1``, border = ``n_bins``).
    centres : (N, 2) float64
        Square centres (u, v) in pixels; NaN marks a region that does not exist.
    half_sizes : (N,) float64
        Half side lengths (NaN or negative: no region).
    samples_per_side : int
        ``S``; ``K = S * S`` samples per region, sample ``k = i * S + j`` at grid row ``i``,
        column ``j``.

    Returns
    -------
    sample_bins : (N, K) uint16
        Bin index, ``n_bins`` for samples outside the image.
    n_inside : (N,) int64
        Samples inside the image.
    """
    cu, cv, hh, offsets = _grid_inputs(centres, half_sizes, samples_per_side)
    rows, cols, n_inside, box = kernels.grid_coords(cu, cv, hh, offsets, bins.height, bins.width)
    buffer = bins.buffer if box is None else bins.ensure(*box)
    n, s = rows.shape
    flat = ((rows + 1) * buffer.shape[1])[:, :, None] + (cols + 1)[:, None, :]
    return np.take(buffer.reshape(-1), flat.reshape(n, s * s)), n_inside


def grid_bhattacharyya(
    bins: LazyImage,
    centres: np.ndarray,
    half_sizes: np.ndarray,
    samples_per_side: int,
    q: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Bhattacharyya coefficients against ``q`` of the grid samples of :func:`grid_sample_bins`.

    All regions at once, without dense ``(N, n_bins)`` histograms: only the bins a region's
    samples hit contribute (:func:`cuetrack.vision.kernels.grid_bhattacharyya`).

    Returns
    -------
    coefficients : (N,) float64 in [0, 1]; 0 where no sample is inside the image.
    n_inside : (N,) int64
    """
    cu, cv, hh, offsets = _grid_inputs(centres, half_sizes, samples_per_side)
    rows, cols, n_inside, box = kernels.grid_coords(cu, cv, hh, offsets, bins.height, bins.width)
    buffer = bins.buffer if box is None else bins.ensure(*box)
    return kernels.grid_bhattacharyya(buffer, rows, cols, n_inside, q), n_inside
