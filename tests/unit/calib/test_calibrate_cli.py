"""``cuetrack-calibrate`` end to end (subprocess) and its config composition."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hydra import compose, initialize_config_module
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from cuetrack.calib.config import CalibrateConfig, store_calibrate_schema
from cuetrack.io.calibration import read_calibration

COMMAND = Path(sys.executable).with_name("cuetrack-calibrate")
BOARD = ["board.columns=9", "board.rows=6", "board.square=0.025"]


def run(args: list[str], tmp_path: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "CUETRACK_RUNS_DIR": str(tmp_path / "runs")}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        [str(COMMAND), *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120
    )  # fmt: skip


def assert_one_line_error(proc: subprocess.CompletedProcess[str], pattern: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("cuetrack: ")
    assert "Traceback" not in proc.stderr
    assert re.search(pattern, lines[0]), lines[0]


@pytest.fixture
def chessboard(shared_data) -> Path:
    folder = shared_data / "opencv_stereo_chessboard"
    if not folder.is_dir():
        pytest.skip(f"{folder} not present")
    return folder


def test_compose_checks_keys_and_types():
    store_calibrate_schema()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        cfg = compose(
            "calibrate", overrides=["left=a/l*.png", "right=b/r*.png", *BOARD, "output=c.yml"]
        )
        typed = OmegaConf.to_object(cfg)
        assert isinstance(typed, CalibrateConfig)
        assert (typed.board.columns, typed.board.square, typed.every) == (9, 0.025, 1)
        assert typed.overwrite is False
        with pytest.raises(ConfigCompositionException):
            compose("calibrate", overrides=["bogus=1"])
        with pytest.raises(ConfigCompositionException):
            compose("calibrate", overrides=["board.sqaure=0.025"])
        with pytest.raises(ConfigCompositionException):
            compose("calibrate", overrides=["board.columns=nine"])


def test_end_to_end_writes_a_readable_calibration(chessboard, tmp_path):
    output = tmp_path / "calibration.yml"
    proc = run(
        [
            f"left={chessboard}/left*.jpg",
            f"right={chessboard}/right*.jpg",
            *BOARD,
            "output=calibration.yml",
        ],
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "pairs: 13 used, 0 rejected" in proc.stdout
    assert "stereo: RMS 0.4" in proc.stdout and "mostly along x" in proc.stdout
    rig = read_calibration(output)
    assert (rig.cameras[0].width, rig.cameras[0].height) == (640, 480)
    assert np.linalg.norm(rig.T[1]) / 0.025 == pytest.approx(3.345, rel=0.03)
    assert list((tmp_path / "runs").glob("calibrate/*/report.txt"))

    # A second run must not overwrite the file, unless told to.
    before = output.read_bytes()
    again = run(
        [
            f"left={chessboard}/left*.jpg",
            f"right={chessboard}/right*.jpg",
            *BOARD,
            "output=calibration.yml",
        ],
        tmp_path,
    )
    assert_one_line_error(again, r"calibration\.yml' exists; .*overwrite=true")
    assert output.read_bytes() == before
    forced = run(
        [f"left={chessboard}/left*.jpg", f"right={chessboard}/right*.jpg", *BOARD,
         "output=calibration.yml", "overwrite=true"],
        tmp_path,
    )  # fmt: skip
    assert forced.returncode == 0, forced.stderr


def write_noise_pairs(folder: Path, count: int) -> None:
    rng = np.random.default_rng(7)  # content is irrelevant: only that no board is in it
    folder.mkdir()
    for i in range(count):
        for side in ("left", "right"):
            image = rng.integers(0, 256, (120, 160), dtype=np.uint8)
            assert cv2.imwrite(str(folder / f"{side}{i:02d}.png"), image)


def test_no_board_in_any_pair(tmp_path):
    write_noise_pairs(tmp_path / "noise", 4)
    proc = run(
        ["left=noise/left*.png", "right=noise/right*.png", *BOARD, "output=out.yml"], tmp_path
    )  # fmt: skip
    assert_one_line_error(
        proc, r"no chessboard 9x6 found in any of 4 pairs under .*noise/left\*\.png"
    )
    assert not (tmp_path / "out.yml").exists()


def test_count_mismatch(chessboard, tmp_path):
    proc = run(
        [
            f"left={chessboard}/left*.jpg",
            f"right={chessboard}/right0*.jpg",
            *BOARD,
            "output=out.yml",
        ],
        tmp_path,
    )
    assert_one_line_error(proc, r"left has 13 images, right has 9 ")
    assert not (tmp_path / "out.yml").exists()


def test_glob_matching_nothing(tmp_path):
    proc = run(["left=none/l*.png", "right=none/r*.png", *BOARD, "output=out.yml"], tmp_path)
    assert_one_line_error(proc, r"left pattern .*none/l\*\.png matches no files")
    assert not (tmp_path / "out.yml").exists()


@pytest.mark.parametrize("override", ["bogus=1", "board.sqaure=0.025"])
def test_unknown_config_key(override, tmp_path):
    proc = run(["left=a*.png", "right=b*.png", *BOARD, "output=out.yml", override], tmp_path)
    assert_one_line_error(proc, override.split("=")[0])
    assert not (tmp_path / "out.yml").exists()
    assert not (tmp_path / "runs").exists()  # failed at compose time, before any run folder


def test_missing_required_keys(tmp_path):
    proc = run(["left=a*.png", "right=b*.png"], tmp_path)
    assert_one_line_error(
        proc, r"missing required key\(s\) board\.columns, board\.rows, board\.square, output"
    )


def test_appended_unknown_key_is_refused(tmp_path):
    proc = run(
        ["left=a*.png", "right=b*.png", *BOARD, "output=out.yml", "+board.sqaure=1"], tmp_path
    )
    assert_one_line_error(
        proc, r"unknown config key 'board.sqaure'; known: every, inputs, intrinsics, "
    )
    assert not (tmp_path / "out.yml").exists()


def test_a_square_over_half_a_metre_is_a_one_line_error(tmp_path):
    # metres expected; 25 (mm) would scale every distance by 1000: refused before any work
    proc = run(
        ["left=a*.png", "right=b*.png", *BOARD[:2], "board.square=25", "output=o.yml"], tmp_path
    )
    assert_one_line_error(proc, r"board\.square = 25 m is over 0\.5 m .*millimetres\?")
    charuco = ["board.kind=charuco", "board.columns=4", "board.rows=5", "board.square=54"]
    proc = run(["left=a*.png", "right=b*.png", *charuco, "output=o.yml"], tmp_path)
    assert_one_line_error(proc, r"board\.square = 54 m is over 0\.5 m .*millimetres\?")
    board_file = tmp_path / "charuco.toml"
    board_file.write_text(
        'columns = 4\nrows = 5\ndictionary = "DICT_4X4_1000"\nsquare_size_override_cm = 540\n'
    )
    proc = run(
        ["left=a*.png", "right=b*.png", f"board.file={board_file}", "output=o.yml"], tmp_path
    )
    assert_one_line_error(proc, r"charuco\.toml: .*5\.4 m is over 0\.5 m .*millimetres\?")


def test_charuco_board_options_are_checked(tmp_path):
    board_file = tmp_path / "charuco.toml"
    board_file.write_text("columns = 4\nrows = 5\nsquare_size_override_cm = 5.4\n")
    proc = run(
        ["left=a*.png", "right=b*.png", f"board.file={board_file}", "board.columns=4", "output=o.yml"],
        tmp_path,
    )  # fmt: skip
    assert_one_line_error(proc, r"board\.file sets the whole board; drop board\.columns")
    proc = run(
        [
            "left=a*.png",
            "right=b*.png",
            "board.kind=charuco",
            "board.columns=4",
            "board.rows=5",
            "output=o.yml",
        ],
        tmp_path,
    )
    assert_one_line_error(proc, r"missing required key board\.square \(board\.kind=charuco")
    proc = run(
        ["left=a*.png", "right=b*.png", "board.kind=charuko", *BOARD, "output=o.yml"], tmp_path
    )
    assert_one_line_error(proc, r"board\.kind: unknown board 'charuko'")
    proc = run(
        ["left=a*.png", "right=b*.png", *BOARD, "intrinsics_cameras=[0,1]", "output=o.yml"], tmp_path
    )  # fmt: skip
    assert_one_line_error(proc, r"intrinsics_cameras is given without intrinsics=PATH")


def test_charuco_end_to_end_on_rendered_views(tmp_path):
    from .test_charuco_stereo import SPEC, views

    left, right, camera, R, T = views()
    shots = tmp_path / "shots"
    shots.mkdir()
    for i, (a, b) in enumerate(zip(left, right)):
        assert cv2.imwrite(str(shots / f"left{i:02d}.png"), a)
        assert cv2.imwrite(str(shots / f"right{i:02d}.png"), b)
    given = tmp_path / "given.yml"
    from cuetrack.geometry.rig import Rig
    from cuetrack.io.calibration import write_calibration

    write_calibration(given, Rig.stereo(camera, camera, np.eye(3), np.array([-1.0, 0, 0])))
    board = [
        "board.kind=charuco",
        f"board.columns={SPEC.columns}",
        f"board.rows={SPEC.rows}",
        f"board.square={SPEC.square}",
        f"board.marker={SPEC.marker}",
        f"board.dictionary={SPEC.dictionary}",
    ]
    proc = run(
        ["left=shots/left*.png", "right=shots/right*.png", *board, f"intrinsics={given}",
         "output=out.yml"],
        tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "pairs: 8 used, 0 rejected" in proc.stdout
    assert proc.stdout.count("given (used):") == 2
    rig = read_calibration(tmp_path / "out.yml")
    np.testing.assert_array_equal(rig.cameras[0].K, camera.K)  # the given intrinsics, fixed
    assert np.linalg.norm(rig.T[1]) == pytest.approx(np.linalg.norm(T), rel=0.005)


def test_inputs_exclude_left_right_and_need_a_charuco_board(tmp_path):
    common = ["inputs=[a.mp4,b.mp4]", f"output={tmp_path / 'c.yml'}"]
    proc = run(["left=a.mp4", *common, "board.file=charuco.toml"], tmp_path)
    assert_one_line_error(proc, r"inputs=\[\.\.\.\] names every camera's views; drop left=")
    proc = run([*common, "board.columns=9", "board.rows=6", "board.square=0.025"], tmp_path)
    assert_one_line_error(proc, r"inputs=\[\.\.\.\] .* needs a ChArUco board")
