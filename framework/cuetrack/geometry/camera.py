"""A pinhole camera with OpenCV lens distortion, and vectorised projection."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from cuetrack.vision import kernels

# Points closer than this to the camera plane count as behind it: their projection is unstable.
MIN_DEPTH = 1e-3

# Normalised radius (tan of the angle off the optical axis) searched for the end of the lens
# model's one-to-one range; 10 is 84 degrees, far beyond any webcam's field of view.
_RADIUS_SEARCH = 10.0
_RADIUS_SAMPLES = 200_001

# undistort_pixels: OpenCV's iteration stops below this reprojection error (pixels); results
# that still miss their pixel by more than _UNDISTORT_TOL after a Newton polish are NaN.
_UNDISTORT_EPS = 1e-12
_UNDISTORT_MAX_ITER = 100
_UNDISTORT_TOL = 1e-6
_NEWTON_STEPS = 8


@dataclass(frozen=True, eq=False)
class Camera:
    """Intrinsics of one camera.

    Attributes
    ----------
    K : (3, 3) float64
        Intrinsic matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``.
    D : (k,) float64
        Distortion coefficients in OpenCV's order (k in 0, 4, 5, 8, 12, 14):
        ``k1, k2, p1, p2[, k3[, k4, k5, k6[, s1, s2, s3, s4[, tx, ty]]]]``.
    width, height : int
        Image size in pixels.
    """

    K: np.ndarray
    D: np.ndarray
    width: int
    height: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", np.asarray(self.K, dtype=np.float64).reshape(3, 3))
        object.__setattr__(self, "D", np.asarray(self.D, dtype=np.float64).ravel())

    @property
    def focal(self) -> float:
        """Mean focal length ``(fx + fy) / 2`` in pixels (for image radii)."""
        return float(0.5 * (self.K[0, 0] + self.K[1, 1]))

    @cached_property
    def max_radius(self) -> float:
        """Largest normalised radius ``sqrt(x^2 + y^2)`` (``x = X/Z``) the lens model maps one-to-one.

        A polynomial distortion model bends back beyond some radius: a point far outside the
        field of view then "projects" into the image (OpenCV does not notice). Points beyond
        this radius have no projection. ``inf`` without distortion; at most 10 (84 degrees).
        Tangential and thin-prism terms are ignored here: they are small.
        """
        if not np.any(self.D):
            return float("inf")
        k = np.zeros(8)
        k[: min(8, self.D.size)] = self.D[:8]
        k1, k2, _, _, k3, k4, k5, k6 = k
        r = np.linspace(0.0, _RADIUS_SEARCH, _RADIUS_SAMPLES)
        r2 = r * r
        with np.errstate(divide="ignore", invalid="ignore"):
            num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
            r_distorted = r * num / den
        # One-to-one while the distorted radius keeps growing (and the rational model has no pole).
        bad = ~(np.diff(r_distorted) > 0) | ~(den[1:] > 0)
        if not np.any(bad):
            return _RADIUS_SEARCH
        return float(r[np.argmax(bad)])

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project points given in this camera's coordinates.

        Parameters
        ----------
        points_cam : (N, 3) float64
            Points in camera coordinates (x right, y down, z forward), metres.

        Returns
        -------
        uv : (N, 2) float64
            Pixel coordinates with distortion applied. NaN behind the camera, for non-finite
            points and beyond :attr:`max_radius` (where the lens model is not one-to-one).
        in_front : (N,) bool
            ``z > MIN_DEPTH`` (False for NaN).
        """
        points_cam = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        if not self._tilted:  # the compiled loop when numba is there: the same numbers
            compiled = kernels.project_points(
                points_cam, self.K, self._k14, MIN_DEPTH, self.max_radius
            )
            if compiled is not None:
                return compiled
        in_front = points_cam[:, 2] > MIN_DEPTH
        ok = in_front & np.isfinite(points_cam).all(axis=1)
        if np.isfinite(self.max_radius):
            with np.errstate(divide="ignore", invalid="ignore"):  # rows already not ok
                xy = points_cam[:, :2] / points_cam[:, 2:3]
                ok &= np.hypot(xy[:, 0], xy[:, 1]) <= self.max_radius
        if ok.all():  # the usual case: no copies, no scatter
            return self._project_in_front(points_cam), in_front
        uv = np.full((points_cam.shape[0], 2), np.nan)
        if np.any(ok):
            uv[ok] = self._project_in_front(points_cam[ok])
        return uv, in_front

    @cached_property
    def _tilted(self) -> bool:
        """A tilted-sensor model (OpenCV's own code projects it)."""
        return bool(self.D.size > 12 and np.any(self.D[12:14]))

    @cached_property
    def _k14(self) -> np.ndarray:
        """The distortion coefficients zero-padded to OpenCV's 14."""
        k = np.zeros(14)
        k[: min(self.D.size, 14)] = self.D[:14]
        return k

    def _project_in_front(self, pts: np.ndarray) -> np.ndarray:
        """Pixels ``(M, 2)`` of points ``(M, 3)`` in front of the camera, inside the lens model's range."""
        if self.D.size > 12 and np.any(self.D[12:14]):  # a tilted sensor: OpenCV's own code
            zero = np.zeros(3)
            projected, _ = cv2.projectPoints(np.ascontiguousarray(pts), zero, zero, self.K, self.D)
            return projected.reshape(-1, 2)
        return self._distort(pts)

    def _distort(self, pts: np.ndarray) -> np.ndarray:
        """``cv2.projectPoints`` with zero pose, in numpy: the same operations in the same order.

        Bit for bit the same pixels as OpenCV (tests compare) for every model without sensor tilt,
        at a tenth of the cost for a few thousand points (the particle filter projects every
        particle into every camera every frame). Like OpenCV it ignores the skew ``K[0, 1]``.
        ``pts`` (M, 3) in front of the camera; returns (M, 2).
        """
        k = np.zeros(14)
        k[: min(self.D.size, 14)] = self.D[:14]
        z = 1.0 / pts[:, 2]
        x = pts[:, 0] * z
        y = pts[:, 1] * z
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
        return np.stack(
            [xd * self.K[0, 0] + self.K[0, 2], yd * self.K[1, 1] + self.K[1, 2]], axis=1
        )

    def inside(self, uv: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """``(N,) bool``: pixel coordinates ``(N, 2)`` lie inside the image (NaN is outside).

        The image spans pixel centres ``0 .. width-1`` and ``0 .. height-1``; ``margin`` pixels
        beyond that still count as inside.
        """
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        u, v = uv[:, 0], uv[:, 1]
        with np.errstate(invalid="ignore"):
            return (
                (u >= -margin)
                & (u <= self.width - 1 + margin)
                & (v >= -margin)
                & (v <= self.height - 1 + margin)
            )

    def undistort_pixels(self, uv: np.ndarray) -> np.ndarray:
        """Pixels ``(N, 2)`` to normalised, undistorted image coordinates ``(N, 2)``.

        The result ``(x, y)`` is the direction ``(x, y, 1)`` in camera coordinates, exact to
        better than 1e-6 px when projected again. (``cv2.undistortPoints``'s default five
        iterations miss by a third of a pixel in the corners of a typical webcam.) NaN for
        non-finite pixels and for pixels with no solution inside :attr:`max_radius`.
        """
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        out = np.full(uv.shape, np.nan)
        finite = np.isfinite(uv).all(axis=1)
        if not np.any(finite):
            return out
        target = np.ascontiguousarray(uv[finite])
        criteria = (
            cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS,
            _UNDISTORT_MAX_ITER,
            _UNDISTORT_EPS,
        )
        xy = cv2.undistortPointsIter(  # type: ignore[call-overload]
            target.reshape(-1, 1, 2), self.K, self.D, None, None, criteria
        ).reshape(-1, 2)
        xy = self._polish(xy, target)
        out[finite] = xy
        return out

    def _polish(self, xy: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Newton steps on ``project((x, y, 1)) = target`` where OpenCV's iteration fell short.

        Returns ``(M, 2)``; rows that do not converge inside :attr:`max_radius` are NaN.
        """
        zero = np.zeros(3)
        xy = xy.copy()
        todo = np.ones(xy.shape[0], dtype=bool)
        for _ in range(_NEWTON_STEPS + 1):  # a fixed handful of batched steps, not per point
            pts = np.column_stack([xy[todo], np.ones(int(todo.sum()))])
            if not np.all(np.isfinite(pts)):
                pts = np.nan_to_num(pts, nan=0.0, posinf=0.0, neginf=0.0)
                xy[todo] = pts[:, :2]
            projected, jac = cv2.projectPoints(pts, zero, zero, self.K, self.D)
            residual = target[todo] - projected.reshape(-1, 2)
            converged = np.hypot(residual[:, 0], residual[:, 1]) <= _UNDISTORT_TOL
            idx = np.flatnonzero(todo)
            todo[idx[converged]] = False
            if not np.any(todo):
                break
            # d(uv)/d(point) equals d(uv)/d(tvec): columns 3, 4 are d/dx, d/dy at z = 1.
            J = jac[:, 3:5].reshape(-1, 2, 2)[~converged]
            r = residual[~converged]
            # Explicit 2x2 inverse: a singular Jacobian gives a non-finite step, not an exception.
            with np.errstate(all="ignore"):
                det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
                step = (
                    np.column_stack(
                        [
                            J[:, 1, 1] * r[:, 0] - J[:, 0, 1] * r[:, 1],
                            J[:, 0, 0] * r[:, 1] - J[:, 1, 0] * r[:, 0],
                        ]
                    )
                    / det[:, None]
                )
            xy[idx[~converged]] += step
        xy[todo] = np.nan
        if np.isfinite(self.max_radius):
            xy[np.hypot(xy[:, 0], xy[:, 1]) > self.max_radius] = np.nan
        return xy
