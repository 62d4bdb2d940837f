"""The outline cue's inner loop: image gradient along each particle's projected head ellipse,
compiled when numba is available, with its numpy twin (:mod:`cuetrack.vision.kernels`).
"""

from __future__ import annotations

import math

import numpy as np

from cuetrack.vision.kernels import compile_loop, enabled


def _ellipse_sums_py(cu, cv, dx, dy, points, normals, gx, gy):
    """One particle's sum of |n . g|, sum of |g| and count of outline points inside the gradient
    crop; the count is -1 when the particle has no outline (``down`` zero or not finite).

    ``cu, cv``: ellipse centre in crop pixels; ``dx, dy``: one head radius down (pixels)."""
    h, w = gx.shape
    rx, ry = dy, -dx  # right: down turned a quarter
    length = math.sqrt(dx * dx + dy * dy)
    if not (length > 0.0 and math.isfinite(cu + cv + length)):
        return 0.0, 0.0, -1
    inv = 1.0 / length
    aligned = 0.0
    magnitude = 0.0
    count = 0
    for j in range(points.shape[0]):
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
    return aligned, magnitude, count


# Compiled before the loops that call it (numba resolves the global when it compiles them).
_ellipse_sums = compile_loop(_ellipse_sums_py)


def _outline_sums_py(uv0, down, points, normals, gx, gy, gy0, gx0, out):
    """Per particle: sum of |n . g|, sum of |g| and the count of points inside the gradient crop."""
    for p in range(uv0.shape[0]):
        aligned, magnitude, count = _ellipse_sums(
            uv0[p, 0] - gx0, uv0[p, 1] - gy0, down[p, 0], down[p, 1], points, normals, gx, gy
        )
        out[p, 0], out[p, 1], out[p, 2] = aligned, magnitude, max(count, 0)


_outline_sums_nb = compile_loop(_outline_sums_py)


def _outline_prepare_py(pc, d, radii, centres, visible, reach_factor, down, uv0, ok, box):
    """The cue's per-camera set-up in one pass: each particle's ``down`` vector (its
    ``image_down``), whether it is scored (``ok``), its centre (NaN if not) and the rectangle
    ``box`` = (u_lo, v_lo, u_hi, v_hi) every scored outline point lies in (NaN if none)."""
    n = pc.shape[0]
    u_lo, v_lo, u_hi, v_hi = np.inf, np.inf, -np.inf, -np.inf
    for p in range(n):
        cu, cv, r = centres[p, 0], centres[p, 1], radii[p]
        reach = r * reach_factor
        good = visible[p] and math.isfinite(cu) and math.isfinite(cv) and math.isfinite(reach)
        ok[p] = good
        if not good:
            uv0[p, 0], uv0[p, 1] = np.nan, np.nan
            down[p, 0], down[p, 1] = np.nan, np.nan
            continue
        uv0[p, 0], uv0[p, 1] = cu, cv
        # HeadOutlineCue.image_down's operations in its order (visible: pc[p, 2] > 0).
        tilt = d[2] / pc[p, 2]
        du = d[0] - pc[p, 0] * tilt
        dv = d[1] - pc[p, 1] * tilt
        length = math.hypot(du, dv)
        if length == 0.0:
            down[p, 0], down[p, 1] = np.nan, np.nan
        else:
            scale = r / length
            down[p, 0], down[p, 1] = du * scale, dv * scale
        u_lo = min(u_lo, cu - reach)
        v_lo = min(v_lo, cv - reach)
        u_hi = max(u_hi, cu + reach)
        v_hi = max(v_hi, cv + reach)
    box[0], box[1], box[2], box[3] = u_lo, v_lo, u_hi, v_hi


def _outline_log_lik_py(
    uv0, down, points, normals, gx, gy, gy0, gx0, floor, min_count, sharpness, unseen, total
):
    """``total[p] += sharpness * (score - 1)`` (``unseen`` where not scored) of one camera:
    :func:`_ellipse_sums_py`'s sums, then the cue's score, in the numpy path's operations."""
    for p in range(uv0.shape[0]):
        aligned, magnitude, count = _ellipse_sums(
            uv0[p, 0] - gx0, uv0[p, 1] - gy0, down[p, 0], down[p, 1], points, normals, gx, gy
        )
        if count < 0:
            total[p] += unseen
            continue
        counted = float(count)
        denominator = max(magnitude + floor * counted, 1e-12)
        score = aligned / denominator
        if counted >= min_count and math.isfinite(score):
            total[p] += sharpness * (score - 1.0)
        else:
            total[p] += unseen


_outline_prepare_nb = compile_loop(_outline_prepare_py)
_outline_log_lik_nb = compile_loop(_outline_log_lik_py)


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


def outline_prepare(
    pc: np.ndarray,
    d: np.ndarray,
    radii: np.ndarray,
    centres: np.ndarray,
    visible: np.ndarray,
    reach_factor: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One camera's outline set-up by the compiled loop (call only when :func:`enabled`).

    Parameters
    ----------
    pc : (N, 3) float64 particle positions in the camera's coordinates
    d : (3,) float64 the rig's down direction in the camera's coordinates
    radii : (N,) float64, centres : (N, 2) float64, visible : (N,) bool (the views' camera row)
    reach_factor : float
        The farthest an outline point lies from its centre, in projected head radii.

    Returns
    -------
    down : (N, 2) float64 (NaN where not scored), uv0 : (N, 2) float64 (NaN where not scored),
    ok : (N,) bool, box : (4,) float64 ``u_lo, v_lo, u_hi, v_hi`` of the scored outlines (inf
    when none is scored).
    """
    n = pc.shape[0]
    down = np.empty((n, 2), np.float64)
    uv0 = np.empty((n, 2), np.float64)
    ok = np.empty(n, np.bool_)
    box = np.empty(4, np.float64)
    _outline_prepare_nb(
        np.ascontiguousarray(pc),
        np.ascontiguousarray(d, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        np.ascontiguousarray(centres, dtype=np.float64),
        np.ascontiguousarray(visible),
        float(reach_factor),
        down,
        uv0,
        ok,
        box,
    )
    return down, uv0, ok, box


def add_outline_log_lik(
    total, uv0, down, points, normals, gx, gy, origin, floor, min_count, sharpness, unseen
) -> None:
    """Add one camera's ``sharpness * (score - 1)`` (``unseen`` where not scored) to ``total``
    ``(N,) float64`` by the compiled loop (call only when :func:`enabled`): the same numbers as
    :func:`outline_sums` followed by the cue's score."""
    _outline_log_lik_nb(
        uv0,
        down,
        points,
        normals,
        gx,
        gy,
        int(origin[0]),
        int(origin[1]),
        float(floor),
        float(min_count),
        float(sharpness),
        float(unseen),
        total,
    )
