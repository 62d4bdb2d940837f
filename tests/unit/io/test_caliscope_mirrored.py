"""A caliscope camera that finds the ChArUco board only in flipped frames is named at import."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.calib.charuco import CharucoBoardSpec
from cuetrack.io.caliscope import board_seen_mirrored, mirrored_board_note

SPEC = CharucoBoardSpec(5, 7, 0.04, 0.03, "DICT_4X4_50")


def _video(path: Path, flip: bool) -> Path:
    board = SPEC.board().generateImage((500, 700), marginSize=40)
    image = cv2.cvtColor(
        cv2.copyMakeBorder(board, 10, 10, 70, 70, cv2.BORDER_CONSTANT, value=160),
        cv2.COLOR_GRAY2BGR,
    )
    if flip:
        image = cv2.flip(image, 1)
    h, w = image.shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 6.0, (w, h))
    for _ in range(4):
        writer.write(image)
    writer.release()
    return path


def test_a_board_found_only_flipped_is_seen_mirrored(tmp_path):
    assert board_seen_mirrored(_video(tmp_path / "as_is.avi", False), SPEC) is False
    assert board_seen_mirrored(_video(tmp_path / "flipped.avi", True), SPEC) is True
    blank = tmp_path / "blank.avi"
    writer = cv2.VideoWriter(str(blank), cv2.VideoWriter_fourcc(*"MJPG"), 6.0, (320, 240))
    writer.write(np.full((240, 320, 3), 128, np.uint8))
    writer.release()
    assert board_seen_mirrored(blank, SPEC) is None


@pytest.mark.shared_data
def test_the_real_camera_behind_the_board_gets_one_line(shared_data):
    session = shared_data / "caliscope" / "4_cam_recording"
    if not (session / "charuco.toml").is_file():
        pytest.skip(f"{session} not present")
    videos = session / "calibration" / "extrinsic"
    assert mirrored_board_note(session, 0, videos / "cam_0.mp4") is None
    note = mirrored_board_note(session, 1, videos / "cam_1.mp4")
    assert note is not None and "\n" not in note
    assert note.startswith("camera 1: the ChArUco board is found only in its frames flipped")
