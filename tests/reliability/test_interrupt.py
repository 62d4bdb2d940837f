"""Ctrl-C during ``cuetrack-track``: the rows written so far stay readable under a name that says
they are partial (``tracks.csv.partial-XXXXXXXX``), and stderr says where."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from cuetrack.io.timestamps import write_timestamps
from cuetrack.io.tracks import read_tracks

from .conftest import command, environment, write_face_sequence

N_FRAMES = 600  # far more than a run gets through before the interrupt


def long_sequence(path: Path) -> Path:
    """``N_FRAMES`` frames: 10 real face frames, repeated by symbolic links (cheap to build)."""
    write_face_sequence(path, n_frames=10)
    (path / "groundtruth.csv").unlink()
    for camera in ("left", "right"):
        for i in range(10, N_FRAMES):
            os.symlink(path / camera / f"{i % 10:06d}.png", path / camera / f"{i:06d}.png")
    write_timestamps(path / "timestamps.csv", np.arange(N_FRAMES) / 10.0)
    return path


def complete_rows(out: Path) -> int:
    """Lines ended by a newline, header included, of the run's partial file beside ``out`` (0
    if it does not exist yet)."""
    try:
        (partial,) = out.parent.glob(f"{out.name}.partial-*")
        return partial.read_text().count("\n")
    except (ValueError, FileNotFoundError):
        return 0


def test_ctrl_c_leaves_the_rows_so_far_readable_and_says_where(tmp_path):
    sequence = long_sequence(tmp_path / "long")
    out = tmp_path / "tracks.csv"
    args = [f"sequence={sequence}", "tracker=triangulation_kalman", f"output={out}"]
    proc = subprocess.Popen(
        command("cuetrack-track", *args),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=environment(tmp_path / "runs"),
        cwd=tmp_path,
    )
    try:
        deadline = time.monotonic() + 120
        while complete_rows(out) < 2:  # the header and a first row
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no row written in 120 s"
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)  # what Ctrl-C in a terminal sends
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr, stderr
    messages = [ln for ln in stderr.splitlines() if ln.startswith("cuetrack:")]
    assert len(messages) == 1, stderr
    assert not out.exists()  # an interrupted run is never taken for a complete one
    (partial,) = tmp_path.glob("tracks.csv.partial-*")
    tracks = read_tracks(partial)
    n_rows = len(tracks["frame"])
    assert 1 <= n_rows < N_FRAMES
    assert messages[0] == (
        f"cuetrack: interrupted; the {n_rows} rows so far are in {partial}; {out} not written"
    )
    assert list(tracks["frame"]) == list(range(n_rows))
    assert partial.read_text().endswith("\n")  # the last row is complete
    assert "frames: " in stdout  # the summary of what was done
