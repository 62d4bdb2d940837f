"""Ctrl-C during ``cuetrack-track``: the rows written so far stay readable, and stderr says where.

Rows are written beside the output under a temporary name: with no earlier output the rows so
far are renamed into place at the interrupt; an earlier output is kept, and the new rows stay
under the ``.partial-`` name.
"""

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


def complete_rows(path: Path, *, partial_only: bool = False) -> int:
    """Lines ended by a newline, header included, of the run's partial file beside ``path``
    (``<name>.partial-XXXXXXXX``), else of ``path`` unless ``partial_only`` (0 if none exists)."""
    partials = sorted(path.parent.glob(f"{path.name}.partial-*"))
    for candidate in [*partials, *([] if partial_only else [path])]:
        try:
            return candidate.read_text().count("\n")
        except FileNotFoundError:  # renamed into place meanwhile
            continue
    return 0


def interrupt_after_first_row(args: list[str], tmp_path: Path, out: Path, partial_only: bool):  # type: ignore[no-untyped-def]
    """Run ``cuetrack-track args``, Ctrl-C once the run wrote a row: (proc, stdout, stderr)."""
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
        while complete_rows(out, partial_only=partial_only) < 2:  # the header and a first row
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no row written in 120 s"
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)  # what Ctrl-C in a terminal sends
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc, stdout, stderr


def partial_of(out: Path) -> Path:
    """The run's temporary file beside ``out`` (``tracks.csv.partial-XXXXXXXX``), or a name that
    does not exist yet."""
    found = sorted(out.parent.glob(f"{out.name}.partial-*"))
    return found[0] if found else out.with_name(f"{out.name}.partial-none")


def test_ctrl_c_keeps_an_earlier_output_and_says_where_the_new_rows_are(tmp_path):
    sequence = long_sequence(tmp_path / "long")
    out = tmp_path / "tracks.csv"
    out.write_text("frame,t,x,y,z\n0,0.0,1.0,2.0,3.0\n")  # an earlier, complete run
    args = [
        f"sequence={sequence}",
        "tracker=triangulation_kalman",
        f"output={out}",
        "overwrite=true",
    ]

    proc, _, stderr = interrupt_after_first_row(args, tmp_path, out, partial_only=True)
    assert proc.returncode == 130, stderr
    assert out.read_text() == "frame,t,x,y,z\n0,0.0,1.0,2.0,3.0\n"  # not replaced by a part
    partial = partial_of(out)
    n_rows = len(read_tracks(partial)["frame"])
    messages = [ln for ln in stderr.splitlines() if ln.startswith("cuetrack:")]
    assert messages == [
        f"cuetrack: interrupted; the {n_rows} rows so far are in {partial}; {out} untouched"
    ]


def test_ctrl_c_leaves_the_rows_so_far_readable_and_says_where(tmp_path):
    sequence = long_sequence(tmp_path / "long")
    out = tmp_path / "tracks.csv"
    args = [f"sequence={sequence}", "tracker=triangulation_kalman", f"output={out}"]
    proc, stdout, stderr = interrupt_after_first_row(args, tmp_path, out, partial_only=False)

    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr, stderr
    messages = [ln for ln in stderr.splitlines() if ln.startswith("cuetrack:")]
    assert len(messages) == 1, stderr
    tracks = read_tracks(out)
    n_rows = len(tracks["frame"])
    assert 1 <= n_rows < N_FRAMES
    assert messages[0] == f"cuetrack: interrupted; the {n_rows} rows so far are in {out}"
    assert list(tracks["frame"]) == list(range(n_rows))
    assert out.read_text().endswith("\n")  # the last row is complete
    assert "frames: " in stdout  # the summary of what was done
