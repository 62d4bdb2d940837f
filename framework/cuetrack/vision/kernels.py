"""Compiled inner loops of the image cues (optional numba), each with a pure-numpy twin.

The cues' per-frame work is "touch every sampled pixel of every particle once". numpy does that
in many whole-array passes with temporaries (coordinates, masks, indices, gathers, sorts); a
compiled loop does it in one pass per particle and is 5-20x faster (measured in
``docs/explanation/performance.md``). numba is an optional extra (``pip install cuetrack[fast]``):
without it, or with ``CUETRACK_NUMBA=0`` in the environment, every function here runs its numpy
twin, which gives the same numbers (bit for bit where the twin sums in the same order, to
rounding (1e-12) elsewhere; tests compare both).

Every function takes and returns plain arrays; the callers (:mod:`cuetrack.vision.colour`,
the cue plugins) own the meaning.
"""

from __future__ import annotations

import math
import os

import numpy as np

try:  # pragma: no cover - depends on the environment
    if os.environ.get("CUETRACK_NUMBA", "1") == "0":
        raise ImportError("disabled by CUETRACK_NUMBA=0")
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None
    HAVE_NUMBA = False

ENABLED = HAVE_NUMBA
"""Use the compiled loops (tests and benchmarks switch this off to run the numpy twins)."""


def enabled() -> bool:
    """True when the compiled loops are in use."""
    return ENABLED and HAVE_NUMBA


def _jit(fn):
    if not HAVE_NUMBA:
        return None
    return numba.njit(cache=True, nogil=True)(fn)


# -- colour: Eq. 12 bins of an HSV region -------------------------------------------------------


def _hsv_bins_py(hsv, lut, w_h, w_s, table, out):
    rows, cols = out.shape
    for i in range(rows):
        for j in range(cols):
            out[i, j] = table[
                lut[hsv[i, j, 0], 0] * w_h + lut[hsv[i, j, 1], 1] * w_s + lut[hsv[i, j, 2], 2]
            ]


_hsv_bins_nb = _jit(_hsv_bins_py)


def hsv_bins(
    hsv: np.ndarray,
    lut: np.ndarray,
    weights: np.ndarray,
    table: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray | None:
    """Bin image ``(h, w)`` of the table's dtype from an ``(h, w, 3) uint8`` HSV image, or None.

    ``lut`` (1, 256, 3) uint8 channel codes, ``weights`` (1, 3) code multipliers (the last 1),
    ``table`` packed code -> bin: the three tables of :class:`cuetrack.vision.colour.HsvBinning`.
    None without the compiled loops: the caller then runs its OpenCV path (the same integers).
    ``out`` (h, w) of the table's dtype, optional: written and returned.
    """
    if not enabled():
        return None
    if out is None or out.shape != hsv.shape[:2] or out.dtype != table.dtype:
        out = np.empty(hsv.shape[:2], table.dtype)
    _hsv_bins_nb(hsv, lut[0], int(weights[0, 0]), int(weights[0, 1]), table, out)
    return out


# -- body: square grids of bins and their Bhattacharyya coefficients ------------------------------


def _grid_coords_py(cu, cv, hh, offsets, height, width, rows, cols, n_inside, box):
    n, s = rows.shape
    y0, y1, x0, x1 = height, -1, width, -1
    for p in range(n):
        nr = 0
        nc = 0
        for k in range(s):
            c = np.floor(cu[p] + hh[p] * offsets[k] + 0.5)
            r = np.floor(cv[p] + hh[p] * offsets[k] + 0.5)
            c = -1.0 if c < -1.0 else (float(width) if c > width else c)
            r = -1.0 if r < -1.0 else (float(height) if r > height else r)
            cols[p, k] = int(c)
            rows[p, k] = int(r)
            if 0 <= c < width:
                nc += 1
            if 0 <= r < height:
                nr += 1
        n_inside[p] = nr * nc
        if nr * nc > 0:
            for k in range(s):
                r = rows[p, k]
                c = cols[p, k]
                if 0 <= r < height:
                    y0 = min(y0, r)
                    y1 = max(y1, r)
                if 0 <= c < width:
                    x0 = min(x0, c)
                    x1 = max(x1, c)
    box[0], box[1], box[2], box[3] = y0, y1 + 1, x0, x1 + 1


_grid_coords_nb = _jit(_grid_coords_py)


def grid_coords(
    cu: np.ndarray, cv: np.ndarray, hh: np.ndarray, offsets: np.ndarray, height: int, width: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int, int, int] | None]:
    """Pixel rows and columns of per-region square grids, clipped onto a 1-pixel border.

    Parameters
    ----------
    cu, cv, hh : (N,) float64
        Grid centres and half sides (a non-region: ``cu = cv = -1e9``, ``hh = 0``).
    offsets : (S,) float64
        Grid positions in ``(-1, 1)``.
    height, width : image size

    Returns
    -------
    rows, cols : (N, S) int32
        ``floor(c + h * offset + 0.5)`` clipped to ``[-1, height]`` / ``[-1, width]``.
    n_inside : (N,) int64
        Samples of the ``S x S`` grid inside the image.
    box : ``(y0, y1, x0, x1)`` covering every in-image sample of a region with any, or None.
    """
    n, s = cu.shape[0], offsets.shape[0]
    if enabled():
        rows = np.empty((n, s), np.int32)
        cols = np.empty((n, s), np.int32)
        n_inside = np.empty(n, np.int64)
        box = np.empty(4, np.int64)
        _grid_coords_nb(cu, cv, hh, offsets, height, width, rows, cols, n_inside, box)
        return rows, cols, n_inside, (None if box[1] <= box[0] else tuple(int(v) for v in box))
    colf = np.floor(cu[:, None] + hh[:, None] * offsets[None, :] + 0.5)
    rowf = np.floor(cv[:, None] + hh[:, None] * offsets[None, :] + 0.5)
    cols = np.clip(colf, -1, width).astype(np.int32)  # -1 and width: the border
    rows = np.clip(rowf, -1, height).astype(np.int32)
    col_in = (cols >= 0) & (cols < width)
    row_in = (rows >= 0) & (rows < height)
    n_inside = row_in.sum(axis=1) * col_in.sum(axis=1)
    counted = n_inside > 0
    if not np.any(counted):
        return rows, cols, n_inside, None
    rows_in, cols_in = rows[counted][row_in[counted]], cols[counted][col_in[counted]]
    box = (int(rows_in.min()), int(rows_in.max()) + 1, int(cols_in.min()), int(cols_in.max()) + 1)
    return rows, cols, n_inside, box


def _grid_bc_py(buffer, padded_width, rows, cols, n_inside, sqrt_q, out):
    n, s = rows.shape
    n_bins = sqrt_q.shape[0]
    counts = np.zeros(n_bins, np.int32)
    # sqrt(c + 1) - sqrt(c): adding it for every sample of a bin telescopes to sqrt(count), so
    # one pass without a list of the bins hit (which would need sorting to sum in order).
    steps = np.sqrt(np.arange(s * s + 1, dtype=np.float64))
    for p in range(n):
        total = 0.0
        for i in range(s):
            base = (rows[p, i] + 1) * padded_width + 1
            for j in range(s):
                b = buffer[base + cols[p, j]]
                c = counts[b]
                counts[b] = c + 1
                total += (steps[c + 1] - steps[c]) * sqrt_q[b]
        for i in range(s):
            base = (rows[p, i] + 1) * padded_width + 1
            for j in range(s):
                counts[buffer[base + cols[p, j]]] = 0
        out[p] = total / math.sqrt(float(max(n_inside[p], 1)))


_grid_bc_nb = _jit(_grid_bc_py)


def grid_bhattacharyya(
    buffer: np.ndarray, rows: np.ndarray, cols: np.ndarray, n_inside: np.ndarray, q: np.ndarray
) -> np.ndarray:
    """Bhattacharyya coefficients of square-grid samples of a padded bin image against ``q``.

    Parameters
    ----------
    buffer : (H + 2, W + 2) uint16
        Bin image with a 1-pixel border of bin ``B = len(q)`` (which counts in no bin).
    rows, cols : (N, S) int32 from :func:`grid_coords`
    n_inside : (N,) int64 from :func:`grid_coords`
    q : (B,) float64 normalised target histogram

    Returns
    -------
    (N,) float64 ``sum_b sqrt(p_b q_b)`` with ``p`` the histogram of the in-image samples; 0
    where none. The compiled loop sums in another order than the numpy twin: they agree to
    rounding (1e-15).
    """
    sqrt_q = np.append(np.sqrt(np.maximum(np.asarray(q, dtype=np.float64), 0.0)), 0.0)
    n, s = rows.shape
    padded_width = buffer.shape[1]
    flat_buffer = buffer.reshape(-1)
    if enabled():
        out = np.empty(n, np.float64)
        _grid_bc_nb(flat_buffer, padded_width, rows, cols, n_inside, sqrt_q, out)
        return out
    flat = ((rows + 1) * padded_width)[:, :, None] + (cols + 1)[:, None, :]
    sample_bins = np.take(flat_buffer, flat.reshape(n, s * s))
    k = s * s
    ordered = np.sort(sample_bins, axis=1)
    run_start = np.empty(ordered.shape, dtype=bool)
    run_start[:, 0] = True
    np.not_equal(ordered[:, 1:], ordered[:, :-1], out=run_start[:, 1:])
    starts = np.flatnonzero(run_start)
    run_length = np.diff(np.append(starts, n * k))
    contribution = np.sqrt(run_length) * sqrt_q[ordered.reshape(-1)[starts]]
    total = np.bincount(starts // k, weights=contribution, minlength=n)
    return total / np.sqrt(np.maximum(n_inside, 1))


# -- skin: mean of a table over disk samples ------------------------------------------------------


def _disk_box_py(cu, cv, rr, pattern, height, width, box):
    n = cu.shape[0]
    k = pattern.shape[0]
    y0, y1, x0, x1 = height, -1, width, -1
    for p in range(n):
        for j in range(k):
            c = np.floor(cu[p] + rr[p] * pattern[j, 0] + 0.5)
            r = np.floor(cv[p] + rr[p] * pattern[j, 1] + 0.5)
            if 0 <= c < width and 0 <= r < height:
                y0 = min(y0, int(r))
                y1 = max(y1, int(r))
                x0 = min(x0, int(c))
                x1 = max(x1, int(c))
    box[0], box[1], box[2], box[3] = y0, y1 + 1, x0, x1 + 1


def _disk_mean_py(cu, cv, rr, pattern, height, width, hsv, table, out):
    n = cu.shape[0]
    k = pattern.shape[0]
    for p in range(n):
        total = 0.0
        m = 0
        for j in range(k):
            c = np.floor(cu[p] + rr[p] * pattern[j, 0] + 0.5)
            r = np.floor(cv[p] + rr[p] * pattern[j, 1] + 0.5)
            if 0 <= c < width and 0 <= r < height:
                at = (int(r) * width + int(c)) * 3
                total += float(table[(int(hsv[at]) << 8) | int(hsv[at + 1])])
                m += 1
        out[p] = total / max(m, 1)


_disk_box_nb = _jit(_disk_box_py)
_disk_mean_nb = _jit(_disk_mean_py)


def disk_table_mean(
    hsv_image, centres: np.ndarray, radii: np.ndarray, pattern: np.ndarray, table: np.ndarray
) -> np.ndarray:
    """Mean of ``table[(H << 8) | S]`` over each particle's disk samples (the skin cue's Eq. 15).

    Parameters
    ----------
    hsv_image : :class:`~cuetrack.vision.colour.LazyImage` of ``(H, W, 3) uint8`` HSV
        Only the rectangle the samples cover is converted.
    centres : (N, 2) float64 disk centres (NaN: none)
    radii : (N,) float64 disk radii in pixels (NaN: none)
    pattern : (K, 2) float64 points in the unit disk
    table : (65536,) float32 value of every raw ``(H, S)`` pair

    Returns
    -------
    (N,) float64 mean over the samples inside the image (summed in float64: exact for float32
    table values, so both paths agree to the last bit); 0 where none is inside.
    """
    from cuetrack.vision.cue_utils import sample_pixels

    height, width = hsv_image.height, hsv_image.width
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    ok = np.isfinite(centres).all(axis=1) & np.isfinite(radii)
    cu = np.where(ok, centres[:, 0], -1e9)  # the same substitutions as sample_pixels
    cv = np.where(ok, centres[:, 1], -1e9)
    rr = np.where(ok, np.maximum(radii, 0.0), 0.0)
    n = cu.shape[0]
    if enabled():
        box = np.empty(4, np.int64)
        _disk_box_nb(cu, cv, rr, pattern, height, width, box)
        out = np.zeros(n, np.float64)
        if box[1] <= box[0]:
            return out
        buffer = hsv_image.ensure(int(box[0]), int(box[1]), int(box[2]), int(box[3]))
        _disk_mean_nb(cu, cv, rr, pattern, height, width, buffer.reshape(-1), table, out)
        return out
    flat, inside = sample_pixels(centres, radii, pattern, (height, width))
    n_inside = inside.sum(axis=1)
    if not n_inside.any():
        return np.zeros(n)
    used = flat[inside]
    rows = used // width
    cols = used - rows * width
    buffer = hsv_image.ensure(
        int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1
    )
    channels = buffer.reshape(-1)
    at = flat * 3
    key = (np.take(channels, at).astype(np.intp) << 8) | np.take(channels, at + 1)
    values = np.take(table, key).astype(np.float64)
    return np.where(inside, values, 0.0).sum(axis=1) / np.maximum(n_inside, 1)


# -- stereo: grey samples of linearised patches and their normalised cross-correlation -----------


def _patch_sample_py(uv0, axes, offsets, width, height, grey, gy0, gx0, gw, values, inside):
    n = uv0.shape[0]
    s = offsets.shape[0]
    half = np.float32(0.5)
    wmax = np.float32(width - 1)
    hmax = np.float32(height - 1)
    zero = np.float32(0.0)
    dims = offsets.shape[1]
    for p in range(n):
        for k in range(s):
            u = uv0[p, 0]
            v = uv0[p, 1]
            for d in range(dims):
                u += offsets[k, d] * axes[p, d, 0]
                v += offsets[k, d] * axes[p, d, 1]
            if u >= zero and u <= wmax and v >= zero and v <= hmax:
                inside[p, k] = True
                values[p, k] = grey[(int(v + half) - gy0) * gw + int(u + half) - gx0]
            else:
                inside[p, k] = False
                values[p, k] = 0.0


_patch_sample_nb = _jit(_patch_sample_py)


def patch_coordinates(
    uv0: np.ndarray, axes: np.ndarray, offsets: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(N, S) float32`` pixel u and v of ``uv0 + sum_d o_d * axis_d`` (float32 arithmetic).

    ``axes`` (N, D, 2): the pixel vectors of the patch's D unit offsets (D = 2: a plane; 3: a
    third, depth axis); ``offsets`` (S, D).
    """
    u = uv0[:, 0:1].copy()
    v = uv0[:, 1:2].copy()
    for d in range(offsets.shape[1]):  # in order, as the compiled loop adds them
        u = u + offsets[None, :, d] * axes[:, d, 0:1]
        v = v + offsets[None, :, d] * axes[:, d, 1:2]
    return u, v


def patch_box(
    uv0: np.ndarray, axes: np.ndarray, offsets: np.ndarray, width: int, height: int
) -> tuple[int, int, int, int] | None:
    """``(y0, y1, x0, x1)`` covering every in-image patch sample, or None if no patch meets the image.

    ``uv0`` (N, 2) float32 patch centres, ``axes`` (N, D, 2) float32 pixel vectors of the patch's
    D unit offsets, ``offsets`` (S, D) float32. A sample is inside when
    ``0 <= u <= width - 1`` and ``0 <= v <= height - 1``; its pixel is ``int(u + 0.5)``.
    The box is the union of each patch's bounding box (from the offsets' extremes, plus a pixel
    for rounding) over the patches that meet the image: O(N), not O(N S), and a superset of
    the samples' box, which is all a crop needs.
    """
    omin = offsets.min(axis=0).astype(np.float64)
    omax = offsets.max(axis=0).astype(np.float64)
    a = axes.astype(np.float64)
    bounds = []
    for d in range(2):  # u, then v
        lo = uv0[:, d].astype(np.float64)
        hi = lo.copy()
        for k in range(offsets.shape[1]):
            along = np.stack([omin[k] * a[:, k, d], omax[k] * a[:, k, d]])
            lo = lo + along.min(axis=0)
            hi = hi + along.max(axis=0)
        bounds.append((lo, hi))
    (ulo, uhi), (vlo, vhi) = bounds
    with np.errstate(invalid="ignore"):
        meets = (uhi >= -1) & (ulo <= width) & (vhi >= -1) & (vlo <= height)  # False for NaN
    if not meets.any():
        return None
    x0 = max(int(np.floor(ulo[meets].min())) - 1, 0)
    x1 = min(int(np.ceil(uhi[meets].max())) + 2, width)
    y0 = max(int(np.floor(vlo[meets].min())) - 1, 0)
    y1 = min(int(np.ceil(vhi[meets].max())) + 2, height)
    if x0 >= x1 or y0 >= y1:
        return None
    return y0, y1, x0, x1


def patch_samples(
    uv0: np.ndarray,
    axes: np.ndarray,
    offsets: np.ndarray,
    width: int,
    height: int,
    grey: np.ndarray,
    origin: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Grey values ``(N, S) float32`` (0 outside) and in-image mask ``(N, S)`` of patch samples.

    ``grey`` (h, w) float32 covers image rows ``origin[0]:`` and columns ``origin[1]:`` and
    every in-image sample (see :func:`patch_box`).
    """
    n, s = uv0.shape[0], offsets.shape[0]
    gy0, gx0 = origin
    if enabled():
        values = np.empty((n, s), np.float32)
        inside = np.empty((n, s), np.bool_)
        _patch_sample_nb(
            uv0,
            axes,
            offsets,
            width,
            height,
            grey.reshape(-1),
            gy0,
            gx0,
            grey.shape[1],
            values,
            inside,
        )
        return values, inside
    u, v = patch_coordinates(uv0, axes, offsets)
    with np.errstate(invalid="ignore"):
        inside = (u >= 0) & (u <= width - 1) & (v >= 0) & (v <= height - 1)
    ui = (np.where(inside, u, gx0) + np.float32(0.5)).astype(np.intp) - gx0
    vi = (np.where(inside, v, gy0) + np.float32(0.5)).astype(np.intp) - gy0
    values = np.take(grey.reshape(-1), vi * grey.shape[1] + ui)
    return np.where(inside, values, np.float32(0.0)), inside


def _masked_ncc_py(a, b, mask, start, stop, min_count, out):
    n = a.shape[0]
    for p in range(n):
        count = 0
        sa = 0.0
        sb = 0.0
        for k in range(start, stop):
            if mask[p, k]:
                count += 1
                sa += a[p, k]
                sb += b[p, k]
        if count < min_count:
            out[p] = np.nan
            continue
        ma = sa / count
        mb = sb / count
        cov = 0.0
        va = 0.0
        vb = 0.0
        for k in range(start, stop):
            if mask[p, k]:
                da = a[p, k] - ma
                db = b[p, k] - mb
                cov += da * db
                va += da * da
                vb += db * db
        # A floor on the variance: sensor noise alone (a few grey levels) must not look like a match.
        floor = max(count * 16.0, 1e-6)
        out[p] = cov / max(math.sqrt(va * vb), floor)


_masked_ncc_nb = _jit(_masked_ncc_py)


def masked_ncc(
    a: np.ndarray, b: np.ndarray, mask: np.ndarray, start: int, stop: int, min_valid: float
) -> np.ndarray:
    """NCC of samples ``start:stop`` of ``a``, ``b`` ``(N, S) float32`` where ``mask`` ``(N, S)``.

    Accumulated in float64. Returns ``(N,) float64``; NaN where fewer than ``min_valid`` of the
    ``stop - start`` samples are valid. The denominator has a floor of ``4^2`` grey levels per
    sample, so flat patches (no texture in either view) get an NCC near 0.
    """
    min_count = math.ceil(min_valid * (stop - start))  # count >= min_valid * S, as integers
    n = a.shape[0]
    if enabled():
        out = np.empty(n, np.float64)
        _masked_ncc_nb(a, b, mask, start, stop, max(min_count, 1), out)
        return out
    m = mask[:, start:stop]
    a = np.where(m, a[:, start:stop].astype(np.float64), 0.0)
    b = np.where(m, b[:, start:stop].astype(np.float64), 0.0)
    count = m.sum(axis=1)
    denom = np.maximum(count, 1)
    da = np.where(m, a - (a.sum(axis=1) / denom)[:, None], 0.0)
    db = np.where(m, b - (b.sum(axis=1) / denom)[:, None], 0.0)
    cov = np.einsum("ns,ns->n", da, db)
    var = np.sqrt(np.einsum("ns,ns->n", da, da) * np.einsum("ns,ns->n", db, db))
    floor = np.maximum(count * 16.0, 1e-6)
    ncc = cov / np.maximum(var, floor)
    return np.where(count >= max(min_count, 1), ncc, np.nan)


def _pair_ncc_py(
    uv0a,
    axa,
    ga,
    gya,
    gxa,
    gwa,
    wa,
    ha,
    uv0b,
    axb,
    gb,
    gyb,
    gxb,
    gwb,
    wb,
    hb,
    offsets,
    starts,
    stops,
    min_counts,
    out,
):
    n = uv0a.shape[0]
    half = np.float32(0.5)
    zero = np.float32(0.0)
    wamax, hamax = np.float32(wa - 1), np.float32(ha - 1)
    wbmax, hbmax = np.float32(wb - 1), np.float32(hb - 1)
    size = offsets.shape[0]
    dims = offsets.shape[1]
    va = np.empty(size, np.float32)
    vb = np.empty(size, np.float32)
    for p in range(n):
        for q in range(starts.shape[0]):
            m = 0
            sa = 0.0
            sb = 0.0
            for k in range(starts[q], stops[q]):
                ua = uv0a[p, 0]
                wva = uv0a[p, 1]
                ub = uv0b[p, 0]
                wvb = uv0b[p, 1]
                for d in range(dims):
                    o = offsets[k, d]
                    ua += o * axa[p, d, 0]
                    wva += o * axa[p, d, 1]
                    ub += o * axb[p, d, 0]
                    wvb += o * axb[p, d, 1]
                if not (ua >= zero and ua <= wamax and wva >= zero and wva <= hamax):
                    continue
                if not (ub >= zero and ub <= wbmax and wvb >= zero and wvb <= hbmax):
                    continue
                a = ga[(int(wva + half) - gya) * gwa + int(ua + half) - gxa]
                b = gb[(int(wvb + half) - gyb) * gwb + int(ub + half) - gxb]
                va[m] = a
                vb[m] = b
                sa += a
                sb += b
                m += 1
            if m < min_counts[q]:
                out[q, p] = np.nan
                continue
            ma = sa / m
            mb = sb / m
            cov = 0.0
            vara = 0.0
            varb = 0.0
            for k in range(m):
                da = va[k] - ma
                db = vb[k] - mb
                cov += da * db
                vara += da * da
                varb += db * db
            floor = max(m * 16.0, 1e-6)
            out[q, p] = cov / max(math.sqrt(vara * varb), floor)


_pair_ncc_nb = _jit(_pair_ncc_py)


def pair_ncc(
    view_a: tuple, view_b: tuple, offsets: np.ndarray, slices: list[slice], min_valid: float
) -> np.ndarray:
    """NCC of every particle's patches between two cameras: ``(patches, N) float64``, NaN where not comparable.

    ``view_a``, ``view_b``: ``(uv0, axes, grey, origin, width, height)`` of each camera (see
    :func:`patch_samples`). A sample counts where it is inside both images; a patch needs
    ``min_valid`` of its samples. Same numbers as :func:`patch_samples` + :func:`masked_ncc`
    (which is what runs without the compiled loops).
    """
    min_counts = np.array(
        [max(math.ceil(min_valid * (sl.stop - sl.start)), 1) for sl in slices], np.int64
    )
    if enabled():
        uv0a, axa, grey_a, (gya, gxa), wa, ha = view_a
        uv0b, axb, grey_b, (gyb, gxb), wb, hb = view_b
        out = np.empty((len(slices), uv0a.shape[0]), np.float64)
        starts = np.array([sl.start for sl in slices], np.int64)
        stops = np.array([sl.stop for sl in slices], np.int64)
        _pair_ncc_nb(
            uv0a,
            axa,
            grey_a.reshape(-1),
            gya,
            gxa,
            grey_a.shape[1],
            wa,
            ha,
            uv0b,
            axb,
            grey_b.reshape(-1),
            gyb,
            gxb,
            grey_b.shape[1],
            wb,
            hb,
            offsets,
            starts,
            stops,
            min_counts,
            out,
        )
        return out
    samples = []
    for uv0, axes, grey, origin, width, height in (view_a, view_b):
        samples.append(patch_samples(uv0, axes, offsets, width, height, grey, origin))
    (a, inside_a), (b, inside_b) = samples
    both = inside_a & inside_b
    return np.stack([masked_ncc(a, b, both, sl.start, sl.stop, min_valid) for sl in slices])


# -- outline: image gradient along each particle's projected head ellipse -------------------------


def _outline_sums_py(uv0, down, points, normals, gx, gy, gy0, gx0, out):
    """Per particle: sum of |n . g|, sum of |g| and the count of points inside the gradient crop."""
    n = uv0.shape[0]
    k = points.shape[0]
    h, w = gx.shape
    for p in range(n):
        aligned = 0.0
        magnitude = 0.0
        count = 0
        dx, dy = down[p, 0], down[p, 1]
        rx, ry = dy, -dx  # right: down turned a quarter
        length = math.sqrt(dx * dx + dy * dy)
        cu, cv = uv0[p, 0] - gx0, uv0[p, 1] - gy0
        if not (length > 0.0 and math.isfinite(cu + cv + length)):
            out[p, 0], out[p, 1], out[p, 2] = 0.0, 0.0, 0.0
            continue
        inv = 1.0 / length
        for j in range(k):
            u = cu + points[j, 0] * rx + points[j, 1] * dx
            v = cv + points[j, 0] * ry + points[j, 1] * dy
            if u < 0.0 or v < 0.0:
                continue
            b = int(u)
            a = int(v)
            if b >= w - 1 or a >= h - 1:
                continue
            fu = u - b
            fv = v - a
            # The numpy twin's order of operations, so both paths agree to rounding.
            sx = (gx[a, b] * (1 - fu) + gx[a, b + 1] * fu) * (1 - fv) + (
                gx[a + 1, b] * (1 - fu) + gx[a + 1, b + 1] * fu
            ) * fv
            sy = (gy[a, b] * (1 - fu) + gy[a, b + 1] * fu) * (1 - fv) + (
                gy[a + 1, b] * (1 - fu) + gy[a + 1, b + 1] * fu
            ) * fv
            nx = (normals[j, 0] * rx + normals[j, 1] * dx) * inv
            ny = (normals[j, 0] * ry + normals[j, 1] * dy) * inv
            aligned += abs(sx * nx + sy * ny)
            magnitude += math.sqrt(sx * sx + sy * sy)
            count += 1
        out[p, 0], out[p, 1], out[p, 2] = aligned, magnitude, count


_outline_sums_nb = _jit(_outline_sums_py)


def outline_geometry(
    uv0: np.ndarray, down: np.ndarray, points: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Every particle's outline points and unit normals in the image (numpy).

    Parameters
    ----------
    uv0 : (N, 2) float64
        Ellipse centres (pixels).
    down : (N, 2) float64
        Pixel vector of one head radius down; "right" is it turned a quarter, ``(dy, -dx)``.
    points, normals : (K, 2) float64
        Outline points and their unit normals as ``(right, down)`` coefficients.

    Returns
    -------
    u, v, nx, ny : (N, K) float64
        Point positions and normals (unit: right and down are orthogonal and equally long, so
        the normal's coefficients are divided by their length; 0 where ``down`` is 0).
    """
    right = np.stack([down[:, 1], -down[:, 0]], axis=1)
    u = (
        uv0[:, None, 0]
        + points[None, :, 0] * right[:, None, 0]
        + points[None, :, 1] * down[:, None, 0]
    )
    v = (
        uv0[:, None, 1]
        + points[None, :, 0] * right[:, None, 1]
        + points[None, :, 1] * down[:, None, 1]
    )
    length = np.hypot(down[:, 0], down[:, 1])
    scale = np.where(length > 0, length, 1.0)[:, None]
    nx = (normals[None, :, 0] * right[:, None, 0] + normals[None, :, 1] * down[:, None, 0]) / scale
    ny = (normals[None, :, 0] * right[:, None, 1] + normals[None, :, 1] * down[:, None, 1]) / scale
    return u, v, nx, ny


def outline_sums(uv0, down, points, normals, gx, gy, origin) -> np.ndarray:
    """Gradient sums along every particle's outline ellipse (the outline cue's inner loop).

    Parameters
    ----------
    uv0 : (N, 2) float64
        Ellipse centres (pixels; NaN: no outline).
    down : (N, 2) float64
        Pixel vector of one head radius down (see :func:`outline_geometry`).
    points, normals : (K, 2) float64
        Outline points and their unit normals as ``(right, down)`` coefficients.
    gx, gy : (h, w) float32
        Image gradient of a crop whose top-left pixel is ``origin = (y0, x0)``.

    Returns
    -------
    (N, 3) float64
        ``sum |n . g|``, ``sum |g|`` and the number of points (bilinear: with all four
        neighbours inside the crop) each sum covers.
    """
    uv0 = np.ascontiguousarray(uv0, dtype=np.float64)
    down = np.ascontiguousarray(down, dtype=np.float64)
    gy0, gx0 = int(origin[0]), int(origin[1])
    out = np.zeros((uv0.shape[0], 3), np.float64)
    if enabled():
        _outline_sums_nb(uv0, down, points, normals, gx, gy, gy0, gx0, out)
        return out
    h, w = gx.shape
    u, v, nx, ny = outline_geometry(uv0, down, points, normals)
    u, v = u - gx0, v - gy0
    length = np.hypot(down[:, 0], down[:, 1])
    ok = (np.isfinite(u) & np.isfinite(v)) & (np.isfinite(length) & (length > 0))[:, None]
    j0 = np.floor(np.where(ok, u, -1.0))
    i0 = np.floor(np.where(ok, v, -1.0))
    inside = ok & (j0 >= 0) & (j0 < w - 1) & (i0 >= 0) & (i0 < h - 1)
    fu = np.where(inside, u - j0, 0.0)
    fv = np.where(inside, v - i0, 0.0)
    flat = np.where(inside, i0 * w + j0, 0).astype(np.intp)
    sampled = []
    for image in (gx, gy):
        f = image.ravel().astype(np.float64)
        top = f[flat] * (1 - fu) + f[flat + 1] * fu
        bottom = f[flat + w] * (1 - fu) + f[flat + w + 1] * fu
        sampled.append(top * (1 - fv) + bottom * fv)
    sx, sy = sampled
    out[:, 0] = np.where(inside, np.abs(sx * nx + sy * ny), 0.0).sum(axis=1)
    out[:, 1] = np.where(inside, np.hypot(sx, sy), 0.0).sum(axis=1)
    out[:, 2] = inside.sum(axis=1)
    return out
