"""Compiled inner loops (optional numba), each with a pure-numpy twin: the helper and the core's loops.

The cues' per-frame work is "touch every sampled pixel of every particle once". numpy does that
in many whole-array passes with temporaries (coordinates, masks, indices, gathers, sorts); a
compiled loop does it in one pass per particle and is 5-20x faster (measured in
``docs/explanation/performance.md``). numba is an optional extra (``pip install cuetrack[fast]``):
without it, or with ``CUETRACK_NUMBA=0`` in the environment, every function here runs its numpy
twin, which gives the same numbers (bit for bit where the twin sums in the same order, to
rounding (1e-12) elsewhere; tests compare both).

Every function takes and returns plain arrays; the callers (:mod:`cuetrack.vision.colour`,
the cue plugins) own the meaning. The pattern, for any loop (plugins use it for their own: the
stereo cue's ``cuetrack_plugins.stereo.kernels``, the outline cue's
``cuetrack_plugins.outline.kernels``)::

    def _loop_py(a, out):          # plain loops over arrays, numba's subset of Python
        ...

    _loop_nb = compile_loop(_loop_py)   # the Python loop itself without numba

    def loop(a):
        out = np.empty(...)
        if enabled():
            _loop_nb(a, out)           # compiled
        else:
            ...                        # the numpy twin: whole-array operations, same numbers
        return out

and a test that runs both paths (``monkeypatch.setattr(kernels, "ENABLED", ...)``) and compares.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

import numpy as np

try:  # pragma: no cover - depends on the environment
    if os.environ.get("CUETRACK_NUMBA", "1") == "0":
        raise ImportError("disabled by CUETRACK_NUMBA=0")
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None  # type: ignore[assignment]
    HAVE_NUMBA = False

ENABLED = HAVE_NUMBA
"""Use the compiled loops (tests and benchmarks switch this off to run the numpy twins)."""


def enabled() -> bool:
    """True when the compiled loops are in use."""
    return ENABLED and HAVE_NUMBA


def compile_loop(fn: Callable[..., None]) -> Callable[..., None]:
    """``fn`` compiled by numba (``njit``, cached on disk, releasing the GIL); ``fn`` without numba.

    ``fn`` is a loop in numba's subset of Python that writes its results into arrays it is given;
    call the compiled version only when :func:`enabled` (without numba it would be the slow
    Python loop itself), else run the numpy twin.
    """
    if not HAVE_NUMBA:
        return fn
    compiled: Callable[..., None] = numba.njit(cache=True, nogil=True)(fn)
    return compiled


# -- colour: Eq. 12 bins of an HSV region -------------------------------------------------------


def _hsv_bins_py(hsv, lut, w_h, w_s, table, out):
    rows, cols = out.shape
    for i in range(rows):
        for j in range(cols):
            out[i, j] = table[
                lut[hsv[i, j, 0], 0] * w_h + lut[hsv[i, j, 1], 1] * w_s + lut[hsv[i, j, 2], 2]
            ]


_hsv_bins_nb = compile_loop(_hsv_bins_py)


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


_grid_coords_nb = compile_loop(_grid_coords_py)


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
        y0, y1, x0, x1 = (int(v) for v in box)
        return rows, cols, n_inside, (None if y1 <= y0 else (y0, y1, x0, x1))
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
    bounds = (
        int(rows_in.min()),
        int(rows_in.max()) + 1,
        int(cols_in.min()),
        int(cols_in.max()) + 1,
    )
    return rows, cols, n_inside, bounds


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


_grid_bc_nb = compile_loop(_grid_bc_py)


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


_disk_box_nb = compile_loop(_disk_box_py)
_disk_mean_nb = compile_loop(_disk_mean_py)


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


# -- geometry: the pinhole + distortion projection of camera points ------------------------------


def _project_points_py(pc, k, fx, fy, cx, cy, min_depth, max_radius, uv, in_front):
    n = pc.shape[0]
    check_radius = max_radius < np.inf
    for i in range(n):
        px, py, pz = pc[i, 0], pc[i, 1], pc[i, 2]
        front = pz > min_depth
        in_front[i] = front
        ok = front and math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)
        if ok and check_radius:
            ok = math.hypot(px / pz, py / pz) <= max_radius
        if not ok:
            uv[i, 0] = np.nan
            uv[i, 1] = np.nan
            continue
        # Camera._distort's operations in its order (so both give the same bits).
        z = 1.0 / pz
        x = px * z
        y = py * z
        r2 = x * x + y * y
        r4 = r2 * r2
        r6 = r4 * r2
        a1 = 2 * x * y
        a2 = r2 + 2 * x * x
        a3 = r2 + 2 * y * y
        cdist = 1 + k[0] * r2 + k[1] * r4 + k[4] * r6
        icdist2 = 1.0 / (1 + k[5] * r2 + k[6] * r4 + k[7] * r6)
        xd = x * cdist * icdist2 + k[2] * a1 + k[3] * a2 + k[8] * r2 + k[9] * r4
        yd = y * cdist * icdist2 + k[2] * a3 + k[3] * a1 + k[10] * r2 + k[11] * r4
        uv[i, 0] = xd * fx + cx
        uv[i, 1] = yd * fy + cy


_project_points_nb = compile_loop(_project_points_py)


def project_points(
    points_cam: np.ndarray, K: np.ndarray, k: np.ndarray, min_depth: float, max_radius: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """Pixels of camera points by the compiled loop, or None without it (the caller's numpy runs).

    The same numbers as :meth:`cuetrack.geometry.camera.Camera.project` for a camera without
    sensor tilt, in one pass instead of twenty whole-array operations.

    Parameters
    ----------
    points_cam : (N, 3) float64
        Points in camera coordinates.
    K : (3, 3) float64 intrinsics (the skew is ignored, as OpenCV does)
    k : (14,) float64 distortion coefficients in OpenCV's order, zero-padded
    min_depth, max_radius : see :class:`~cuetrack.geometry.camera.Camera`

    Returns
    -------
    uv : (N, 2) float64, NaN where not projected
    in_front : (N,) bool
    """
    if not enabled():
        return None
    pc = np.ascontiguousarray(points_cam, dtype=np.float64)
    n = pc.shape[0]
    uv = np.empty((n, 2), np.float64)
    in_front = np.empty(n, np.bool_)
    _project_points_nb(
        pc,
        k,
        float(K[0, 0]),
        float(K[1, 1]),
        float(K[0, 2]),
        float(K[1, 2]),
        float(min_depth),
        float(max_radius),
        uv,
        in_front,
    )
    return uv, in_front


def _sphere_views_py(uv, in_front, depth, radii, focal, u_max, v_max, margin, visible, image_radii):
    n = uv.shape[0]
    for i in range(n):
        u, v = uv[i, 0], uv[i, 1]
        visible[i] = in_front[i] and u >= -margin and u <= u_max and v >= -margin and v <= v_max
        if in_front[i]:
            image_radii[i] = focal * radii[i] / depth[i]
        else:
            image_radii[i] = np.nan


_sphere_views_nb = compile_loop(_sphere_views_py)


def sphere_views(
    uv: np.ndarray,
    in_front: np.ndarray,
    depth: np.ndarray,
    radii: np.ndarray,
    focal: float,
    width: int,
    height: int,
    margin: float,
    visible: np.ndarray,
    image_radii: np.ndarray,
) -> bool:
    """Visibility and image radii of projected spheres by the compiled loop; False without it.

    The same numbers as :meth:`cuetrack.geometry.rig.Rig.project`'s numpy: ``visible`` (N,)
    bool is ``in_front`` and inside the image with ``margin``; ``image_radii`` (N,) float64 is
    ``focal * radii / depth`` in front, NaN behind. Both are written in place.
    """
    if not enabled():
        return False
    _sphere_views_nb(
        uv,
        in_front,
        np.ascontiguousarray(depth),
        np.ascontiguousarray(np.broadcast_to(np.asarray(radii, np.float64), uv.shape[:1])),
        float(focal),
        float(width - 1 + margin),
        float(height - 1 + margin),
        float(margin),
        visible,
        image_radii,
    )
    return True
