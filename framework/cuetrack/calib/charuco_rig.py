"""Calibration of two or more cameras at once from synchronised views of one ChArUco board.

Every camera's pose and the board's pose at every moment seen by two or more cameras are fitted
together (a bundle adjustment over the board's corners, Levenberg-Marquardt on the reprojection
error; intrinsics held fixed). Fitting the cameras pairwise instead leaves each pair's board
poses free: a camera that sees the board only at a distance, in a few similar views, then gets a
poorly conditioned pose from every pair, and the pairs disagree with each other (on caliscope's
``charuco_calibration``, 1.3 degrees around its camera 1). Jointly, the well-placed cameras fix
each board pose and the weak camera is only resected against them.

Mirrored boards: where a camera finds the board's markers only in its images flipped left-right,
either it sees the board from behind (a transparent or double-sided board; caliscope's
``4_cam_recording`` camera 1) or its images are mirrored (a webcam's mirror mode). The two are
told apart by which one fits the other cameras (:attr:`RigCalibration.mirrored`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from cuetrack.calib.charuco import CharucoBoardSpec, CharucoCornerDetector, CharucoCorners
from cuetrack.calib.charuco_stereo import MIN_CORNERS, OUTLIER_FACTOR, OUTLIER_FLOOR_PX, _usable
from cuetrack.calib.stereo_inputs import ImageInput, describe, frame_sets
from cuetrack.calib.zhang import MIN_PAIRS, _check_finite
from cuetrack.errors import ConfigError, DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig

#: How a camera saw the board (:attr:`RigCalibration.mirrored`).
AS_IS, FROM_BEHIND, MIRRORED_IMAGES = "as is", "from behind", "mirrored images"
_MAX_ITERATIONS = 50


@dataclass(frozen=True, eq=False)
class _Observation:
    """The board's corners seen by ``camera`` at moment ``frame``: ids (K,), pixels (K, 2)."""

    camera: int
    frame: int
    label: str
    ids: np.ndarray
    pixels: np.ndarray


@dataclass(frozen=True)
class RigCalibration:
    """The result of :func:`calibrate_rig_charuco`.

    Attributes
    ----------
    rig : Rig
        Every camera, referenced to camera 0 (metres).
    rms : float
        RMS reprojection error of the joint fit over every corner used, pixels.
    camera_rms : tuple of float
        The same per camera.
    views : tuple of int
        Per camera, the moments of the joint fit in which it saw the board.
    moments : int
        Moments in the joint fit (the board seen by at least two cameras).
    estimated : tuple of (Camera or None)
        Per camera, its intrinsics estimated from its own views (None: fewer than 3 views).
    estimated_rms : tuple of float
        Their calibration's RMS error, pixels (NaN where not estimated).
    intrinsics_given : bool
        The rig's intrinsics were given and held fixed; else they are ``estimated``.
    outliers : tuple of str
        Views left out of the second fit (error far above the others'), e.g. ``camera 1 frame 96``.
    mirrored : tuple of str
        Per camera: :data:`AS_IS`, or for a board found only in the flipped images
        :data:`FROM_BEHIND` (the un-mirrored corners are used, the camera is as recorded) or
        :data:`MIRRORED_IMAGES` (the camera is that of its images flipped left-right: flip them,
        ``cv2.flip(image, 1)``, before using this calibration).
    mirror_rms : tuple of (tuple of float, float) or None
        Per camera: the joint RMS seen from behind and with mirrored images (None: not mirrored).
    square : float
        Board square, metres.
    """

    rig: Rig
    rms: float
    camera_rms: tuple[float, ...]
    views: tuple[int, ...]
    moments: int
    estimated: tuple[Camera | None, ...]
    estimated_rms: tuple[float, ...]
    intrinsics_given: bool
    outliers: tuple[str, ...]
    mirrored: tuple[str, ...]
    mirror_rms: tuple[tuple[float, float] | None, ...]
    square: float


def mirror_camera(camera: Camera) -> Camera:
    """The camera of ``camera``'s images flipped left-right (``cv2.flip(image, 1)``).

    Pixel ``u`` becomes ``W - 1 - u`` and camera coordinates ``x`` become ``-x``: ``cx`` becomes
    ``W - 1 - cx``, the skew and the terms odd in ``x`` change sign (``p2``; thin prism ``s1``,
    ``s2``); radial terms stay.
    """
    K, D = camera.K.copy(), camera.D.copy()
    K[0, 2] = camera.width - 1 - camera.K[0, 2]
    K[0, 1] = -camera.K[0, 1]
    if D.size >= 4:
        D[3] = -camera.D[3]
    if D.size >= 12:
        D[8], D[9] = -camera.D[8], -camera.D[9]
    return Camera(K, D, camera.width, camera.height)


def _unmirror(found: CharucoCorners, width: int) -> CharucoCorners:
    pixels = found.pixels.copy()
    pixels[:, 0] = width - 1 - pixels[:, 0]
    return CharucoCorners(found.ids, pixels)


def _estimate_intrinsics(
    observations: list[_Observation], board: np.ndarray, size: tuple[int, int]
) -> tuple[Camera | None, float]:
    if len(observations) < MIN_PAIRS:
        return None, float("nan")
    rms, K, D, _, _ = cv2.calibrateCamera(
        [board[o.ids].astype(np.float32) for o in observations],
        [o.pixels.astype(np.float32) for o in observations],
        size, None, None,
    )  # fmt: skip
    _check_finite("camera calibration", rms, K, D)
    return Camera(K, D, size[0], size[1]), float(rms)


def _pnp(o: _Observation, camera: Camera, board: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Board -> camera pose ``(R (3, 3), t (3,))`` of one view."""
    ok, r, t = cv2.solvePnP(board[o.ids], o.pixels, camera.K, camera.D)
    if not ok:
        raise DataError(f"camera {o.camera} {o.label}: the board's pose cannot be found")
    return cv2.Rodrigues(r)[0], t.ravel()


def _initial_poses(
    observations: list[_Observation], cameras: Sequence[Camera], board: np.ndarray
) -> tuple[list[tuple[np.ndarray, np.ndarray]], dict[int, tuple[np.ndarray, np.ndarray]]]:
    """Camera poses (camera 0 -> c) and board poses (board -> camera 0) from per-view PnP."""
    pnp = {(o.camera, o.frame): _pnp(o, cameras[o.camera], board) for o in observations}
    frames = sorted({o.frame for o in observations})
    poses: dict[int, tuple[np.ndarray, np.ndarray]] = {0: (np.eye(3), np.zeros(3))}
    while len(poses) < len(cameras):
        best: tuple[int, int, list[Any]] | None = None
        for a in poses:
            for b in range(len(cameras)):
                if b in poses:
                    continue
                pairs = [(pnp[a, f], pnp[b, f]) for f in frames if (a, f) in pnp and (b, f) in pnp]
                if pairs and (best is None or len(pairs) > len(best[2])):
                    best = (a, b, pairs)
        if best is None:
            missing = sorted(set(range(len(cameras))) - set(poses))
            raise DataError(
                f"camera {missing[0]} never sees the board at a moment another camera sees it; "
                "its pose cannot be related to the others"
            )
        a, b, pairs = best
        # a -> b per view, then the median rotation vector and translation (robust to a bad view)
        rotations = [cv2.Rodrigues(Rb @ Ra.T)[0].ravel() for (Ra, _), (Rb, _) in pairs]
        shifts = [tb - Rb @ Ra.T @ ta for (Ra, ta), (Rb, tb) in pairs]
        R_ab = cv2.Rodrigues(np.median(rotations, axis=0))[0]
        t_ab = np.median(shifts, axis=0)
        R_a, t_a = poses[a]
        poses[b] = (R_ab @ R_a, R_ab @ t_a + t_ab)
    boards = {}
    for f in frames:
        seen = [o for o in observations if o.frame == f]
        best_view = max(seen, key=lambda o: o.ids.size)  # the most corners: the best pose
        R_c, t_c = poses[best_view.camera]
        R_b, t_b = pnp[best_view.camera, f]
        boards[f] = (R_c.T @ R_b, R_c.T @ (t_b - t_c))
    return [poses[c] for c in range(len(cameras))], boards


class _Problem:
    """The joint fit's parameters: camera poses 1.. (6 each), then board poses (6 each)."""

    def __init__(
        self, observations: list[_Observation], cameras: Sequence[Camera], board: np.ndarray
    ) -> None:
        self.observations = observations
        self.cameras = cameras
        self.board = board
        self.frames = sorted({o.frame for o in observations})
        self.column = {f: 6 * (len(cameras) - 1) + 6 * i for i, f in enumerate(self.frames)}
        self.size = 6 * (len(cameras) - 1) + 6 * len(self.frames)

    def pack(
        self,
        poses: Sequence[tuple[np.ndarray, np.ndarray]],
        boards: dict[int, tuple[np.ndarray, np.ndarray]],
    ) -> np.ndarray:
        x = np.zeros(self.size)
        for c in range(1, len(self.cameras)):
            x[6 * (c - 1) : 6 * c] = np.r_[cv2.Rodrigues(poses[c][0])[0].ravel(), poses[c][1]]
        for f in self.frames:
            k = self.column[f]
            x[k : k + 6] = np.r_[cv2.Rodrigues(boards[f][0])[0].ravel(), boards[f][1]]
        return x

    def camera_pose(self, x: np.ndarray, c: int) -> tuple[np.ndarray, np.ndarray]:
        if c == 0:
            return np.zeros(3), np.zeros(3)
        return x[6 * (c - 1) : 6 * c - 3], x[6 * c - 3 : 6 * c]

    def _project(self, x: np.ndarray, o: _Observation, jacobian: bool) -> tuple[np.ndarray, Any]:
        rc, tc = self.camera_pose(x, o.camera)
        k = self.column[o.frame]
        rb, tb = x[k : k + 3], x[k + 3 : k + 6]
        r, t, *d = cv2.composeRT(rb, tb, rc, tc)
        camera = self.cameras[o.camera]
        uv, J = cv2.projectPoints(self.board[o.ids], r, t, camera.K, camera.D)
        residual = uv.reshape(-1) - o.pixels.reshape(-1)
        if not jacobian:
            return residual, None
        dr_rb, dr_tb, dr_rc, dr_tc, dt_rb, dt_tb, dt_rc, dt_tc = d
        Jr, Jt = J[:, 0:3], J[:, 3:6]
        board_block = np.hstack([Jr @ dr_rb + Jt @ dt_rb, Jr @ dr_tb + Jt @ dt_tb])
        camera_block = np.hstack([Jr @ dr_rc + Jt @ dt_rc, Jr @ dr_tc + Jt @ dt_tc])
        return residual, (board_block, camera_block)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate([self._project(x, o, False)[0] for o in self.observations])

    def jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows = sum(2 * o.ids.size for o in self.observations)
        J, r = np.zeros((rows, self.size)), np.zeros(rows)
        row = 0
        for o in self.observations:
            residual, (board_block, camera_block) = self._project(x, o, True)
            n = residual.size
            r[row : row + n] = residual
            k = self.column[o.frame]
            J[row : row + n, k : k + 6] = board_block
            if o.camera > 0:
                J[row : row + n, 6 * (o.camera - 1) : 6 * o.camera] = camera_block
            row += n
        return J, r

    def solve(self, x: np.ndarray) -> np.ndarray:
        """Levenberg-Marquardt from ``x``; the parameters at the least squared error."""
        damping = 1e-3
        J, r = self.jacobian(x)
        cost = float(r @ r)
        for _ in range(_MAX_ITERATIONS):
            g, H = J.T @ r, J.T @ J
            scale = np.diag(H) + 1e-12
            while True:
                step = np.linalg.solve(H + damping * np.diag(scale), -g)
                candidate = x + step
                new_cost = float(np.sum(self.residuals(candidate) ** 2))
                if new_cost < cost:
                    break
                damping *= 10
                if damping > 1e10:
                    return x
            improvement = (cost - new_cost) / max(cost, 1e-300)
            x, cost, damping = candidate, new_cost, max(damping / 10, 1e-9)
            J, r = self.jacobian(x)
            if improvement < 1e-10 or np.abs(step).max() < 1e-10:
                break
        return x

    def view_rms(self, x: np.ndarray) -> np.ndarray:
        """``(V,)`` RMS reprojection error of every observation, pixels."""
        return np.array(
            [
                float(np.sqrt(np.mean(self._project(x, o, False)[0].reshape(-1, 2) ** 2) * 2))
                for o in self.observations
            ]
        )


def _fit(
    observations: list[_Observation], cameras: Sequence[Camera], board: np.ndarray
) -> tuple[Rig, list[_Observation], tuple[str, ...], np.ndarray]:
    """The joint fit, once more without outlier views: ``(rig, views used, outliers, errors)``."""
    poses, boards = _initial_poses(observations, cameras, board)
    problem = _Problem(observations, cameras, board)
    x = problem.solve(problem.pack(poses, boards))
    errors = problem.view_rms(x)
    outlier = errors > max(OUTLIER_FACTOR * float(np.median(errors)), OUTLIER_FLOOR_PX)
    outliers: tuple[str, ...] = ()
    if outlier.any():
        kept = _multi_view([o for o, out in zip(observations, outlier) if not out])
        if {o.camera for o in kept} == set(range(len(cameras))):
            outliers = tuple(
                f"camera {o.camera} {o.label}" for o, out in zip(observations, outlier) if out
            )
            observations = kept
            poses, boards = _initial_poses(observations, cameras, board)
            problem = _Problem(observations, cameras, board)
            x = problem.solve(problem.pack(poses, boards))
            errors = problem.view_rms(x)
    rotations = [np.eye(3)] + [
        cv2.Rodrigues(problem.camera_pose(x, c)[0])[0] for c in range(1, len(cameras))
    ]
    translations = [np.zeros(3)] + [problem.camera_pose(x, c)[1] for c in range(1, len(cameras))]
    _check_finite("joint calibration", *rotations, *translations)
    rig = Rig(tuple(cameras), np.stack(rotations), np.stack(translations))
    return rig, observations, outliers, errors


def _multi_view(observations: list[_Observation]) -> list[_Observation]:
    """The observations of moments that at least two cameras saw."""
    count: dict[int, int] = {}
    for o in observations:
        count[o.frame] = count.get(o.frame, 0) + 1
    return [o for o in observations if count[o.frame] >= 2]


def _rms(errors: np.ndarray, observations: list[_Observation]) -> float:
    weights = np.array([o.ids.size for o in observations], dtype=np.float64)
    return float(np.sqrt(np.sum(weights * errors**2) / weights.sum()))


def calibrate_rig_charuco(
    inputs: Sequence[ImageInput],
    spec: CharucoBoardSpec,
    *,
    every: int = 1,
    intrinsics: Sequence[Camera] | None = None,
    min_corners: int = MIN_CORNERS,
) -> RigCalibration:
    """Calibrate two or more cameras jointly from synchronised views of a ChArUco board.

    Parameters
    ----------
    inputs : sequence of (str, path-like, or sequence of (H, W[, 3]) uint8 arrays)
        One per camera, in rig order (camera 0 is the reference): a video, a glob pattern of
        image files (sorted by name) or the images; frame ``i`` of every input is one moment.
    spec : CharucoBoardSpec
        The board (its square in metres sets the unit of the translations).
    every : int
        Use moments ``0, every, 2 * every, ...``.
    intrinsics : sequence of Camera, optional
        Per camera, intrinsics to hold fixed (the ones estimated from the views are returned for
        comparison). None: each camera's own estimate is used.
    min_corners : int
        Corners a view needs; at least 6.

    Returns
    -------
    RigCalibration

    Raises
    ------
    ConfigError
        Fewer than two inputs, ``min_corners`` below 6, or intrinsics for another number of
        cameras.
    DataError
        Unreadable inputs, a camera with fewer than 3 usable views or never seen together with
        another, given intrinsics of another image size, or a fit that did not converge.
    """
    if len(inputs) < 2:
        raise ConfigError(f"need at least two cameras to calibrate, got {len(inputs)}")
    if isinstance(min_corners, bool) or not isinstance(min_corners, int) or min_corners < 6:
        raise ConfigError(f"min_corners must be a whole number >= 6, got {min_corners!r}")
    if intrinsics is not None and len(intrinsics) != len(inputs):
        raise ConfigError(
            f"{len(intrinsics)} cameras' intrinsics given for {len(inputs)} cameras' views"
        )
    n = len(inputs)
    detector = CharucoCornerDetector(spec)
    board = spec.corner_positions()
    found: list[list[tuple[int, str, CharucoCorners]]] = [[] for _ in range(n)]
    flipped: list[list[tuple[int, str, CharucoCorners]]] = [[] for _ in range(n)]
    sizes: list[tuple[int, int] | None] = [None] * n
    moments = 0
    for frame, (label, images) in enumerate(frame_sets(inputs, every)):
        moments += 1
        for c, image in enumerate(images):
            sizes[c] = (image.shape[1], image.shape[0])
            corners = detector.detect(image)
            if _usable(corners.ids, board, min_corners):
                found[c].append((frame, label, corners))
            elif not found[c]:  # only while nothing is found as it is: is it seen mirrored?
                mirrored = detector.detect_mirrored(image)
                if _usable(mirrored.ids, board, min_corners):
                    flipped[c].append((frame, label, mirrored))
    if moments == 0:
        raise DataError(f"no frames to calibrate from under {describe(inputs[0])}")
    mirror_found = [not found[c] and len(flipped[c]) >= MIN_PAIRS for c in range(n)]
    for c in range(n):
        if not found[c] and not mirror_found[c]:
            raise DataError(
                f"ChArUco board {spec.columns}x{spec.rows} ({spec.dictionary}) found with "
                f"{min_corners}+ corners in {len(found[c])} of {moments} views of camera {c} "
                f"({describe(inputs[c])}); need at least {MIN_PAIRS}"
            )
    size_of = [s for s in sizes if s is not None]
    assert len(size_of) == n
    if intrinsics is not None:
        for c, camera in enumerate(intrinsics):
            if (camera.width, camera.height) != size_of[c]:
                raise DataError(
                    f"the given intrinsics of camera {c} are for {camera.width}x{camera.height} "
                    f"images but its views are {size_of[c][0]}x{size_of[c][1]}"
                )

    def observations_for(modes: Sequence[str]) -> list[_Observation]:
        out = []
        for c in range(n):
            if modes[c] == AS_IS:
                views = found[c]
            elif modes[c] == FROM_BEHIND:
                views = [(f, lab, _unmirror(cs, size_of[c][0])) for f, lab, cs in flipped[c]]
            else:
                views = flipped[c]
            out += [_Observation(c, f, lab, cs.ids, cs.pixels) for f, lab, cs in views]
        return _multi_view(out)

    def cameras_for(modes: Sequence[str]) -> tuple[list[Camera], list[Camera | None], list[float]]:
        obs = observations_for(modes)
        estimated, rms = [], []
        for c in range(n):
            own = [o for o in obs if o.camera == c]
            camera, error = _estimate_intrinsics(own, board, size_of[c])
            estimated.append(camera)
            rms.append(error)
        if intrinsics is not None:
            given = [
                mirror_camera(cam) if modes[c] == MIRRORED_IMAGES else cam
                for c, cam in enumerate(intrinsics)
            ]
            return given, estimated, rms
        for c, camera in enumerate(estimated):
            if camera is None:
                raise DataError(
                    f"ChArUco board found in only {sum(o.camera == c for o in obs)} views of "
                    f"camera {c} shared with another camera; need {MIN_PAIRS} to estimate its "
                    "intrinsics (or give them with intrinsics=PATH)"
                )
        return [c for c in estimated if c is not None], estimated, rms

    def attempt(modes: Sequence[str]) -> tuple[float, Any]:
        cameras, estimated, est_rms = cameras_for(modes)
        observations = observations_for(modes)
        cams_seen = {o.camera for o in observations}
        if cams_seen != set(range(n)):
            missing = sorted(set(range(n)) - cams_seen)[0]
            raise DataError(
                f"camera {missing} ({describe(inputs[missing])}) never sees the board at a moment "
                "another camera sees it"
            )
        rig, used, outliers, errors = _fit(observations, cameras, board)
        return _rms(errors, used), (rig, used, outliers, errors, estimated, est_rms)

    modes = [FROM_BEHIND if mirror_found[c] else AS_IS for c in range(n)]
    mirror_rms: list[tuple[float, float] | None] = [None] * n
    best_rms, best = attempt(modes)
    for c in range(n):
        if not mirror_found[c]:
            continue
        other = list(modes)
        other[c] = MIRRORED_IMAGES
        other_rms, other_result = attempt(other)
        mirror_rms[c] = (best_rms, other_rms)
        if other_rms < best_rms:
            modes, best_rms, best = other, other_rms, other_result
    rig, used, outliers, errors, estimated, est_rms = best
    camera_rms = tuple(
        _rms(errors[[o.camera == c for o in used]], [o for o in used if o.camera == c])
        for c in range(n)
    )
    return RigCalibration(
        rig=rig,
        rms=best_rms,
        camera_rms=camera_rms,
        views=tuple(sum(o.camera == c for o in used) for c in range(n)),
        moments=len({o.frame for o in used}),
        estimated=tuple(estimated),
        estimated_rms=tuple(est_rms),
        intrinsics_given=intrinsics is not None,
        outliers=outliers,
        mirrored=tuple(modes),
        mirror_rms=tuple(mirror_rms),
        square=spec.square,
    )
