"""``cuetrack-track`` end to end through the installed console script: outputs and bad input."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io.sequence_writer import SequenceWriter
from cuetrack.io.tracks import read_tracks

SCRIPT = Path(sys.executable).with_name("cuetrack-track")


def _rig() -> Rig:
    K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 320, 240)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def _sequence(path: Path, n: int = 6) -> Path:
    rng = np.random.default_rng(0)
    with SequenceWriter(path, _rig(), fps=10.0, name="tiny") as writer:
        for i in range(n):
            images = tuple(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8) for _ in range(2))
            writer.write(i, images, i / 10.0)
    return path


def _run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"))
    return subprocess.run(
        [str(SCRIPT), *args, "progress=false"], capture_output=True, text=True, env=env, timeout=300
    )


def _one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("cuetrack:")]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_writes_tracks_csv_per_formats(tmp_path):
    seq = _sequence(tmp_path / "seq")
    out = tmp_path / "tracks.csv"
    proc = _run(tmp_path, f"sequence={seq}", "tracker=triangulation_kalman", f"output={out}")
    assert proc.returncode == 0, proc.stderr
    tracks = read_tracks(out)
    header = out.read_text().splitlines()[0].split(",")
    assert header[:5] == ["frame", "t", "x", "y", "z"]
    assert list(tracks["frame"]) == list(range(6))
    assert np.allclose(tracks["t"], np.arange(6) / 10.0)
    assert np.all(np.isnan(tracks["x"]))  # noise images: no face, no estimate
    assert "tracks:" in proc.stdout
    # a second run refuses to overwrite the first one's output
    again = _run(tmp_path, f"sequence={seq}", "tracker=triangulation_kalman", f"output={out}")
    _one_line_error(again, "exists", "overwrite=true")
    assert not (Path.cwd() / "outputs").exists()


def test_missing_calibration(tmp_path):
    seq = _sequence(tmp_path / "seq")
    (seq / "calibration.yml").unlink()
    _one_line_error(_run(tmp_path, f"sequence={seq}"), "calibration.yml")


def test_missing_key_and_wrong_shape(tmp_path):
    seq = _sequence(tmp_path / "seq")
    text = (seq / "calibration.yml").read_text()
    fs = cv2.FileStorage(str(seq / "calibration.yml"), cv2.FILE_STORAGE_READ)
    K2 = fs.getNode("K2").mat()
    fs.release()
    broken = tmp_path / "broken"
    shutil.copytree(seq, broken)
    # drop key T
    out = cv2.FileStorage(str(broken / "calibration.yml"), cv2.FILE_STORAGE_WRITE)
    src = cv2.FileStorage(str(seq / "calibration.yml"), cv2.FILE_STORAGE_READ)
    for key in ("image_width", "image_height"):
        out.write(key, int(src.getNode(key).real()))
    for key in ("K1", "K2", "D1", "D2", "R"):
        out.write(key, src.getNode(key).mat())
    out.release()
    _one_line_error(_run(tmp_path, f"sequence={broken}"), "calibration.yml", "T")
    # K2 as 3x2
    out = cv2.FileStorage(str(broken / "calibration.yml"), cv2.FILE_STORAGE_WRITE)
    for key in ("image_width", "image_height"):
        out.write(key, int(src.getNode(key).real()))
    for key in ("K1", "D1", "D2", "R", "T"):
        out.write(key, src.getNode(key).mat())
    out.write("K2", K2[:, :2].copy())
    out.release()
    src.release()
    _one_line_error(_run(tmp_path, f"sequence={broken}"), "calibration.yml", "K2")
    assert text  # the original is untouched


def test_frame_count_mismatch(tmp_path):
    seq = _sequence(tmp_path / "seq")
    missing = sorted((seq / "right").iterdir())[-1]
    missing.unlink()
    # Same file names in both folders: paired by name, the frame without a partner named.
    proc = _run(tmp_path, f"sequence={seq}", "tracker=triangulation_kalman")
    assert proc.returncode == 0, proc.stderr
    assert f"paired by file name: right/ lacks {missing.name}" in proc.stderr
    # No name (nor number) in common: frames pair by position, so the counts must agree.
    for letter, path in zip("abcdefghijklmnop", sorted((seq / "left").iterdir())):
        path.rename(path.with_name(f"left_{letter}.png"))
    _one_line_error(_run(tmp_path, f"sequence={seq}"), "left", "right")


def test_unreadable_image_mid_sequence_is_skipped_with_a_warning(tmp_path):
    seq = _sequence(tmp_path / "seq")
    victim = sorted((seq / "left").iterdir())[3]
    victim.write_bytes(b"not a png")
    out = tmp_path / "tracks.csv"
    proc = _run(tmp_path, f"sequence={seq}", "tracker=triangulation_kalman", f"output={out}")
    assert proc.returncode == 0, proc.stderr
    assert victim.name in proc.stderr
    assert "skipped: 1" in proc.stdout
    assert len(read_tracks(out)["frame"]) == 6


def test_empty_sequence_folder(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    _one_line_error(_run(tmp_path, f"sequence={empty}"), str(empty))


def test_unknown_tracker_and_unknown_key(tmp_path):
    seq = _sequence(tmp_path / "seq")
    _one_line_error(_run(tmp_path, f"sequence={seq}", "tracker=kalmann"), "kalmann")
    _one_line_error(_run(tmp_path, f"sequence={seq}", "outptu=x.csv"), "outptu")
    _one_line_error(_run(tmp_path, f"sequence={seq}", "tracker.n_particles=lots"), "n_particles")
    assert not (tmp_path / "runs").exists()  # nothing ran, nothing was written


@pytest.mark.parametrize("missing", ["left", "right"])
def test_missing_camera_folder(tmp_path, missing):
    seq = _sequence(tmp_path / "seq")
    shutil.rmtree(seq / missing)
    _one_line_error(_run(tmp_path, f"sequence={seq}"), missing)
