"""Triangulation of points seen by two or more cameras of a rig, vectorised over points.

Pixels are distorted image coordinates as they appear in the images; NaN marks a camera that did
not see a point. Results are in reference (camera-0) coordinates, metres. A point comes out NaN
when fewer than two cameras saw it, when its rays are (nearly) parallel (spread below
``min_angle``), or when the solution lies behind a camera that saw it (diverging rays).
"""

from __future__ import annotations

import numpy as np

from cuetrack.geometry.rig import Rig

# Default smallest ray spread (radians) that still gives a point: 1e-4 rad is the parallax of a
# point 2 km away seen over a 0.2 m baseline, and a fifth of a pixel at f = 2000 px. Below that
# the depth is meaningless while the linear algebra would still return a number.
MIN_ANGLE = 1e-4


def _check_pixels(rig: Rig, pixels: np.ndarray) -> np.ndarray:
    pixels = np.asarray(pixels, dtype=np.float64)
    if pixels.ndim != 3 or pixels.shape[0] != rig.n_cameras or pixels.shape[2] != 2:
        raise ValueError(f"pixels must have shape (C={rig.n_cameras}, N, 2), got {pixels.shape}")
    return pixels


def _normalised(rig: Rig, pixels: np.ndarray) -> np.ndarray:
    """``(C, N, 2)`` undistorted normalised coordinates (NaN where not seen)."""
    return np.stack([cam.undistort_pixels(pixels[c]) for c, cam in enumerate(rig.cameras)])


def _directions(rig: Rig, normalised: np.ndarray) -> np.ndarray:
    """``(C, N, 3)`` unit ray directions in reference coordinates from normalised coordinates."""
    d_cam = np.concatenate([normalised, np.ones(normalised.shape[:2] + (1,))], axis=2)
    # Row-vector form of R_c^T d for every point: d^T R_c.
    d = np.einsum("cni,cij->cnj", d_cam, rig.R)
    return d / np.linalg.norm(d, axis=2, keepdims=True)


def _centres(rig: Rig) -> np.ndarray:
    """``(C, 3)`` camera centres in reference coordinates."""
    return -np.einsum("cji,cj->ci", rig.R, rig.T)


def _spread_ok(directions: np.ndarray, valid: np.ndarray, min_angle: float) -> np.ndarray:
    """``(N,) bool``: at least two valid rays, spread at least ``min_angle`` apart.

    The spread is measured by the smallest eigenvalue of ``sum_c (I - d_c d_c^T)`` over the valid
    rays, which is ``1 - cos(angle)`` for two rays and 0 when all rays are parallel.
    """
    d = np.where(valid[:, :, None], directions, 0.0)
    A = np.where(valid[:, :, None, None], np.eye(3), 0.0) - d[:, :, :, None] * d[:, :, None, :]
    smallest = np.linalg.eigvalsh(A.sum(axis=0))[:, 0]
    return (valid.sum(axis=0) >= 2) & (smallest > 1.0 - np.cos(min_angle))


def _in_front(rig: Rig, points: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """``(N,) bool``: positive depth in every camera that saw the point."""
    depth = np.einsum("cj,nj->cn", rig.R[:, 2, :], points) + rig.T[:, 2:3]
    with np.errstate(invalid="ignore"):
        return np.all(~valid | (depth > 0), axis=0)


def rays(rig: Rig, cam: int, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Back-project distorted pixels of camera ``cam`` into rays in reference coordinates.

    Parameters
    ----------
    rig : Rig
    cam : int
        Camera index.
    pixels : (N, 2) float64
        Distorted pixel coordinates (NaN where not seen).

    Returns
    -------
    origins : (N, 3) float64
        The camera centre, repeated (NaN rows where the pixel is NaN or has no undistortion).
    directions : (N, 3) float64
        Unit directions (NaN rows likewise). The ray is ``origins + a * directions``, ``a > 0``.
    """
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    normalised = rig.cameras[cam].undistort_pixels(pixels)
    d_cam = np.column_stack([normalised, np.ones(pixels.shape[0])])
    directions = d_cam @ rig.R[cam]
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    origins = np.tile(rig.camera_centre(cam), (pixels.shape[0], 1))
    origins[~np.isfinite(directions).all(axis=1)] = np.nan
    return origins, directions


def triangulate_rays(rig: Rig, pixels: np.ndarray, min_angle: float = MIN_ANGLE) -> np.ndarray:
    """Least-squares intersection of the rays of all cameras that saw each point.

    The point minimising the sum of squared distances to the valid rays: the solution of
    ``sum_c (I - d_c d_c^T) x = sum_c (I - d_c d_c^T) o_c``. For two cameras this is the midpoint
    of the two rays' closest points (the symmetric form of the paper's Eqs. 20-22).

    Parameters
    ----------
    rig : Rig
    pixels : (C, N, 2) float64
        Distorted pixel coordinates per camera, NaN where camera c did not see point n.
    min_angle : float
        Smallest ray spread in radians (see module docstring); below it the point is NaN.

    Returns
    -------
    points : (N, 3) float64
        Reference-frame points, metres; NaN rows as described in the module docstring.
    """
    pixels = _check_pixels(rig, pixels)
    directions = _directions(rig, _normalised(rig, pixels))
    valid = np.isfinite(directions).all(axis=2)  # (C, N)
    ok = _spread_ok(directions, valid, min_angle)

    d = np.where(valid[:, :, None], directions, 0.0)
    projector = (
        np.where(valid[:, :, None, None], np.eye(3), 0.0) - d[..., :, None] * d[..., None, :]
    )
    centres = _centres(rig)  # (C, 3)
    A = projector.sum(axis=0)  # (N, 3, 3)
    b = np.einsum("cnij,cj->ni", projector, centres)  # (N, 3)
    A[~ok] = np.eye(3)  # keep the batched solve regular; these rows become NaN below
    points = np.linalg.solve(A, b[:, :, None])[:, :, 0]
    ok &= _in_front(rig, points, valid)
    points[~ok] = np.nan
    return points


def triangulate_dlt(rig: Rig, pixels: np.ndarray, min_angle: float = MIN_ANGLE) -> np.ndarray:
    """Linear (DLT) triangulation on undistorted normalised coordinates.

    With ``P_c = [R_c | T_c]`` and normalised coordinates ``(x, y)`` each valid view contributes
    the rows ``x P_c[2] - P_c[0]`` and ``y P_c[2] - P_c[1]`` to ``A X = 0``; the homogeneous
    point is the right singular vector of the smallest singular value (batched SVD).

    Parameters
    ----------
    rig : Rig
    pixels : (C, N, 2) float64
        Distorted pixel coordinates per camera, NaN where camera c did not see point n.
    min_angle : float
        Smallest ray spread in radians (as for :func:`triangulate_rays`).

    Returns
    -------
    points : (N, 3) float64
        Reference-frame points, metres; NaN under the same rules as :func:`triangulate_rays`.
    """
    pixels = _check_pixels(rig, pixels)
    normalised = _normalised(rig, pixels)  # (C, N, 2)
    directions = _directions(rig, normalised)
    valid = np.isfinite(directions).all(axis=2)
    ok = _spread_ok(directions, valid, min_angle)

    P = np.concatenate([rig.R, rig.T[:, :, None]], axis=2)  # (C, 3, 4)
    xy = np.where(valid[:, :, None], normalised, 0.0)
    rows = xy[:, :, :, None] * P[:, None, 2:3, :] - P[:, None, 0:2, :]  # (C, N, 2, 4)
    rows = np.where(valid[:, :, None, None], rows, 0.0)  # unseen views add nothing
    A = rows.transpose(1, 0, 2, 3).reshape(pixels.shape[1], 2 * rig.n_cameras, 4)  # (N, 2C, 4)
    _, _, vh = np.linalg.svd(A)
    homogeneous = vh[:, -1, :]  # (N, 4)
    w = homogeneous[:, 3:4]
    ok &= np.abs(w[:, 0]) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        points = homogeneous[:, :3] / w
    points[~ok] = np.nan
    ok &= _in_front(rig, points, valid)
    points[~ok] = np.nan
    return points


def reprojection_errors(rig: Rig, points: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """Distance in pixels between each point's projection and its observation in every camera.

    Parameters
    ----------
    rig : Rig
    points : (N, 3) float64
        Reference-frame points, metres.
    pixels : (C, N, 2) float64
        Observed distorted pixel coordinates, NaN where not observed.

    Returns
    -------
    errors : (C, N) float64
        NaN where not observed, where the point is NaN or it has no projection in camera c.
    """
    pixels = _check_pixels(rig, pixels)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if points.shape[0] != pixels.shape[1]:
        raise ValueError(f"{points.shape[0]} points but pixels for {pixels.shape[1]}")
    centres, _, _ = rig.project(points)
    return np.linalg.norm(centres - pixels, axis=2)
