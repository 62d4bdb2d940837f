"""Joint ChArUco calibration of several cameras on rendered views with a known rig (no shared
data), and on the real caliscope recording whose camera 1 sees the board from behind."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.calib.charuco import CharucoBoardSpec
from cuetrack.calib.charuco_rig import (
    AS_IS,
    FROM_BEHIND,
    MIRRORED_IMAGES,
    calibrate_rig_charuco,
    mirror_camera,
)
from cuetrack.config.rigs import load_rig
from cuetrack.errors import ConfigError, DataError
from cuetrack.geometry.camera import Camera

from .conftest import HEIGHT, WIDTH, render
from .test_charuco_stereo import SPEC, angle_deg, texture_and_mapping

K = np.array([[800.0, 0, 400], [0, 800, 300], [0, 0, 1]])
CAMERA = Camera(K, np.zeros(5), WIDTH, HEIGHT)


def _pose(rotation_vector, centre) -> tuple[np.ndarray, np.ndarray]:
    """Camera-0 -> camera ``(R, T)`` of a camera turned by ``rotation_vector`` at ``centre``."""
    R = cv2.Rodrigues(np.asarray(rotation_vector, dtype=np.float64))[0]
    return R, -R @ np.asarray(centre, dtype=np.float64)


#: Camera 0 at the origin, camera 1 15 cm to its right, camera 2 behind the board (1.6 m ahead,
#: turned round to face camera 0): it sees the board's back, so the pattern mirrored.
FRONT_POSES = [_pose([0, 0, 0], [0, 0, 0]), _pose([0, np.deg2rad(-4.0), 0], [0.15, 0.005, 0])]
BEHIND_POSE = _pose([0, np.pi, 0], [0.1, 0.0, 1.6])


def rendered_views(poses, n_views: int = 8) -> list[list[np.ndarray]]:
    """Per camera of ``poses``, ``n_views`` images of the board moving in front of camera 0."""
    texture, to_board = texture_and_mapping(SPEC)
    centre = np.array([SPEC.columns, SPEC.rows, 0.0]) * SPEC.square / 2
    images: list[list[np.ndarray]] = [[] for _ in poses]
    for i in range(n_views):
        angle = 2 * np.pi * i / n_views
        R_board = cv2.Rodrigues(np.deg2rad(28.0) * np.array([np.cos(angle), np.sin(angle), 0]))[0]
        position = np.array([0.07 + 0.03 * np.cos(angle), 0.02 * np.sin(angle), 0.8])
        t_board = position - R_board @ centre
        for c, (R, T) in enumerate(poses):
            images[c].append(render(texture, to_board, K, R @ R_board, R @ t_board + T))
    return images


def _check_pose(result, c, R, T, distance_rtol=0.005, degrees=0.1):
    assert abs(np.linalg.norm(result.rig.T[c]) / np.linalg.norm(T) - 1) < distance_rtol
    assert angle_deg(result.rig.R[c] @ R.T) < degrees


def test_three_cameras_at_once_with_given_intrinsics():
    poses = [*FRONT_POSES, _pose([np.deg2rad(-3.0), np.deg2rad(-2.0), 0], [0.05, -0.08, 0.03])]
    images = rendered_views(poses)
    result = calibrate_rig_charuco(images, SPEC, intrinsics=[CAMERA] * 3)
    assert result.rig.n_cameras == 3 and result.mirrored == (AS_IS,) * 3
    assert result.rms < 0.5 and result.views == (8, 8, 8)
    for c in (1, 2):
        _check_pose(result, c, *poses[c])
    assert all(e is not None for e in result.estimated)


def test_a_camera_behind_the_board_is_told_from_mirrored_images():
    """The board found only in flipped images: seen from behind (the frames fit as they are),
    or by a camera whose images are mirrored (the flipped frames fit); the fit tells which."""
    front = rendered_views(FRONT_POSES)
    behind = rendered_views([BEHIND_POSE])[0]
    result = calibrate_rig_charuco([front[0], behind], SPEC, intrinsics=[CAMERA, CAMERA])
    assert result.mirrored == (AS_IS, FROM_BEHIND)
    seen_from_behind, if_mirrored = result.mirror_rms[1]
    assert seen_from_behind < 0.5 < 3 * seen_from_behind < if_mirrored
    _check_pose(result, 1, *BEHIND_POSE)

    # A mirrored copy of camera 1's images (a webcam's mirror mode): its raw frames' intrinsics
    # are the mirror of the true camera's, and the calibration written is of the flipped frames,
    # which are the true camera's.
    mirrored = [cv2.flip(image, 1) for image in front[1]]
    result = calibrate_rig_charuco(
        [front[0], mirrored], SPEC, intrinsics=[CAMERA, mirror_camera(CAMERA)]
    )
    assert result.mirrored == (AS_IS, MIRRORED_IMAGES)
    seen_from_behind, if_mirrored = result.mirror_rms[1]
    assert if_mirrored < 0.5 < 3 * if_mirrored < seen_from_behind
    np.testing.assert_allclose(result.rig.cameras[1].K, K)
    _check_pose(result, 1, *FRONT_POSES[1])


def test_mirror_camera_is_its_own_inverse_and_matches_flipped_pixels():
    D = np.array([0.1, -0.05, 0.002, 0.003, 0.01])
    camera = Camera(K, D, WIDTH, HEIGHT)
    points = np.array([[0.1, -0.05, 1.0], [-0.2, 0.1, 1.5]])
    flipped = mirror_camera(camera)
    # a point seen by the flipped images' camera at x' = -x lands at W - 1 - u
    uv = cv2.projectPoints(points, np.zeros(3), np.zeros(3), camera.K, camera.D)[0].reshape(-1, 2)
    mirrored = points * [-1, 1, 1]
    uv2 = cv2.projectPoints(mirrored, np.zeros(3), np.zeros(3), flipped.K, flipped.D)[0]
    np.testing.assert_allclose(uv2.reshape(-1, 2), np.c_[WIDTH - 1 - uv[:, 0], uv[:, 1]])
    again = mirror_camera(flipped)
    np.testing.assert_allclose(again.K, camera.K)
    np.testing.assert_allclose(again.D, camera.D)


def test_errors_are_one_line():
    front = rendered_views(FRONT_POSES, n_views=3)
    blank = [np.full_like(image, 110) for image in front[1]]
    with pytest.raises(DataError, match="camera 1") as err:
        calibrate_rig_charuco([front[0], blank], SPEC)
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="at least two"):
        calibrate_rig_charuco([front[0]], SPEC)
    with pytest.raises(ConfigError, match="intrinsics"):
        calibrate_rig_charuco(front, SPEC, intrinsics=[CAMERA])
    small = Camera(K, np.zeros(5), 640, 480)
    with pytest.raises(DataError, match="640x480"):
        calibrate_rig_charuco(front, SPEC, intrinsics=[small, small])


@pytest.mark.shared_data
def test_the_real_camera_behind_the_board_is_found_and_fits(shared_data):
    """caliscope's 4_cam_recording: camera 1 finds the markers only in flipped frames; caliscope
    un-mirrors them and so does this fit. Seen from behind, every pair agrees with caliscope's
    bundle adjustment (measured: within 0.25 % and 0.41 degrees)."""
    session = shared_data / "caliscope" / "4_cam_recording"
    if not (session / "camera_array.toml").is_file():
        pytest.skip(f"{session} not present")
    videos = [session / "calibration" / "extrinsic" / f"cam_{c}.mp4" for c in range(4)]
    reference = load_rig(session / "camera_array.toml", [0, 1, 2, 3])
    spec = CharucoBoardSpec.from_caliscope(session)
    result = calibrate_rig_charuco(
        [str(v) for v in videos], spec, intrinsics=reference.cameras, every=2
    )
    assert result.mirrored == (AS_IS, FROM_BEHIND, AS_IS, AS_IS)
    behind, mirrored = result.mirror_rms[1]
    assert behind < 1.0 < 3 * behind < mirrored
    for b in range(1, 4):
        _check_pose(result, b, reference.R[b], reference.T[b], distance_rtol=0.02, degrees=1.0)


def test_the_pairwise_command_names_a_board_seen_only_mirrored():
    from cuetrack.calib.charuco_stereo import calibrate_stereo_charuco

    front = rendered_views(FRONT_POSES, n_views=4)
    mirrored = [cv2.flip(image, 1) for image in front[1]]
    with pytest.raises(DataError, match="only in the right images flipped") as err:
        calibrate_stereo_charuco(front[0], mirrored, SPEC)
    assert "inputs=[LEFT,RIGHT]" in str(err.value) and "\n" not in str(err.value)


def test_inputs_of_different_lengths_are_one_line():
    front = rendered_views(FRONT_POSES, n_views=3)
    with pytest.raises(DataError, match="camera 0 has 3 images, camera 1 has 2"):
        calibrate_rig_charuco([front[0], front[1][:2]], SPEC)
