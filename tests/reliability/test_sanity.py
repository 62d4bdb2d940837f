"""Numbers that parse but cannot be right: one line naming the likely mistake, exit 2.

Each case breaks a copy of the pasted-face sequence the way a user would (a unit, an image size,
a sign, a camera turned) and runs the installed ``cuetrack-track``; the earlier ``tracks.csv``
stays untouched. Left and right swapped or T's sign flipped give a valid rig, so the run goes on
and says what it saw: faces in both cameras that never triangulate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cuetrack.io.calibration import check_rig_sanity
from cuetrack.io.sequence import SequenceFolder

from .conftest import copy_sequence, write_face_sequence
from .test_bad_files import SENTINEL, rewrite_calibration


def turned_away(R: np.ndarray) -> np.ndarray:
    """The right camera turned half a turn about its vertical axis: it looks backwards."""
    return np.diag([-1.0, 1.0, -1.0]) @ R


CALIBRATION_MISTAKES = {
    "T_in_millimetres": (
        dict(T=lambda T: T * 1000),
        "baseline |T| = 200 m",
        "is T in millimetres?",
    ),
    "principal_point_outside": (
        dict(K1=lambda K: K + np.array([[0, 0, 300.0], [0, 0, 0], [0, 0, 0]])),
        "key 'K1': principal point (459.5, 119.5) lies outside the 320x240 image",
        "intrinsics for another image size?",
    ),
    "intrinsics_for_twice_the_size": (
        dict(K1=lambda K: K * np.array([[2, 1, 2], [1, 2, 2], [1, 1, 1]])),
        "key 'K1': principal point (319.0, 239.0) is far from the centre of the 320x240 image",
        "(e.g. 640x480)",
    ),
    "absurd_distortion": (
        dict(D2=lambda D: D + np.array([[-5.0, 0, 0, 0, 0]])),
        "key 'D2': the distortion does not invert within the image",
        "absurd coefficients",
    ),
    "camera_turned_away": (
        dict(R=turned_away),
        "key 'R': cameras 1 and 2 see nothing in common",
        "is a camera turned away",
    ),
}


@pytest.mark.parametrize("case", list(CALIBRATION_MISTAKES))
def test_calibration_mistakes_are_named(cli, face_sequence, tmp_path, case):
    changes, *needles = CALIBRATION_MISTAKES[case]
    sequence = copy_sequence(face_sequence, tmp_path / "seq")
    rewrite_calibration(sequence, **changes)
    out = tmp_path / "tracks.csv"
    out.write_text(SENTINEL)
    run = cli(
        "cuetrack-track",
        f"sequence={sequence}",
        "tracker=triangulation_kalman",
        f"output={out}",
        "overwrite=true",
    )
    run.one_line_error(f"{sequence}/calibration.yml: ", *needles)
    assert out.read_text() == SENTINEL


def test_timestamps_in_milliseconds_are_named(cli, face_sequence, tmp_path):
    sequence = copy_sequence(face_sequence, tmp_path / "seq")
    rows = [f"{k},{k * 100.0}" for k in range(8)]  # 10 fps written in milliseconds
    (sequence / "timestamps.csv").write_text("frame,t\n" + "\n".join(rows) + "\n")
    run = cli("cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman")
    run.one_line_error(
        "timestamps.csv: median step between frames is 100 s",
        "are the times in milliseconds? t must be in seconds",
    )


def test_a_frame_rate_in_milliseconds_per_frame_is_named(cli, face_sequence, tmp_path):
    sequence = copy_sequence(face_sequence, tmp_path / "seq")
    (sequence / "timestamps.csv").unlink()
    (sequence / "sequence.yml").write_text("fps: 0.0333\n")  # the frame period, not the rate
    run = cli("cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman")
    run.one_line_error(
        "sequence.yml: key 'fps' is 0.0333, outside 1-500 frames per second",
        "is it the time between frames?",
    )


def test_a_time_lapse_is_tracked_with_a_warning(cli, face_sequence, tmp_path):
    sequence = copy_sequence(face_sequence, tmp_path / "seq")
    rows = [f"{k},{k * 2.0}" for k in range(8)]  # one frame every 2 s: may be right
    (sequence / "timestamps.csv").write_text("frame,t\n" + "\n".join(rows) + "\n")
    run = cli("cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman")
    run.one_warning("timestamps.csv: median step between frames is 2 s (0.5 fps, below 1 fps)")


def test_a_board_square_in_millimetres_is_named(cli, tmp_path):
    run = cli(
        "cuetrack-calibrate",
        "left=nothing*.jpg",
        "right=nothing*.jpg",
        "board.columns=9",
        "board.rows=6",
        "board.square=25",
        f"output={tmp_path / 'calibration.yml'}",
    )
    run.one_line_error("board.square = 25 m", "is it in millimetres?", "board.square=0.025")
    assert not (tmp_path / "calibration.yml").exists()


@pytest.fixture(scope="module")
def three_second_face(tmp_path_factory) -> Path:
    """30 frames (3 s) of the pasted face: long enough to tell a wrong rig from a late start."""
    return write_face_sequence(tmp_path_factory.mktemp("face3s") / "face", n_frames=30)


def swap_cameras(sequence: Path) -> None:
    (sequence / "left").rename(sequence / "was_left")
    (sequence / "right").rename(sequence / "left")
    (sequence / "was_left").rename(sequence / "right")


@pytest.mark.parametrize(
    "mistake",
    [swap_cameras, lambda seq: rewrite_calibration(seq, T=lambda T: -T)],
    ids=["left_right_swapped", "T_sign_flipped"],
)
def test_faces_that_never_triangulate_are_explained(cli, three_second_face, tmp_path, mistake):
    sequence = copy_sequence(three_second_face, tmp_path / "seq")
    mistake(sequence)
    run = cli("cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman")
    run.one_warning(
        "a face was found in each camera for 2.",
        "triangulate behind the cameras",
        "left and right swapped, or a wrong calibration",
    )
    assert "with estimate: 0.0 %" in run.stdout


def test_eval_explains_faces_that_never_triangulate(cli, three_second_face, tmp_path):
    sequence = copy_sequence(three_second_face, tmp_path / "seq")
    swap_cameras(sequence)
    run = cli("cuetrack-eval", f"sequence={sequence}", "tracker=triangulation_kalman")
    line = run.one_warning(
        "a face was found in each camera for 2.",
        "triangulate behind the cameras",
        "left and right swapped, or a wrong calibration",
    )
    assert line.startswith("cuetrack: warning: pasted: ")  # which sequence, in a sweep of many
    assert "coverage 0.0 %" in run.stdout


def test_a_correct_rig_gets_no_such_warning(cli, three_second_face):
    run = cli("cuetrack-track", f"sequence={three_second_face}", "tracker=triangulation_kalman")
    assert run.returncode == 0 and run.cuetrack_lines == [], run.stderr


def test_every_shipped_scenario_passes_the_checks():
    import cuetrack.sim as sim
    from cuetrack.sim.config import compose_config
    from cuetrack.sim.source import SimulatedSource

    names = sim.list_scenarios()
    assert names
    for name in names:
        check_rig_sanity(SimulatedSource(compose_config(name, seed=0)).rig, name)


@pytest.mark.parametrize(
    ("session", "cams"),
    [
        ("charuco_calibration", "[0,1]"),
        ("charuco_calibration", "[2,3]"),
        ("4_cam_recording", "[1,2]"),
    ],
)
def test_real_recordings_pass_the_checks(cli, shared_data, tmp_path, session, cams):
    out = tmp_path / "imported"
    run = cli(
        "cuetrack-import", "caliscope", str(shared_data / "caliscope" / session), f"out={out}",
        f"cams={cams}", "max_frames=2",
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert len(SequenceFolder(out)) == 2  # the calibration is read back and checked


def test_the_opencv_chessboard_calibration_passes_the_checks(cli, shared_data, tmp_path):
    data = shared_data / "opencv_stereo_chessboard"
    out = tmp_path / "calibration.yml"
    run = cli(
        "cuetrack-calibrate", f"left={data}/left*.jpg", f"right={data}/right*.jpg",
        "board.columns=9", "board.rows=6", "board.square=0.025", f"output={out}",
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "baseline: |T| = 0.08" in run.stdout and out.is_file()
