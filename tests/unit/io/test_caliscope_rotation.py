"""Cameras mounted sideways (caliscope's ``rotation_count``): frames and calibration turned upright.

The transformed calibration must project every 3D point exactly where the turned image has the
pixel the raw calibration projects it to; a wrong focal swap, principal point or tangential sign
moves the projection by pixels.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.geometry.camera import Camera
from cuetrack.io.calibration import read_calibration
from cuetrack.io.caliscope import (
    CaliscopeCamera,
    caliscope_rig,
    import_caliscope,
    read_camera_array,
    upright_camera,
    upright_image,
)
from cuetrack.io.sequence import SequenceFolder

WIDTH, HEIGHT = 64, 48


def turned_pixels(uv: np.ndarray, turns: int, width: int, height: int) -> np.ndarray:
    """Where raw pixels ``(N, 2)`` land after ``turns`` clockwise quarter turns of the image."""
    uv = np.asarray(uv, dtype=np.float64)
    for _ in range(turns % 4):
        uv = np.column_stack([height - 1 - uv[:, 1], uv[:, 0]])
        width, height = height, width
    return uv


def project(cam: CaliscopeCamera, world: np.ndarray) -> np.ndarray:
    return cam.camera.project(world @ cam.rotation.T + cam.translation)[0]


@pytest.fixture
def sideways(rng) -> CaliscopeCamera:
    """A 1280x720 camera with every kind of distortion term (radial, tangential, thin prism)."""
    K = np.array([[900.0, 0.0, 610.0], [0.0, 880.0, 370.0], [0.0, 0.0, 1.0]])
    D = np.array([-0.3, 0.1, 0.004, -0.007, -0.01, 0.02, -0.01, 0.005, 0.003, -0.002, 0.004, 0.001])
    R = cv2.Rodrigues(rng.normal(size=3))[0]
    return CaliscopeCamera(3, Camera(K, D, 1280, 720), R, rng.normal(size=3), rotation_count=1)


@pytest.mark.parametrize("turns", [1, -1, 2, 3, -3, 4])
def test_projections_follow_the_turned_image(sideways, rng, turns):
    raw = CaliscopeCamera(3, sideways.camera, sideways.rotation, sideways.translation, False, turns)
    up = upright_camera(raw)
    assert up.rotation_count == 0
    if turns % 2:
        assert (up.camera.width, up.camera.height) == (720, 1280)
    # points in front of the camera, spread over its field of view
    in_cam = np.column_stack([rng.uniform(-0.5, 0.5, (200, 2)), np.ones(200)]) * rng.uniform(
        1.0, 4.0, (200, 1)
    )
    world = (in_cam - raw.translation) @ raw.rotation  # x_cam = R X + t
    expected = turned_pixels(project(raw, world), turns, 1280, 720)
    np.testing.assert_allclose(project(up, world), expected, atol=1e-9)
    # and back: undistorting the turned pixels gives the turned rays
    rays = up.camera.undistort_pixels(expected)
    cam_points = world @ up.rotation.T + up.translation
    np.testing.assert_allclose(rays, cam_points[:, :2] / cam_points[:, 2:], atol=1e-7)


def test_the_image_turns_the_same_way(rng):
    raw = np.zeros((HEIGHT, WIDTH), np.uint8)
    u, v = 50, 7
    raw[v, u] = 255
    for turns in (1, -1, 2):
        image = upright_image(raw, turns)
        ((x, y),) = turned_pixels(np.array([[u, v]]), turns, WIDTH, HEIGHT)
        assert image[int(y), int(x)] == 255 and image.sum() == 255
    assert upright_image(raw, 0) is raw


def test_tilted_sensor_is_refused(sideways):
    D = np.zeros(14)
    D[12] = 0.01
    cam = CaliscopeCamera(3, Camera(sideways.camera.K, D, 1280, 720), None, None, False, 1)
    with pytest.raises(DataError, match="cameras.3.*tilted-sensor"):
        upright_camera(cam)


def write_session(root, turns: int) -> None:
    """A one-pair session: camera 0 upright, camera 1 mounted ``turns`` quarter turns; camera
    1's video shows a bright dot at raw pixel (50, 7)."""
    videos = root / "calibration" / "extrinsic"
    videos.mkdir(parents=True)
    tables = []
    for cam, count in ((0, 0), (1, turns)):
        tables.append(
            f"[cameras.{cam}]\ncam_id = {cam}\nrotation_count = {count}\nsize = [{WIDTH}, {HEIGHT}]\n"
            f"matrix = [[70.0, 0.0, 31.0], [0.0, 72.0, 24.0], [0.0, 0.0, 1.0]]\n"
            f"distortions = [0.01, 0.0, 0.002, -0.003, 0.0]\n"
            f"rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n"
            f"translation = [{-0.2 * cam}, 0.0, 0.0]\n"
        )
    (root / "camera_array.toml").write_text("\n".join(tables))
    rows = ["sync_index,cam_id,frame_index,frame_time"]
    for cam in (0, 1):
        writer = cv2.VideoWriter(
            str(videos / f"cam_{cam}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 6.0, (WIDTH, HEIGHT)
        )
        for k in range(3):
            rows.append(f"{k},{cam},{k},{10.0 + k / 6.0}")
            image = np.full((HEIGHT, WIDTH, 3), 40, np.uint8)
            if cam == 1:
                cv2.circle(image, (50, 7), 3, (255, 255, 255), -1)
            writer.write(image)
        writer.release()
    (videos / "timestamps.csv").write_text("\n".join(rows) + "\n")


@pytest.mark.parametrize("turns", [1, -1])
def test_import_writes_upright_frames_with_their_calibration(tmp_path, turns):
    session = tmp_path / "session"
    write_session(session, turns)
    assert read_camera_array(session)[1].rotation_count == turns
    result = import_caliscope(session, [0, 1], tmp_path / "seq")
    frames = list(SequenceFolder(result.out_dir))
    right = cv2.cvtColor(frames[0].images[1], cv2.COLOR_BGR2GRAY)
    assert right.shape == (WIDTH, HEIGHT)  # turned: 48 wide, 64 high
    y, x = np.unravel_index(np.argmax(cv2.GaussianBlur(right, (5, 5), 0)), right.shape)
    ((ex, ey),) = turned_pixels(np.array([[50, 7]]), turns, WIDTH, HEIGHT)
    assert abs(x - ex) <= 1 and abs(y - ey) <= 1
    rig = read_calibration(result.out_dir / "calibration.yml")
    expected = caliscope_rig(session, [0, 1], upright=True)
    np.testing.assert_allclose(rig.cameras[1].K, expected.cameras[1].K)
    np.testing.assert_allclose(rig.cameras[1].D, expected.cameras[1].D)
    np.testing.assert_allclose(rig.R[1], expected.R[1], atol=1e-12)
    assert "turned upright" in SequenceFolder(result.out_dir).description
    raw = import_caliscope(session, [0, 1], tmp_path / "raw", upright=False)
    assert next(iter(SequenceFolder(raw.out_dir))).images[1].shape[:2] == (HEIGHT, WIDTH)


def test_rotation_count_must_be_an_integer(tmp_path):
    session = tmp_path / "session"
    write_session(session, 1)
    path = session / "camera_array.toml"
    path.write_text(path.read_text().replace("rotation_count = 1", "rotation_count = 1.5"))
    with pytest.raises(DataError, match="cameras.1.rotation_count' must be an integer"):
        read_camera_array(session)
