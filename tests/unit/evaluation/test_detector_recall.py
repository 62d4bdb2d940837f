"""detector_recall: what counts as a found face, and one-line errors for bad arguments."""

from __future__ import annotations

import numpy as np

from cuetrack.evaluation.detector_recall import found_face, main


def test_a_box_is_the_face_when_centred_and_about_as_wide():
    boxes = np.array(
        [
            [90, 90, 20, 20],  # centre (100, 100), as wide as the face: found
            [105, 90, 20, 20],  # centre 15 px off, more than half the 20 px width: not
            [95, 95, 8, 8],  # centred but under half the width: not
            [60, 60, 80, 80],  # centred but four times as wide: not
        ]
    )
    assert found_face(boxes, np.array([100.0, 100.0]), 20.0).tolist() == [True, False, False, False]


def test_bad_arguments_are_one_line_errors(capsys):
    assert main(["walk@1", "--detectors", "yolo"]) == 2
    assert main(["walk1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2
    assert "unknown detector 'yolo'" in err[0] and "FAMILY@SEED" in err[1]
