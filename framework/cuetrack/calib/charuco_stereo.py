"""Stereo calibration from views of a ChArUco board (OpenCV's ``cv2.aruco.CharucoDetector``).

A ChArUco corner has an id, so a view counts even when part of the board is hidden or outside
the image: the stereo fit uses the corners found in both images of a pair. Each camera's
intrinsics are estimated from its own views (``cv2.calibrateCamera`` on the identified corners),
or given and held fixed (a calibration the user trusts, e.g. caliscope's per-camera intrinsics);
then ``cv2.stereoCalibrate`` with ``CALIB_FIX_INTRINSIC`` estimates the left-to-right pose.

Pairs whose stereo reprojection error is far above the rest (a blurred board, a marker read
wrongly) are left out once and the pose is fitted again; they are named in the result.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cuetrack.calib.charuco import CharucoBoardSpec, CharucoCornerDetector, CharucoCorners
from cuetrack.calib.stereo_inputs import ImageInput, describe, stereo_pairs
from cuetrack.calib.zhang import MIN_PAIRS, STEREO_CRITERIA, StereoCalibration, _check_finite
from cuetrack.errors import ConfigError, DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig

#: OpenCV's pose estimation from a planar board needs 6 points (its DLT initialisation).
MIN_CORNERS = 6
#: A pair whose worst-view stereo error exceeds this multiple of the median pair's (and
#: OUTLIER_FLOOR_PX) is left out of the second fit.
OUTLIER_FACTOR = 3.0
OUTLIER_FLOOR_PX = 1.0


@dataclass(frozen=True)
class _View:
    """Corners of one image usable for a fit: board points (K, 3) and pixels (K, 2), float32."""

    label: str
    objects: np.ndarray
    pixels: np.ndarray


def _usable(ids: np.ndarray, board: np.ndarray, min_corners: int) -> bool:
    """At least ``min_corners`` corners, not all on one line of the board."""
    if ids.size < min_corners:
        return False
    xy = board[ids, :2] - board[ids, :2].mean(axis=0)
    return bool(np.linalg.matrix_rank(xy, tol=1e-9) == 2)


def _view(label: str, found: CharucoCorners, ids: np.ndarray, board: np.ndarray) -> _View:
    rows = np.searchsorted(found.ids, ids)
    return _View(label, board[ids].astype(np.float32), found.pixels[rows].astype(np.float32))


def _calibrate_camera(views: list[_View], size: tuple[int, int], side: str) -> tuple[float, Camera]:
    if len(views) < MIN_PAIRS:
        raise DataError(
            f"ChArUco board found in only {len(views)} {side} views; need {MIN_PAIRS} to "
            "estimate that camera's intrinsics (or give them with intrinsics=PATH)"
        )
    rms, K, D, _, _ = cv2.calibrateCamera(
        [v.objects for v in views], [v.pixels for v in views], size, None, None
    )  # fmt: skip
    _check_finite(f"{side} camera calibration", rms, K, D)
    return float(rms), Camera(K, D, size[0], size[1])


def _stereo_fit(
    views: list[tuple[_View, _View]], left: Camera, right: Camera, size: tuple[int, int]
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """``(rms, R (3, 3), T (3,), per-view errors (P, 2))`` with both cameras' intrinsics fixed."""
    result = cv2.stereoCalibrateExtended(  # type: ignore[call-overload]
        [a.objects for a, _ in views], [a.pixels for a, _ in views], [b.pixels for _, b in views],
        left.K, left.D, right.K, right.D, size, None, None,
        flags=cv2.CALIB_FIX_INTRINSIC, criteria=STEREO_CRITERIA,
    )  # fmt: skip
    rms, R, T, per_view = result[0], result[5], result[6], result[-1]
    _check_finite("stereo calibration", rms, R, T, per_view)
    return float(rms), R, np.asarray(T, np.float64).ravel(), np.asarray(per_view).reshape(-1, 2)


def _check_given(camera: Camera, size: tuple[int, int], side: str) -> None:
    if (camera.width, camera.height) != size:
        raise DataError(
            f"the given {side} intrinsics are for {camera.width}x{camera.height} images but the "
            f"{side} views are {size[0]}x{size[1]}"
        )


def calibrate_stereo_charuco(
    left_images: ImageInput,
    right_images: ImageInput,
    spec: CharucoBoardSpec,
    *,
    every: int = 1,
    intrinsics: tuple[Camera, Camera] | None = None,
    min_corners: int = MIN_CORNERS,
) -> StereoCalibration:
    """Calibrate a stereo pair from views of a ChArUco board.

    Parameters
    ----------
    left_images, right_images : str, path-like, or sequence of (H, W[, 3]) uint8 arrays
        Glob patterns of image files (paired by position in sorted order), video files (paired
        frame by frame), or the images themselves.
    spec : CharucoBoardSpec
        The board (its square size in metres sets the unit of ``T``).
    every : int
        Use pairs ``0, every, 2 * every, ...`` (sampling a video).
    intrinsics : (Camera, Camera), optional
        Left and right intrinsics to hold fixed; the ones estimated from the views are returned
        in ``estimated`` for comparison. None: the estimated ones are used.
    min_corners : int
        Corners a view needs (in both images, for the stereo fit); at least 6.

    Returns
    -------
    StereoCalibration
        ``used_pairs``: pairs in the stereo fit; ``rejected_pairs``: pairs without
        ``min_corners`` common corners; ``outlier_pairs``: pairs left out of the second fit.

    Raises
    ------
    ConfigError
        ``min_corners`` below 6.
    DataError
        Unreadable inputs, fewer than 3 usable views, given intrinsics of another image size, or
        a fit that did not converge.
    """
    if isinstance(min_corners, bool) or not isinstance(min_corners, int) or min_corners < 6:
        raise ConfigError(f"min_corners must be a whole number >= 6, got {min_corners!r}")
    detector = CharucoCornerDetector(spec)
    board = spec.corner_positions()
    source = describe(left_images)
    singles: tuple[list[_View], list[_View]] = ([], [])
    pairs: list[tuple[_View, _View]] = []
    rejected: list[str] = []
    mirrored = [0, 0]  # views with the board found only in the flipped image, up to MIN_PAIRS
    size: tuple[int, int] | None = None
    for pair in stereo_pairs(left_images, right_images, every):
        size = (pair.left.shape[1], pair.left.shape[0])
        found = (detector.detect(pair.left), detector.detect(pair.right))
        for side, corners in enumerate(found):
            if _usable(corners.ids, board, min_corners):
                singles[side].append(_view(pair.label, corners, corners.ids, board))
            elif not singles[side] and mirrored[side] < MIN_PAIRS:  # seen mirrored? (cheap)
                image = pair.left if side == 0 else pair.right
                flipped = detector.detect_mirrored(image)
                mirrored[side] += _usable(flipped.ids, board, min_corners)
        common = np.intersect1d(found[0].ids, found[1].ids)
        if not _usable(common, board, min_corners):
            rejected.append(pair.label)
            continue
        pairs.append(
            (_view(pair.label, found[0], common, board), _view(pair.label, found[1], common, board))
        )

    n_pairs = len(pairs) + len(rejected)
    what = f"ChArUco board {spec.columns}x{spec.rows} ({spec.dictionary})"
    if n_pairs == 0:
        raise DataError(f"no image pairs to calibrate from under {source}")
    for side, name in ((0, "left"), (1, "right")):
        if not singles[side] and mirrored[side] >= MIN_PAIRS:
            raise DataError(
                f"the {what} is found only in the {name} images flipped left-right "
                f"({mirrored[side]} of {n_pairs}): that camera sees the board from behind or its "
                "images are mirrored; calibrate with inputs=[LEFT,RIGHT], which tells the two apart"
            )
    if len(pairs) < MIN_PAIRS:
        raise DataError(
            f"{what} found with {min_corners}+ common corners in only {len(pairs)} of {n_pairs} "
            f"pairs under {source} ({len(singles[0])} left and {len(singles[1])} right views "
            f"on their own); need at least {MIN_PAIRS}"
        )
    assert size is not None

    estimated: list[Camera] = []
    rms_single: list[float] = []
    for name, views in zip(("left", "right"), singles):
        rms, camera = _calibrate_camera(views, size, name)
        rms_single.append(rms)
        estimated.append(camera)
    if intrinsics is not None:
        _check_given(intrinsics[0], size, "left")
        _check_given(intrinsics[1], size, "right")
        left, right = intrinsics
    else:
        left, right = estimated

    rms, R, T, per_view = _stereo_fit(pairs, left, right, size)
    worst = per_view.max(axis=1)
    outlier = worst > max(OUTLIER_FACTOR * float(np.median(worst)), OUTLIER_FLOOR_PX)
    outliers: tuple[str, ...] = ()
    if outlier.any() and (~outlier).sum() >= MIN_PAIRS:
        outliers = tuple(a.label for (a, _), out in zip(pairs, outlier) if out)
        pairs = [p for p, out in zip(pairs, outlier) if not out]
        rms, R, T, per_view = _stereo_fit(pairs, left, right, size)
    if np.linalg.norm(T) <= 0:
        raise DataError("stereo calibration gave a zero baseline; are left and right the same?")

    rig = Rig.stereo(left, right, R, T)
    return StereoCalibration(
        rig=rig,
        rms_left=rms_single[0],
        rms_right=rms_single[1],
        rms_stereo=rms,
        per_view_errors=per_view,
        used_pairs=tuple(a.label for a, _ in pairs),
        rejected_pairs=tuple(rejected),
        square=spec.square,
        estimated=(estimated[0], estimated[1]) if intrinsics is not None else None,
        outlier_pairs=outliers,
    )
