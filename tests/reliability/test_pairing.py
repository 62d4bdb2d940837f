"""Frames pair by file name when the camera folders differ, never silently by position.

The issue's case: one frame missing in each camera and no timestamps.csv. Both folders then
hold the same number of images, and pairing by position would put every frame between the two
gaps with the wrong partner (15 frames; the issue saw up to 33 cm, here 10-15 cm). Paired by name, each frame keeps its
partner, the two frames with one camera are named in one warning, and the track stays on the
ground truth.
"""

from __future__ import annotations

import numpy as np

from cuetrack.io.groundtruth import read_groundtruth
from cuetrack.io.tracks import read_tracks

from .conftest import write_face_sequence


def test_one_frame_missing_in_each_camera_pairs_by_name_with_a_warning(cli, tmp_path):
    sequence = write_face_sequence(tmp_path / "gaps", n_frames=24)
    (sequence / "timestamps.csv").unlink()
    (sequence / "left" / "000005.png").unlink()
    (sequence / "right" / "000020.png").unlink()
    out = tmp_path / "tracks.csv"
    run = cli(
        "cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman", f"output={out}"
    )
    line = run.one_warning(
        "left/ and right/ hold different frames, paired by file name",
        "left/ lacks 000005.png (frame 5)",
        "right/ lacks 000020.png (frame 20)",
    )
    assert "those frames have one camera" in line
    tracks = read_tracks(out)
    assert tracks["frame"].tolist() == list(range(24))  # frames keep their numbers
    truth = read_groundtruth(sequence / "groundtruth.csv")
    estimated = np.column_stack([tracks["x"], tracks["y"], tracks["z"]])[truth.frames]
    error = np.linalg.norm(estimated - truth.xyz, axis=1)
    paired = np.isfinite(error)
    assert paired[6:20].all()  # the frames between the gaps are tracked ...
    # ... with their right partners: measured median 1.5 cm, max 6.5 cm; paired by position
    # the same frames are 10-15 cm off (median 12 cm)
    assert np.median(error[6:20]) < 0.04
    assert np.max(error[paired]) < 0.10


def test_the_same_names_in_both_folders_pair_as_before_without_a_warning(
    cli, face_sequence, tmp_path
):
    run = cli(
        "cuetrack-track",
        f"sequence={face_sequence}",
        "tracker=triangulation_kalman",
        f"output={tmp_path / 'tracks.csv'}",
    )
    assert run.returncode == 0 and run.cuetrack_lines == [], run.stderr
