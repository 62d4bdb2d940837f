"""Coverage on the frames with a frontal face in both views: old and new visibility.csv columns."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.evaluation.frontal_coverage import frontal_coverage, frontal_frames, main
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io.calibration import write_calibration

N = 6


@pytest.fixture
def sequence(tmp_path):
    """A sequence folder's calibration, ground truth (head 2 m away, then 6 m) and old-style
    visibility.csv (frame 1 turned away, frame 2 half hidden in the right view)."""
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 640, 480)
    write_calibration(tmp_path / "calibration.yml", Rig.stereo(cam, cam, np.eye(3), [-0.2, 0, 0]))
    z = [2.0, 2.0, 2.0, 2.0, 6.0, 2.0]
    rows = ["frame,x,y,z,r"] + [f"{i},0.0,0.0,{z[i]},0.1" for i in range(N)]
    (tmp_path / "groundtruth.csv").write_text("\n".join(rows) + "\n")
    visible = [(1, 1), (1, 1), (1, 0.3), (1, 1), (1, 1), (0, 0)]
    facing = [1.0, 0.5, 1.0, 0.95, 1.0, 1.0]
    lines = ["frame,visible_left,visible_right,pixels_left,pixels_right,facing"]
    lines += [f"{i},{v[0]},{v[1]},0,0,{f}" for i, (v, f) in enumerate(zip(visible, facing))]
    (tmp_path / "visibility.csv").write_text("\n".join(lines) + "\n")
    return tmp_path


def test_old_columns_derive_frontal_frames_and_widths(sequence):
    frames = frontal_frames(sequence)
    assert frames.derived
    # head diameter 0.2 m at 2 m with f = 500: 50 px; at 6 m 16.7 px; out of view: 0
    np.testing.assert_allclose(frames.face_width[0, :5], [50, 50, 50, 50, 50 / 3])
    assert frames.face_width[0, 5] == 0
    np.testing.assert_array_equal(frames.mask(30.0), [True, False, False, True, False, False])


def test_new_columns_are_used_as_they_are(sequence):
    lines = [
        "frame,visible_left,visible_right,facing,frontal_left,frontal_right,face_width_left,face_width_right"
    ]
    lines += [f"{i},1,1,0,{int(i != 3)},1,40,{20 if i == 0 else 35}" for i in range(N)]
    (sequence / "visibility.csv").write_text("\n".join(lines) + "\n")
    frames = frontal_frames(sequence)
    assert not frames.derived
    np.testing.assert_array_equal(frames.mask(30.0), [False, True, True, False, True, True])


def test_coverage_and_error_on_frontal_frames(sequence):
    frames = frontal_frames(sequence)
    truth = np.tile([0.0, 0.0, 2.0], (N, 1))
    track = truth + np.array([0.03, 0.0, 0.0])
    track[3] = np.nan  # no estimate in one of the two frontal frames
    result = frontal_coverage(track, truth, frames, 30.0)
    assert result["frontal_frames"] == 2 and result["frontal_coverage"] == 0.5
    assert result["frontal_mean_error_cm"] == pytest.approx(3.0)
    assert result["coverage"] == pytest.approx(5 / 6)


def test_command_on_a_run_folder(sequence, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text(
        json.dumps({"sequence": "toy", "tracker": "t", "sequence_path": str(sequence)})
    )
    rows = ["frame,t,x,y,z"] + [f"{i},{i / 15},0.0,0.0,2.0" for i in range(N)]
    (run / "tracks.csv").write_text("\n".join(rows) + "\n")
    assert main([str(run), "--csv", str(tmp_path / "out.csv")]) == 0
    out = capsys.readouterr().out
    assert "| toy | n/a | t | 2 | 100.0 | 0.0 | 66.7 | 100.0 |" in out  # frame 4 is 4 m off
    assert (tmp_path / "out.csv").read_text().startswith("sequence,scene_seed,tracker")


def test_real_recording_has_no_frontal_frames(tmp_path, capsys):
    with pytest.raises(DataError, match="only for simulated sequences"):
        frontal_frames(tmp_path)
    assert main([str(tmp_path / "missing")]) == 2
    assert "cuetrack:" in capsys.readouterr().err
