"""caliscope: camera_array.toml -> Rig, the calibration loader plugin, and the importer on a small
generated session (real TOML, CSV and MJPG videos in tmp_path)."""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.cli.import_cmd import main as import_main
from cuetrack.config.rigs import load_rig
from cuetrack.errors import DataError
from cuetrack.io.calibration import read_calibration
from cuetrack.io.caliscope import caliscope_rig, import_caliscope, read_camera_array
from cuetrack.io.sequence import SequenceFolder
from cuetrack.plugin_host.host import PluginHost

WIDTH, HEIGHT = 64, 48
CAM_IDS = (0, 1, 3)
SYNCS = {0: list(range(5, 15)), 1: [s for s in range(5, 15) if s != 8], 3: list(range(7, 12))}


def rotation(seed: int) -> np.ndarray:
    return cv2.Rodrigues(np.random.default_rng(seed).normal(size=3))[0]


def toml_camera(cam_id: int, extrinsics: bool = True) -> str:
    K = [[70.0 + cam_id, 0.0, 32.0], [0.0, 71.0, 24.0], [0.0, 0.0, 1.0]]
    lines = [
        f"[cameras.{cam_id}]",
        f"cam_id = {cam_id}",
        "rotation_count = 0",
        f"size = [{WIDTH}, {HEIGHT}]",
        f"matrix = {K}",
        f"distortions = {[0.01 * cam_id, -0.001, 0.0, 0.0, 0.0]}",
    ]
    if extrinsics:
        lines += [
            f"translation = {[0.1 * cam_id, -0.05, 0.7 + 0.1 * cam_id]}",
            f"rotation = {rotation(cam_id).tolist()}",
        ]
    return "\n".join(lines) + "\n"


def level(cam_id: int, position: int) -> int:
    """Grey level of video frame ``position`` of camera ``cam_id`` (identifies the frame)."""
    return 20 + 10 * position + 2 * cam_id


def make_session(root: Path) -> Path:
    session = root / "session"
    videos = session / "calibration" / "extrinsic"
    videos.mkdir(parents=True)
    (session / "camera_array.toml").write_text("\n".join(toml_camera(c) for c in CAM_IDS))
    rows = ["sync_index,cam_id,frame_index,frame_time"]
    for cam, syncs in SYNCS.items():
        for sync in syncs:
            rows.append(f"{sync},{cam},{sync},{100.0 + sync / 6.0 + 0.001 * cam}")
        writer = cv2.VideoWriter(
            str(videos / f"cam_{cam}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 6.0, (WIDTH, HEIGHT)
        )
        for position in range(len(syncs)):
            writer.write(np.full((HEIGHT, WIDTH, 3), level(cam, position), np.uint8))
        writer.release()
    (videos / "timestamps.csv").write_text("\n".join(rows) + "\n")
    return session


@pytest.fixture
def session(tmp_path) -> Path:
    return make_session(tmp_path)


# --- calibration ------------------------------------------------------------------------------


def test_rig_follows_the_pair_convention(session, rng):
    rig = caliscope_rig(session, [3, 1, 0])
    world = rng.normal(size=(20, 3))
    table = read_camera_array(session)
    in_first = world @ table[3].rotation.T + table[3].translation
    for index, cam in enumerate([3, 1, 0]):
        direct = world @ table[cam].rotation.T + table[cam].translation  # x_cam = R X + t
        np.testing.assert_allclose(rig.to_camera(in_first, index), direct, atol=1e-12)
    np.testing.assert_array_equal(rig.R[0], np.eye(3))
    assert rig.cameras[1].K[0, 0] == 71.0 and rig.cameras[0].D[0] == pytest.approx(0.03)


def test_default_cameras_are_all_not_ignored(session):
    text = (
        (session / "camera_array.toml")
        .read_text()
        .replace("cam_id = 1\n", "cam_id = 1\nignore = true\n")
    )
    (session / "camera_array.toml").write_text(text)
    rig = caliscope_rig(session)
    assert rig.n_cameras == 2 and rig.cameras[1].K[0, 0] == 73.0


def test_rodrigues_rotation_of_older_versions(tmp_path):
    text = toml_camera(0).replace(
        f"rotation = {rotation(0).tolist()}",
        f"rotation = {cv2.Rodrigues(rotation(0))[0].ravel().tolist()}",
    )
    (tmp_path / "camera_array.toml").write_text(text + toml_camera(1))
    rig = caliscope_rig(tmp_path / "camera_array.toml", [1, 0])
    np.testing.assert_allclose(rig.R[1], rotation(0) @ rotation(1).T, atol=1e-9)


def test_unknown_camera_lists_the_available_ones(session):
    with pytest.raises(
        DataError, match=r"camera_array.toml: unknown camera id 2; available ids: 0, 1, 3$"
    ):
        caliscope_rig(session, [0, 2])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("matrix = ", "matrixx = ", 1), "missing key 'cameras.0.matrix'"),
        (
            lambda t: t.replace("size = [64, 48]", "size = [64]", 1),
            r"key 'cameras.0.size' must be 2, got 1",
        ),
        (
            lambda t: t.replace("size = [64, 48]", "size = [64, -48]", 1),
            "key 'cameras.0.size' must be two positive integers",
        ),
        (
            lambda t: t.replace("distortions = [0.0", "distortions = [nan", 1),
            "key 'cameras.0.distortions' contains NaN",
        ),
        (
            lambda t: t.replace("[[70.0, 0.0, 32.0]", "[[70.0, 0.0]", 1),
            "key 'cameras.0.matrix' must be",
        ),
        (lambda t: t.replace("[cameras.0]", "[cameras.0", 1), "cannot be parsed as TOML"),
        (lambda t: "title = 'no cameras'\n", r"has no \[cameras.N\] tables"),
    ],
)
def test_camera_array_errors(session, edit, message):
    path = session / "camera_array.toml"
    path.write_text(edit(path.read_text()))
    with pytest.raises(DataError, match=f"camera_array.toml: {message}") as err:
        caliscope_rig(session, [0, 1])
    assert "\n" not in str(err.value)


def test_camera_without_extrinsics(tmp_path):
    (tmp_path / "camera_array.toml").write_text(toml_camera(0) + toml_camera(1, extrinsics=False))
    with pytest.raises(DataError, match=r"camera 1 has no extrinsics"):
        caliscope_rig(tmp_path, [0, 1])


def test_loader_plugin_through_load_rig(session):
    from cuetrack_plugins.caliscope import plugin

    registry = PluginHost(load_entry_points=False, extra=[("caliscope", plugin)]).registry
    for path in (session, session / "camera_array.toml"):
        rig = load_rig(path, cameras=[1, 3], registry=registry)
        np.testing.assert_allclose(rig.R, caliscope_rig(session, [1, 3]).R)
    other = session / "cams.toml"
    other.write_text((session / "camera_array.toml").read_text())
    assert load_rig(other, registry=registry).n_cameras == 3
    with pytest.raises(DataError, match="unknown camera id 7; available ids: 0, 1, 3"):
        load_rig(session, cameras=[7], registry=registry)


# --- import -----------------------------------------------------------------------------------


def test_import_pairs_frames_by_sync_index(session, tmp_path):
    result = import_caliscope(session, [0, 1], tmp_path / "seq")
    expected_syncs = [s for s in range(5, 15) if s != 8]
    assert result.sync_indices.tolist() == expected_syncs and result.n_frames == 9
    source = SequenceFolder(tmp_path / "seq")
    assert len(source) == 9 and source.fps == pytest.approx(6.0)
    np.testing.assert_allclose(source.timestamps, (np.array(expected_syncs) - 5) / 6.0, atol=1e-9)
    frames = list(source)
    for frame, sync in zip(frames, expected_syncs):
        left_pos, right_pos = SYNCS[0].index(sync), SYNCS[1].index(sync)
        assert abs(frame.images[0].mean() - level(0, left_pos)) < 3
        assert abs(frame.images[1].mean() - level(1, right_pos)) < 3
    rig = read_calibration(tmp_path / "seq" / "calibration.yml")
    np.testing.assert_allclose(rig.R[1], caliscope_rig(session, [0, 1]).R[1], atol=1e-15)
    assert "camera 0 (left), camera 1 (right), sync_index 5..14" in source.description


def test_import_every_and_max_frames(session, tmp_path):
    result = import_caliscope(session, [3, 0], tmp_path / "seq", every=2, max_frames=2)
    assert result.sync_indices.tolist() == [7, 9]
    frames = list(SequenceFolder(tmp_path / "seq"))
    assert abs(frames[1].images[0].mean() - level(3, 2)) < 3  # sync 9 is camera 3's 3rd frame
    assert abs(frames[1].images[1].mean() - level(0, 4)) < 3


def test_import_validates_before_writing(session, tmp_path):
    video = session / "calibration" / "extrinsic" / "cam_1.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 6.0, (32, 24))
    for _ in range(9):
        writer.write(np.zeros((24, 32, 3), np.uint8))
    writer.release()
    with pytest.raises(
        DataError, match="cam_1.avi: frames are 32x24 but camera_array.toml says 64x48"
    ):
        import_caliscope(session, [0, 1], tmp_path / "seq")
    assert not (tmp_path / "seq").exists()


def test_import_refuses_a_non_empty_output(session, tmp_path):
    (tmp_path / "seq").mkdir()
    (tmp_path / "seq" / "x").write_text("")
    with pytest.raises(DataError, match="seq: output folder exists and is not empty"):
        import_caliscope(session, [0, 1], tmp_path / "seq")


def test_import_timestamps_errors(session, tmp_path):
    stamps = session / "calibration" / "extrinsic" / "timestamps.csv"
    stamps.write_text(stamps.read_text() + "5,0,5,1.0\n")
    with pytest.raises(
        DataError, match=r"timestamps.csv: line \d+: camera 0 has sync_index 5 twice"
    ):
        import_caliscope(session, [0, 1], tmp_path / "seq")


def test_import_without_videos(tmp_path):
    (tmp_path / "camera_array.toml").write_text(toml_camera(0) + toml_camera(1))
    with pytest.raises(DataError, match="no videos: expected cam_N.mp4 and timestamps.csv"):
        import_caliscope(tmp_path, [0, 1], tmp_path / "seq")


# --- command line -----------------------------------------------------------------------------


def test_cli_imports_and_says_what_it_wrote(session, tmp_path, capsys):
    out = tmp_path / "seq"
    assert import_main(["caliscope", str(session), "cams=[1,0]", f"out={out}", "max_frames=3"]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}: 3 frames of cameras 1 (left) and 0 (right)" in printed
    assert len(SequenceFolder(out)) == 3


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["caliscope", "S"], "missing out=DIR"),
        (["kinect", "S", "out=x"], "unknown format 'kinect'; known formats: caliscope"),
        (["caliscope", "S", "out=x", "cams=[0,a]"], r"cams=\[0,a\]: expected a list of integers"),
        (["caliscope", "S", "out=x", "cams=[0,1,2]"], "expected two camera ids"),
        (["caliscope", "S", "out=x", "speed=3"], "unknown argument 'speed'"),
        (["caliscope", "S", "out=x", "every=two"], "every=two: expected an integer"),
        (["caliscope", "S", "out=x", "overwrite=maybe"], "overwrite=maybe: expected true or false"),
        (
            ["caliscope", "{session}", "out=x", "cams=[0,9]"],
            "unknown camera id 9; available ids: 0, 1, 3",
        ),
        (["caliscope", "{missing}", "out=x"], "caliscope session folder not found"),
    ],
)
def test_cli_errors_are_one_line_with_status_2(session, tmp_path, capsys, args, message):
    args = [a.format(session=session, missing=tmp_path / "nope") for a in args]
    assert import_main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuetrack: ") and err.count("\n") == 1
    assert re.search(message, err), err
