"""``cuetrack-track source=cameras`` end to end, with two video files standing in for cameras.

The files go through the same cv2.VideoCapture code as camera indices; a recording made with
``record=DIR`` must replay with ``sequence=DIR``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io.calibration import write_calibration
from cuetrack.io.sequence import SequenceFolder, check_sequence
from cuetrack.io.tracks import read_tracks
from cuetrack.sim import ensure_sequence

SCRIPT = Path(sys.executable).with_name("cuetrack-track")
WIDTH, HEIGHT, FPS = 320, 240, 20.0


def _videos(folder: Path, n_frames: int) -> tuple[Path, Path, Path]:
    """Two MJPG videos with a moving disc and their calibration.yml."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, colour in (("A", (0, 0, 255)), ("B", (0, 255, 0))):
        path = folder / f"{name}.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (WIDTH, HEIGHT))
        for k in range(n_frames):
            image = np.full((HEIGHT, WIDTH, 3), 50, np.uint8)
            cv2.circle(image, (40 + 5 * (k % 48), HEIGHT // 2), 30, colour, -1)
            writer.write(image)
        writer.release()
        paths.append(path)
    K = np.array([[300.0, 0, WIDTH / 2], [0, 300.0, HEIGHT / 2], [0, 0, 1]])
    camera = Camera(K, np.zeros(5), WIDTH, HEIGHT)
    calibration = folder / "calibration.yml"
    write_calibration(calibration, Rig.stereo(camera, camera, np.eye(3), np.array([-0.2, 0, 0])))
    return paths[0], paths[1], calibration


def _command(tmp_path: Path, *args: str) -> tuple[list[str], dict[str, str]]:
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"))
    return [str(SCRIPT), *args, "progress=false"], env


def _run(tmp_path: Path, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    command, env = _command(tmp_path, *args)
    return subprocess.run(command, capture_output=True, text=True, env=env, timeout=120, cwd=cwd)


def _live_args(a: Path, b: Path, calibration: Path, *more: str) -> list[str]:
    return [
        "source=cameras",
        f"source.devices=[{a},{b}]",
        f"source.calibration={calibration}",
        "tracker=triangulation_kalman",
        *more,
    ]


def test_live_run_writes_a_row_per_frame_and_records_a_replayable_sequence(tmp_path):
    a, b, calibration = _videos(tmp_path / "cams", n_frames=20)
    out, record = tmp_path / "tracks.csv", tmp_path / "session"
    proc = _run(
        tmp_path,
        *_live_args(
            a, b, calibration, f"output={out}", f"record={record}", "source.realtime=false"
        ),
    )
    assert proc.returncode == 0, proc.stderr
    assert "live: 20 frames delivered; dropped 0" in proc.stdout
    assert f"recorded: 20 frames in {record}" in proc.stdout
    tracks = read_tracks(out)
    assert list(tracks["frame"]) == list(range(20))
    np.testing.assert_allclose(tracks["t"], np.arange(20) / FPS)
    check_sequence(record)
    assert len(SequenceFolder(record)) == 20
    # the recording replays through the sequence path, frame for frame
    replayed = tmp_path / "replayed.csv"
    again = _run(
        tmp_path, f"sequence={record}", "tracker=triangulation_kalman", f"output={replayed}"
    )
    assert again.returncode == 0, again.stderr
    assert "live:" not in again.stdout
    replay = read_tracks(replayed)
    assert list(replay["frame"]) == list(range(20))
    np.testing.assert_allclose(replay["t"], tracks["t"])
    for column in ("x", "y", "z"):
        np.testing.assert_array_equal(replay[column], tracks[column])


def _scene_videos(folder: Path, n_frames: int, fps: float) -> tuple[Path, Path, Path]:
    """The first frames of the built-in walk scene (a rendered person) as two MJPG videos."""
    scene = SequenceFolder(ensure_sequence("walk", seed=0))
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "left.avi", folder / "right.avi"]
    camera = scene.rig.cameras[0]
    writers = [
        cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"MJPG"), fps, (camera.width, camera.height))
        for p in paths
    ]
    for frame, _ in zip(scene, range(n_frames)):
        for writer, image in zip(writers, frame.images):
            writer.write(image)
    for writer in writers:
        writer.release()
    calibration = folder / "calibration.yml"
    write_calibration(calibration, scene.rig)
    return paths[0], paths[1], calibration


def test_live_run_of_the_default_tracker_names_its_calibration_and_reports_latency(tmp_path):
    # The default config (particle filter, real time) on videos paced at 2 fps, so that the
    # tracker keeps up even on a loaded machine (a detection step of the full 640x480 images
    # took 1.5 s with 20 processes on 2 cores): no frame may be lost then, not even to the
    # first step's one-off costs (the warm-up pays them before the clock starts).
    n_frames = 12
    a, b, calibration = _scene_videos(tmp_path / "cams", n_frames, fps=2.0)
    proc = _run(
        tmp_path,
        "source=cameras",
        f"source.devices=[{a},{b}]",
        f"source.calibration={calibration}",
    )
    assert proc.returncode == 0, proc.stderr
    start = [ln for ln in proc.stderr.splitlines() if ln.startswith("cuetrack: calibration ")]
    assert len(start) == 1 and str(calibration) in start[0], proc.stderr
    assert "2 cameras (640x480), baseline " in start[0]
    assert f"live: {n_frames} frames delivered; dropped 0 " in proc.stdout, proc.stdout
    latency = next(ln for ln in proc.stdout.splitlines() if ln.startswith("latency"))
    assert f"over {n_frames} frames" in latency
    (summary_path,) = (tmp_path / "runs").glob("track/*/live.json")
    summary = json.loads(summary_path.read_text())
    assert summary["calibration"] == str(calibration)
    assert (summary["delivered_frames"], summary["dropped_frames"]) == (n_frames, 0)
    ms = summary["latency_ms"]
    assert 0 < ms["p50"] <= ms["p99"] <= ms["max"]
    assert summary["estimated_frames"] == n_frames


def test_ctrl_c_leaves_tracks_and_a_readable_recording(tmp_path):
    a, b, calibration = _videos(tmp_path / "cams", n_frames=400)  # 20 s at 20 fps
    out, record = tmp_path / "tracks.csv", tmp_path / "session"
    command, env = _command(
        tmp_path, *_live_args(a, b, calibration, f"output={out}", f"record={record}")
    )
    proc = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        deadline = time.monotonic() + 60
        # The recording goes to a temporary folder beside `record`, renamed when it ends.
        while not any(tmp_path.glob(f"{record.name}.partial-*/left/000005.png")):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    check_sequence(record)
    recorded = len(SequenceFolder(record))
    rows = len(read_tracks(out)["frame"])
    assert 6 <= recorded < 400
    # realtime (the default): one row per delivered frame, but the one being tracked at Ctrl-C
    line = next(ln for ln in stdout.splitlines() if ln.startswith("live:"))
    delivered = int(line.split()[1])
    assert delivered == recorded and delivered - rows in (0, 1), (line, rows)
    assert list(read_tracks(out)["frame"]) == list(range(rows))


def _one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("cuetrack:")]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_bad_live_inputs_are_one_line_errors(tmp_path):
    a, b, calibration = _videos(tmp_path / "cams", n_frames=3)
    _one_line_error(
        _run(
            tmp_path,
            "source=cameras",
            "source.devices=[97,98]",
            f"source.calibration={calibration}",
        ),
        "camera index 97",
        "does not open",
    )
    _one_line_error(
        _run(
            tmp_path,
            "source=cameras",
            f"source.devices=[{a},{b}]",
            f"source.calibration={tmp_path}/no.yml",
        ),
        "no.yml",
    )
    _one_line_error(_run(tmp_path, "source=webcam"), "source/webcam")
    # the calibration is required, never taken from the current folder
    (tmp_path / "calibration.yml").write_bytes(calibration.read_bytes())
    _one_line_error(
        _run(tmp_path, "source=cameras", f"source.devices=[{a},{b}]", cwd=tmp_path),
        "source.calibration is required",
    )
