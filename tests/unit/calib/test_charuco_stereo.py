"""ChArUco stereo calibration on rendered views of a board with a known rig (no shared data)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.calib.charuco import CharucoBoardSpec
from cuetrack.calib.charuco_stereo import calibrate_stereo_charuco
from cuetrack.calib.config import check_square_size
from cuetrack.errors import ConfigError, DataError
from cuetrack.geometry.camera import Camera

from .conftest import HEIGHT, WIDTH, render

SPEC = CharucoBoardSpec(5, 7, 0.04, 0.03, "DICT_4X4_50")
PIXELS_PER_SQUARE, MARGIN = 60, 30


def texture_and_mapping(spec: CharucoBoardSpec) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's board image and texture pixel -> board metres (3, 3) (pixel centres at integers)."""
    size = (
        spec.columns * PIXELS_PER_SQUARE + 2 * MARGIN,
        spec.rows * PIXELS_PER_SQUARE + 2 * MARGIN,
    )
    texture = spec.board().generateImage(size, marginSize=MARGIN)
    scale = spec.square / PIXELS_PER_SQUARE
    offset = (MARGIN - 0.5) * scale
    return texture, np.array([[scale, 0, -offset], [0, scale, -offset], [0, 0, 1.0]])


def views(n_views: int = 8, hide_half_of: int | None = None):
    K = np.array([[800.0, 0, 400], [0, 800, 300], [0, 0, 1]])
    R = cv2.Rodrigues(np.array([0.0, np.deg2rad(-4.0), 0.0]))[0]
    T = np.array([-0.15, 0.005, 0.003])
    texture, to_board = texture_and_mapping(SPEC)
    centre = np.array([SPEC.columns, SPEC.rows, 0.0]) * SPEC.square / 2
    left, right = [], []
    for i in range(n_views):
        angle = 2 * np.pi * i / n_views
        tilt = np.deg2rad(28.0) * np.array([np.cos(angle), np.sin(angle), 0.0])
        R_board = cv2.Rodrigues(tilt)[0]
        position = np.array([0.07 + 0.03 * np.cos(angle), 0.02 * np.sin(angle), 0.8])
        t_left = position - R_board @ centre
        a = render(texture, to_board, K, R_board, t_left)
        b = render(texture, to_board, K, R @ R_board, R @ t_left + T)
        if i == hide_half_of:
            a[:, : WIDTH // 2 + 40] = 110  # a hand over half the board: its other half counts
        left.append(a)
        right.append(b)
    return left, right, Camera(K, np.zeros(5), WIDTH, HEIGHT), R, T


def angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


def test_recovers_the_rig_from_rendered_views_even_partly_hidden():
    left, right, camera, R, T = views(hide_half_of=2)
    result = calibrate_stereo_charuco(left, right, SPEC)
    assert len(result.used_pairs) + len(result.outlier_pairs) == 8  # the half-hidden view too
    assert result.rms_stereo < 0.5
    np.testing.assert_allclose(result.rig.cameras[0].K, camera.K, rtol=0.02, atol=6)
    # Intrinsics and five distortion coefficients from eight views of 24 corners are loose
    # (cx 5 px off): measured 1.2 % of scale and 1.4 degrees; with the true intrinsics (next
    # test) 0.06 % and 0.02 degrees. A corner matched to the wrong id would be far worse.
    assert abs(result.baseline / np.linalg.norm(T) - 1) < 0.03
    assert angle_deg(result.rig.R[1] @ R.T) < 2.5
    assert result.estimated is None


def test_given_intrinsics_are_held_fixed_and_the_estimate_reported():
    left, right, camera, R, T = views()
    result = calibrate_stereo_charuco(left, right, SPEC, intrinsics=(camera, camera))
    assert abs(result.baseline / np.linalg.norm(T) - 1) < 0.005
    assert angle_deg(result.rig.R[1] @ R.T) < 0.1
    assert result.estimated is not None
    np.testing.assert_allclose(result.estimated[0].K, camera.K, rtol=0.02, atol=6)
    # held fixed: wrong intrinsics are written as given (and the estimate shows they are wrong)
    wrong = Camera(camera.K * np.array([[1.03], [1.03], [1]]), np.zeros(5), WIDTH, HEIGHT)
    result = calibrate_stereo_charuco(left, right, SPEC, intrinsics=(wrong, camera))
    np.testing.assert_array_equal(result.rig.cameras[0].K, wrong.K)
    assert result.estimated is not None
    assert abs(result.estimated[0].K[0, 0] / wrong.K[0, 0] - 1) > 0.015


def test_too_few_views_and_wrong_sizes_are_one_line_errors():
    left, right, camera, _, _ = views(n_views=3)
    blank = [np.full_like(image, 110) for image in right]
    with pytest.raises(DataError, match="in only 0 of 3 pairs"):
        calibrate_stereo_charuco(left, blank, SPEC)
    small = Camera(camera.K, np.zeros(5), 640, 480)
    with pytest.raises(DataError, match="640x480"):
        calibrate_stereo_charuco(left, right, SPEC, intrinsics=(small, small))
    with pytest.raises(ConfigError, match="min_corners"):
        calibrate_stereo_charuco(left, right, SPEC, min_corners=4)


@pytest.mark.parametrize("square", [25, 0.6, 54.0])
def test_a_square_over_half_a_metre_is_millimetres(square):
    with pytest.raises(ConfigError, match="millimetres"):
        check_square_size(square)
    with pytest.raises(DataError, match="millimetres"):
        CharucoBoardSpec(4, 5, float(square), float(square) * 0.75, "DICT_4X4_1000")


def test_a_plausible_square_passes():
    assert check_square_size(0.054) == 0.054
    with pytest.raises(ConfigError, match="positive"):
        check_square_size(-0.02)
    with pytest.raises(ConfigError, match="positive"):
        check_square_size("big")
