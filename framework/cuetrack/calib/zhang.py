"""Stereo calibration from chessboard image pairs with Zhang's method (OpenCV).

Each camera is calibrated on its own (``cv2.calibrateCamera``: Zhang's closed form followed by
Levenberg-Marquardt), then the left-to-right pose is estimated with the intrinsics held fixed
(``cv2.stereoCalibrate`` with ``CALIB_FIX_INTRINSIC``), which is better conditioned than
estimating everything jointly from a few views. The board's square size is given in metres, so
the translation ``T`` comes out in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cuetrack.calib.config import check_square_size
from cuetrack.calib.stereo_inputs import ImageInput, describe, stereo_pairs, to_grey
from cuetrack.errors import ConfigError, DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig

MIN_PAIRS = 3
# Sub-pixel refinement as in OpenCV's stereo_calib sample: 11x11 window, 30 iterations or 0.01 px.
SUBPIX_WINDOW = (11, 11)
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)
STEREO_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-6)


@dataclass(frozen=True, eq=False)
class StereoCalibration:
    """The result of :func:`calibrate_stereo`.

    Attributes
    ----------
    rig : Rig
        Two cameras; ``rig.R[1]``, ``rig.T[1]`` map left- to right-camera coordinates (metres).
    rms_left, rms_right : float
        RMS reprojection error of each camera's own calibration, pixels.
    rms_stereo : float
        RMS reprojection error of the stereo fit over both views, pixels.
    per_view_errors : (P, 2) float64
        Per used pair, the left and right RMS reprojection error of the stereo fit, pixels.
    used_pairs, rejected_pairs : tuple of str
        Labels of the pairs with the board found in both views, and of those without.
    square : float
        Board square size, metres.
    estimated : tuple of two Camera, or None
        When the rig's intrinsics were given (held fixed), the intrinsics estimated from the
        same views, for comparison (``rms_left``, ``rms_right`` are theirs); None otherwise.
    outlier_pairs : tuple of str
        Pairs with the board in both views that were left out of the stereo fit because their
        reprojection error was far above the others' (a blurred or mis-detected board).
    """

    rig: Rig
    rms_left: float
    rms_right: float
    rms_stereo: float
    per_view_errors: np.ndarray
    used_pairs: tuple[str, ...]
    rejected_pairs: tuple[str, ...]
    square: float
    estimated: tuple[Camera, Camera] | None = None
    outlier_pairs: tuple[str, ...] = ()

    @property
    def baseline(self) -> float:
        """``|T|``, the distance between the camera centres, metres."""
        return float(np.linalg.norm(self.rig.T[1]))

    @property
    def baseline_direction(self) -> np.ndarray:
        """``(3,) float64`` unit vector ``T / |T|`` in right-camera coordinates."""
        return self.rig.T[1] / self.baseline


def board_points(columns: int, rows: int, square: float) -> np.ndarray:
    """``(columns * rows, 3) float32`` inner-corner positions on the board plane (z = 0), metres.

    Ordered row by row, ``columns`` corners per row, as ``cv2.findChessboardCorners`` returns
    them.
    """
    grid = np.mgrid[0:columns, 0:rows].T.reshape(-1, 2)
    points = np.zeros((columns * rows, 3), np.float32)
    points[:, :2] = grid * square
    return points


def find_corners(gray: np.ndarray, columns: int, rows: int) -> np.ndarray | None:
    """Inner chessboard corners refined to sub-pixel accuracy.

    Parameters
    ----------
    gray : (H, W) uint8
        Grey image (BGR is converted).
    columns, rows : int
        Inner corners per row and per column (9 and 6 for OpenCV's sample board).

    Returns
    -------
    (columns * rows, 1, 2) float32 or None
        Corners in ``cv2.findChessboardCorners`` order, or None when the whole board is not found.
    """
    gray = to_grey(gray)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, (columns, rows), flags=flags)
    if not found:
        return None
    return cv2.cornerSubPix(gray, corners, SUBPIX_WINDOW, (-1, -1), SUBPIX_CRITERIA)


#: Largest plausible chessboard square (metres): a bigger value is millimetres given as metres.
MAX_SQUARE = 0.5


def check_board(columns: object, rows: object, square: object) -> None:
    """Raise :class:`ConfigError` naming ``board.columns/rows/square`` when one is unusable."""
    for key, value in (("board.columns", columns), ("board.rows", rows)):
        # findChessboardCorners needs more than 2 inner corners each way.
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 3:
            raise ConfigError(f"{key} must be a whole number of inner corners >= 3, got {value!r}")
    check_square_size(square, "board.square")


def _check_finite(name: str, *arrays: object) -> None:
    if not all(np.all(np.isfinite(np.asarray(a, dtype=np.float64))) for a in arrays):
        raise DataError(f"{name} did not converge (non-finite result); check the board size")


def calibrate_stereo(
    left_images: ImageInput,
    right_images: ImageInput,
    columns: int,
    rows: int,
    square: float,
    *,
    every: int = 1,
    intrinsics: tuple[Camera, Camera] | None = None,
) -> StereoCalibration:
    """Calibrate a stereo pair from views of a chessboard.

    Parameters
    ----------
    left_images, right_images : str, path-like, or sequence of (H, W[, 3]) uint8 arrays
        Glob patterns of image files (paired by position in sorted order), video files (paired
        frame by frame), or the images themselves.
    columns, rows : int
        Inner corners per board row and column.
    square : float
        Side of one board square, metres (so ``T`` is in metres).
    every : int
        Use pairs ``0, every, 2 * every, ...`` (sampling a video).
    intrinsics : (Camera, Camera), optional
        Left and right intrinsics to hold fixed; the ones estimated from the views are returned
        in ``estimated`` for comparison. None: the estimated ones are used.

    Returns
    -------
    StereoCalibration

    Raises
    ------
    ConfigError
        A board size or ``every`` that cannot be used.
    DataError
        Unreadable inputs, different left/right counts or image sizes, fewer than 3 pairs with
        the board found in both views, or a fit that did not converge.
    """
    check_board(columns, rows, square)
    source = describe(left_images)
    used: list[str] = []
    rejected: list[str] = []
    left_corners: list[np.ndarray] = []
    right_corners: list[np.ndarray] = []
    found_left = found_right = 0
    size: tuple[int, int] | None = None
    for pair in stereo_pairs(left_images, right_images, every):
        size = (pair.left.shape[1], pair.left.shape[0])
        a = find_corners(pair.left, columns, rows)
        b = find_corners(pair.right, columns, rows)
        found_left += a is not None
        found_right += b is not None
        if a is None or b is None:
            rejected.append(pair.label)
            continue
        used.append(pair.label)
        left_corners.append(a)
        right_corners.append(b)

    n_pairs = len(used) + len(rejected)
    board = f"chessboard {columns}x{rows}"
    if n_pairs == 0:
        raise DataError(f"no image pairs to calibrate from under {source}")
    if not used:
        detail = ""
        if found_left or found_right:
            detail = f" (found in {found_left} left and {found_right} right views, never both)"
        raise DataError(f"no {board} found in any of {n_pairs} pairs under {source}{detail}")
    if len(used) < MIN_PAIRS:
        raise DataError(
            f"{board} found in both views of only {len(used)} of {n_pairs} pairs under "
            f"{source}; need at least {MIN_PAIRS}"
        )
    assert size is not None

    objects = [board_points(columns, rows, square)] * len(used)
    rms_left, K1, D1, _, _ = cv2.calibrateCamera(objects, left_corners, size, None, None)
    _check_finite("left camera calibration", rms_left, K1, D1)
    rms_right, K2, D2, _, _ = cv2.calibrateCamera(objects, right_corners, size, None, None)
    _check_finite("right camera calibration", rms_right, K2, D2)
    width, height = size
    estimated = (Camera(K1, D1, width, height), Camera(K2, D2, width, height))
    if intrinsics is not None:
        for side, camera in zip(("left", "right"), intrinsics):
            if (camera.width, camera.height) != size:
                raise DataError(
                    f"the given {side} intrinsics are for {camera.width}x{camera.height} images "
                    f"but the {side} views are {width}x{height}"
                )
        K1, D1, K2, D2 = intrinsics[0].K, intrinsics[0].D, intrinsics[1].K, intrinsics[1].D
    result = cv2.stereoCalibrateExtended(  # type: ignore[call-overload]
        objects, left_corners, right_corners, K1, D1, K2, D2, size, None, None,
        flags=cv2.CALIB_FIX_INTRINSIC, criteria=STEREO_CRITERIA,
    )  # fmt: skip
    rms_stereo, R, T, per_view = result[0], result[5], result[6], result[-1]
    _check_finite("stereo calibration", rms_stereo, R, T, per_view)
    if np.linalg.norm(T) <= 0:
        raise DataError("stereo calibration gave a zero baseline; are left and right the same?")

    rig = Rig.stereo(Camera(K1, D1, width, height), Camera(K2, D2, width, height), R, T)
    return StereoCalibration(
        rig=rig,
        rms_left=float(rms_left),
        rms_right=float(rms_right),
        rms_stereo=float(rms_stereo),
        per_view_errors=np.asarray(per_view, dtype=np.float64).reshape(-1, 2),
        used_pairs=tuple(used),
        rejected_pairs=tuple(rejected),
        square=float(square),
        estimated=estimated if intrinsics is not None else None,
    )
