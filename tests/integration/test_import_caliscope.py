"""Import the real caliscope recording (shared data) and read it back as sequence folders."""

from __future__ import annotations

import tomllib

import cv2
import numpy as np
import pytest

from cuetrack.config.rigs import load_rig
from cuetrack.io.calibration import read_calibration
from cuetrack.io.caliscope import import_caliscope
from cuetrack.io.sequence import SequenceFolder, check_sequence

pytestmark = pytest.mark.shared_data

N_SYNCED = 111  # frames every camera has (sync_index 26..136)


@pytest.fixture(scope="module")
def session(shared_data):
    path = shared_data / "caliscope" / "charuco_calibration"
    if not (path / "camera_array.toml").is_file():
        pytest.skip(f"caliscope recording not found in {path}")
    return path


@pytest.fixture(scope="module")
def imported(session, tmp_path_factory):
    """Cameras 0, 1 in full (the slow part, once per module) and cameras 2, 3 every 10th frame."""
    root = tmp_path_factory.mktemp("caliscope_import")
    full = import_caliscope(session, [0, 1], root / "cams01")
    sparse = import_caliscope(session, [2, 3], root / "cams23", every=10)
    return full, sparse


def expected_pair(session, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """R_ab, T_ab straight from the TOML (world -> camera: x = R X + t)."""
    with (session / "camera_array.toml").open("rb") as handle:
        cams = tomllib.load(handle)["cameras"]
    R_a, t_a = np.array(cams[str(a)]["rotation"]), np.array(cams[str(a)]["translation"])
    R_b, t_b = np.array(cams[str(b)]["rotation"]), np.array(cams[str(b)]["translation"])
    R_ab = R_b @ R_a.T
    return R_ab, t_b - R_ab @ t_a


def test_full_pair_reads_back(imported, session):
    result, _ = imported
    source = SequenceFolder(result.out_dir)
    assert len(source) == result.n_frames == N_SYNCED
    assert result.sync_indices[[0, -1]].tolist() == [26, 136]
    assert source.timestamps[0] == 0.0 and np.all(np.diff(source.timestamps) > 0)
    assert np.median(np.diff(source.timestamps)) == pytest.approx(1 / 6, rel=0.02)
    assert source.fps == pytest.approx(6.0, rel=0.02)
    frame = next(iter(source))
    assert [image.shape for image in frame.images] == [(720, 1280, 3)] * 2
    capture = cv2.VideoCapture(str(session / "calibration" / "extrinsic" / "cam_1.mp4"))
    ok, first_right = capture.read()
    capture.release()
    assert ok
    np.testing.assert_array_equal(frame.images[1], first_right)  # lossless PNG of frame 0


def test_calibration_is_consistent_with_the_toml(imported, session):
    for result, (a, b) in zip(imported, [(0, 1), (2, 3)]):
        rig = read_calibration(result.out_dir / "calibration.yml")
        R_ab, T_ab = expected_pair(session, a, b)
        np.testing.assert_allclose(rig.R[1], R_ab, atol=1e-12)
        np.testing.assert_allclose(rig.T[1], T_ab, atol=1e-12)
        assert (rig.cameras[0].width, rig.cameras[0].height) == (1280, 720)
        # the two cameras look at the same person about 0.9 m away: a baseline of decimetres
        assert 0.2 < np.linalg.norm(rig.T[1]) < 2.0
        # the same rig through the caliscope loader of the installed plugins
        via_plugin = load_rig(session, cameras=[a, b])
        np.testing.assert_allclose(via_plugin.R[1], rig.R[1], atol=1e-12)
        np.testing.assert_array_equal(via_plugin.cameras[1].K, rig.cameras[1].K)


# every=10 of a 6 fps recording is 0.6 fps, a real rate below 1 fps: the reader warns about it.
@pytest.mark.filterwarnings("ignore:.*outside 1-500 frames per second")
@pytest.mark.filterwarnings("ignore:.*0.6 fps, below 1 fps")
def test_sparse_pair_is_a_valid_sequence(imported):
    _, result = imported
    assert result.n_frames == 12 and result.sync_indices.tolist() == list(range(26, 137, 10))
    check_sequence(result.out_dir)  # every image readable, right size; timestamps valid
    source = SequenceFolder(result.out_dir)
    assert np.median(np.diff(source.timestamps)) == pytest.approx(10 / 6, rel=0.02)


def test_two_camera_calibration_session_loads(shared_data):
    path = shared_data / "caliscope" / "charuco_calibration_2_cam"
    rig = load_rig(path)
    assert rig.n_cameras == 2 and rig.cameras[0].width == 1280
