"""``cuetrack-calibrate`` with a ChArUco board on the real caliscope recording (subprocess).

Recording: /work/shared/data/caliscope/charuco_calibration (4 synchronised webcams, 1280x720,
111 frames; 4x5 ChArUco board, DICT_4X4_1000, 5.4 cm squares, printed inverted). Given caliscope's
intrinsics, the command must recover camera-to-camera distances within 2 % and relative rotations
within 1 degree of caliscope's ``camera_array.toml`` (its own bundle adjustment over all four
cameras): for the pair 0-3 alone (left=, right=), and for every pair of the four calibrated
jointly (inputs=[...]). Every 2nd frame keeps each run to about 10 s of CPU.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cuetrack.config.rigs import load_rig
from cuetrack.io.calibration import read_calibration

pytestmark = pytest.mark.shared_data

COMMAND = Path(sys.executable).with_name("cuetrack-calibrate")
PAIR = (0, 3)


@pytest.fixture(scope="module")
def session(shared_data) -> Path:
    folder = shared_data / "caliscope" / "charuco_calibration"
    if not (folder / "camera_array.toml").is_file():
        pytest.skip(f"{folder} not present")
    return folder


def rotation_angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def test_charuco_videos_recover_caliscope_pair_within_2_percent_and_1_degree(session, tmp_path):
    a, b = PAIR
    videos = session / "calibration" / "extrinsic"
    out = tmp_path / "calibration.yml"
    env = {**os.environ, "CUETRACK_RUNS_DIR": str(tmp_path / "runs")}
    proc = subprocess.run(
        [
            str(COMMAND),
            f"left={videos / f'cam_{a}.mp4'}",
            f"right={videos / f'cam_{b}.mp4'}",
            f"board.file={session / 'charuco.toml'}",
            f"intrinsics={session / 'camera_array.toml'}",
            f"intrinsics_cameras=[{a},{b}]",
            "every=2",
            f"output={out}",
        ],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    print(proc.stdout)
    # the intrinsics estimated from the same views are reported beside the given ones
    assert proc.stdout.count("given (used):") == 2

    reference = load_rig(session / "camera_array.toml", cameras=[a, b])
    rig = read_calibration(out)
    # the given intrinsics are the ones written
    np.testing.assert_allclose(rig.cameras[0].K, reference.cameras[0].K)
    np.testing.assert_allclose(rig.cameras[1].K, reference.cameras[1].K)
    distance, expected = np.linalg.norm(rig.T[1]), np.linalg.norm(reference.T[1])
    assert abs(distance / expected - 1) < 0.02, (distance, expected)
    assert rotation_angle_deg(rig.R[1] @ reference.R[1].T) < 1.0
    # caliscope's board: 12 inner corners of 5.4 cm squares, so a 0.42 m baseline is ~7.8 squares
    assert f"|T| = {distance:.4f} m" in proc.stdout


def test_all_four_cameras_jointly_recover_every_pair_within_2_percent_and_1_degree(
    session, tmp_path
):
    """Pairwise, camera 1 (the board only at 0.95 m, in 27 similar views) gets a poorly
    conditioned pose from each pair: 1-2 was +2.06 % / 1.28 degrees, and the pairs disagreed by
    1.3 degrees. Jointly, the other cameras fix each board pose (measured: at most 1.60 % and
    0.76 degrees, every 2nd frame)."""
    videos = session / "calibration" / "extrinsic"
    out = tmp_path / "calibration.yml"
    env = {**os.environ, "CUETRACK_RUNS_DIR": str(tmp_path / "runs")}
    inputs = ",".join(str(videos / f"cam_{c}.mp4") for c in range(4))
    proc = subprocess.run(
        [
            str(COMMAND),
            f"inputs=[{inputs}]",
            f"board.file={session / 'charuco.toml'}",
            f"intrinsics={session / 'camera_array.toml'}",
            "every=2",
            f"output={out}",
        ],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    print(proc.stdout)
    assert proc.stdout.count("given (used):") == 4 and proc.stdout.count("estimated:") == 4
    reference = load_rig(session / "camera_array.toml", cameras=[0, 1, 2, 3])
    rig = read_calibration(out)
    assert rig.n_cameras == 4
    for a in range(4):
        for b in range(a + 1, 4):
            ours, theirs = rig.subset([a, b]), reference.subset([a, b])
            distance, expected = np.linalg.norm(ours.T[1]), np.linalg.norm(theirs.T[1])
            assert abs(distance / expected - 1) < 0.02, (a, b, distance, expected)
            assert rotation_angle_deg(ours.R[1] @ theirs.R[1].T) < 1.0, (a, b)
            assert f"cameras {a}-{b}: distance {distance:.4f} m" in proc.stdout
