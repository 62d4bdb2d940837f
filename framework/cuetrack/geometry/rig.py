"""A rig of two or more calibrated cameras; camera 0 is the reference (world) frame."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cuetrack.geometry.camera import Camera
from cuetrack.vision import kernels


@dataclass(frozen=True, eq=False)
class Rig:
    """Cameras and their extrinsics relative to camera 0.

    A point ``p`` in reference (camera-0) coordinates is ``R[c] @ p + T[c]`` in camera ``c``
    (the convention of ``cv2.stereoCalibrate``); ``R[0] = I`` and ``T[0] = 0``.

    Attributes
    ----------
    cameras : tuple of Camera
    R : (C, 3, 3) float64
    T : (C, 3) float64, metres
    """

    cameras: tuple[Camera, ...]
    R: np.ndarray
    T: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "cameras", tuple(self.cameras))
        R = np.asarray(self.R, dtype=np.float64).reshape(-1, 3, 3)
        T = np.asarray(self.T, dtype=np.float64).reshape(-1, 3)
        if not (len(self.cameras) == R.shape[0] == T.shape[0]):
            raise ValueError("Rig needs one R and one T per camera")
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "T", T)

    @classmethod
    def stereo(cls, left: Camera, right: Camera, R: np.ndarray, T: np.ndarray) -> Rig:
        """Two cameras; ``R``, ``T`` map left- to right-camera coordinates."""
        return cls(
            (left, right),
            np.stack([np.eye(3), np.asarray(R, dtype=np.float64).reshape(3, 3)]),
            np.stack([np.zeros(3), np.asarray(T, dtype=np.float64).ravel()]),
        )

    @classmethod
    def from_world(
        cls,
        cameras: Sequence[Camera],
        rotations: np.ndarray,
        translations: np.ndarray,
        reference: int = 0,
    ) -> Rig:
        """Cameras with world-to-camera extrinsics ``x_c = rotations[c] @ X + translations[c]``.

        The world frame is replaced by camera ``reference``'s frame, which becomes camera 0 (the
        others keep their order): ``R_c = R_c' R_ref'^T``, ``T_c = t_c' - R_c t_ref'``.

        Parameters
        ----------
        cameras : sequence of C Camera
        rotations : (C, 3, 3) float64
        translations : (C, 3) float64, metres
        reference : int
        """
        cams = tuple(cameras)
        Rw = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
        tw = np.asarray(translations, dtype=np.float64).reshape(-1, 3)
        order = [reference] + [c for c in range(len(cams)) if c != reference]
        world = cls(cams, Rw, tw)
        return world.subset(order)

    @property
    def n_cameras(self) -> int:
        return len(self.cameras)

    def subset(self, indices: Sequence[int]) -> Rig:
        """The rig of the cameras ``indices``, re-referenced to the first of them."""
        idx = list(indices)
        R0, T0 = self.R[idx[0]], self.T[idx[0]]
        # p_c = R_c p + T_c and p = R0^T (p_0 - T0)  =>  p_c = R_c R0^T p_0 + T_c - R_c R0^T T0
        Rs = np.stack([self.R[i] @ R0.T for i in idx])
        Ts = np.stack([self.T[i] - self.R[i] @ R0.T @ T0 for i in idx])
        # The new reference is exactly the identity (R0 R0^T is only nearly so in floating point).
        Rs[0], Ts[0] = np.eye(3), 0.0
        return Rig(tuple(self.cameras[i] for i in idx), Rs, Ts)

    def to_camera(self, points: np.ndarray, cam: int) -> np.ndarray:
        """Reference-frame points ``(N, 3)`` in camera ``cam`` coordinates ``(N, 3)``."""
        return np.asarray(points, dtype=np.float64) @ self.R[cam].T + self.T[cam]

    def camera_centre(self, cam: int) -> np.ndarray:
        """``(3,)`` centre of camera ``cam`` in reference coordinates: ``-R^T T``."""
        return -self.R[cam].T @ self.T[cam]

    def optical_axis(self, cam: int) -> np.ndarray:
        """``(3,)`` unit viewing direction of camera ``cam`` in reference coordinates: ``R^T e_z``."""
        return self.R[cam][2].copy()

    def image_down(self, cam: int) -> np.ndarray:
        """``(3,)`` unit direction of camera ``cam``'s image y axis (down in its images), in
        reference coordinates: ``R^T e_y``."""
        return self.R[cam][1].copy()

    def project(
        self, points: np.ndarray, radii: np.ndarray | None = None, margin: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project reference-frame points (and sphere radii) into every camera.

        Parameters
        ----------
        points : (N, 3) float64
            Reference-frame points, metres.
        radii : (N,) float64, optional
            Sphere radii in metres; image radius is ``f * r / z`` (Eq. 10's scale).
        margin : float
            Pixels outside the image that still count as visible.

        Returns
        -------
        centres : (C, N, 2) float64
        image_radii : (C, N) float64 (NaN behind a camera; zeros if ``radii`` is None)
        visible : (C, N) bool
            In front of the camera and inside its image.
        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = points.shape[0]
        C = self.n_cameras
        centres = np.empty((C, n, 2))
        image_radii = np.zeros((C, n))
        visible = np.empty((C, n), dtype=bool)
        for c, cam in enumerate(self.cameras):  # loop over cameras only, never particles
            pc = self.to_camera(points, c)
            uv, in_front = cam.project(pc)
            centres[c] = uv
            if radii is not None and kernels.sphere_views(
                uv,
                in_front,
                pc[:, 2],
                radii,
                cam.focal,
                cam.width,
                cam.height,
                margin,
                visible[c],
                image_radii[c],
            ):  # the compiled loop (numba): the same numbers in one pass
                continue
            visible[c] = in_front & cam.inside(uv, margin)
            if radii is not None:
                with np.errstate(divide="ignore", invalid="ignore"):
                    image_radii[c] = np.where(in_front, cam.focal * radii / pc[:, 2], np.nan)
        return centres, image_radii, visible
