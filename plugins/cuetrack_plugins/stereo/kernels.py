"""The stereo cue's inner loops: grey samples of linearised patches and their normalised
cross-correlation, compiled when numba is available, each with its numpy twin
(:mod:`cuetrack.vision.kernels`: ``CUETRACK_NUMBA=0`` or no numba runs the twins).
"""

from __future__ import annotations

import math

import numpy as np

from cuetrack.vision.kernels import compile_loop, enabled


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


_patch_sample_nb = compile_loop(_patch_sample_py)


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


def _patch_bounds_py(uv0, axes, omin, omax, width, height, out):
    # out: u_lo, u_hi, v_lo, v_hi over the patches that meet the image (inf, -inf if none).
    n = uv0.shape[0]
    dims = omin.shape[0]
    out[0], out[1], out[2], out[3] = np.inf, -np.inf, np.inf, -np.inf
    bounds = np.empty(4, np.float64)
    for p in range(n):
        for d in range(2):
            lo = np.float64(uv0[p, d])
            hi = lo
            for k in range(dims):
                a = np.float64(axes[p, k, d])
                m1 = omin[k] * a
                m2 = omax[k] * a
                if m1 != m1 or m2 != m2:  # NaN, as numpy's min and max give
                    lo = np.nan
                    hi = np.nan
                else:
                    lo = lo + min(m1, m2)
                    hi = hi + max(m1, m2)
            bounds[2 * d] = lo
            bounds[2 * d + 1] = hi
        if bounds[1] >= -1 and bounds[0] <= width and bounds[3] >= -1 and bounds[2] <= height:
            out[0] = min(out[0], bounds[0])
            out[1] = max(out[1], bounds[1])
            out[2] = min(out[2], bounds[2])
            out[3] = max(out[3], bounds[3])


_patch_bounds_nb = compile_loop(_patch_bounds_py)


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
    if enabled():
        found = np.empty(4, np.float64)
        _patch_bounds_nb(uv0, axes, omin, omax, width, height, found)
        if not found[0] < np.inf:
            return None
        x0 = max(int(np.floor(found[0])) - 1, 0)
        x1 = min(int(np.ceil(found[1])) + 2, width)
        y0 = max(int(np.floor(found[2])) - 1, 0)
        y1 = min(int(np.ceil(found[3])) + 2, height)
        return None if x0 >= x1 or y0 >= y1 else (y0, y1, x0, x1)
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


_masked_ncc_nb = compile_loop(_masked_ncc_py)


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


_pair_ncc_nb = compile_loop(_pair_ncc_py)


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
