"""Runs killed with SIGKILL at a random moment never damage the earlier output.

Each command first writes a complete output, then is run again with ``overwrite=true`` and
killed (SIGKILL: no handler runs, as when the machine's OOM killer or ``kill -9`` strikes) at a
moment drawn from a seeded generator between its start and the end of a full run. Every time,
the earlier output must still be byte-identical and readable. What the killed run wrote is left
beside it under a ``.partial-`` name, and its lock (a killed process cannot remove it) must not
block the next run.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.io.sequence import check_sequence
from cuetrack.io.tracks import read_tracks

from .conftest import command, environment, write_noise_sequence

SEED = 18
N_FRAMES = 40  # enough frames that a good share of the kills lands while the output is written


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    """A tiny scene: 40 frames of noise (nothing to track: fast)."""
    return write_noise_sequence(tmp_path_factory.mktemp("kill") / "noise", n_frames=N_FRAMES)


def digest(path: Path) -> str:
    """SHA-256 of a file, or of a folder's relative names and file contents."""
    h = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for file in files:
        h.update(str(file.relative_to(path) if path.is_dir() else file.name).encode())
        h.update(file.read_bytes())
    return h.hexdigest()


def partials(out: Path) -> list[Path]:
    return sorted(out.parent.glob(f"{out.name}.partial-*"))


def timed_run(args: list[str], out: Path, cwd: Path) -> tuple[float, float]:
    """Run a command to completion: its wall time, and when its temporary output appeared (to
    spread the kill moments over the run, and over the writing)."""
    start = time.monotonic()
    proc = subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        env=environment(cwd / "runs"),
    )
    writing = None
    while proc.poll() is None:
        if writing is None and partials(out):
            writing = time.monotonic() - start
        time.sleep(0.01)
    full = time.monotonic() - start
    _, stderr = proc.communicate()  # a few lines: the pipe never fills while we poll
    assert proc.returncode == 0, stderr
    return full, full / 2 if writing is None else writing


def kill_at(args: list[str], cwd: Path, delay: float) -> int | None:
    """Start ``args``, SIGKILL it after ``delay`` seconds; its exit status (None if killed)."""
    proc = subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=cwd,
        env=environment(cwd / "runs"),
    )
    try:
        proc.wait(timeout=delay)
        return proc.returncode  # finished before the kill: a complete output replaced the old
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        return None


def kill_repeatedly(args: list[str], out: Path, cwd: Path, runs: int, check) -> list[int | None]:  # type: ignore[no-untyped-def]
    """Kill ``runs`` overwriting runs of ``args`` at random moments; after each the output at
    ``out`` is byte-identical to the first complete one and passes ``check``.

    Half the moments are drawn over the whole run (start-up included), half over the time it
    writes its output (from when its temporary file appeared in a full run).
    """
    # Two complete runs; the faster is the measure (the first may pay for cold caches).
    full, writing = min(timed_run(args, out, cwd), timed_run(args, out, cwd))
    before = digest(out)
    rng = np.random.default_rng(SEED)
    outcomes = []
    for k in range(runs):
        low = 0.2 if k % 2 == 0 else writing
        # Up to 0.8 of the first run's time: later runs may be faster (the machine is shared).
        high = max(0.8 * full, low + 0.1)
        outcomes.append(kill_at(args, cwd, float(rng.uniform(low, high))))
        assert digest(out) == before
        check(out)
    # Runs really were killed while writing: what they wrote is left under a .partial- name.
    assert partials(out), f"no run was killed while writing (exit statuses {outcomes})"
    return outcomes


def test_killed_track_runs_leave_the_previous_tracks_intact(scene, tmp_path):
    out = tmp_path / "tracks.csv"
    args = command(
        "cuetrack-track",
        f"sequence={scene}",
        "tracker=triangulation_kalman",
        f"output={out}",
        "overwrite=true",
    )

    def readable(path: Path) -> None:
        assert read_tracks(path)["frame"].tolist() == list(range(N_FRAMES))

    kill_repeatedly(args, out, tmp_path, 20, readable)
    for partial in partials(out):  # a killed run's rows: complete lines under a partial name
        assert partial.read_text().startswith("frame,t,x,y,z")
    # The lock left by a killed run does not block the next one.
    assert subprocess.run(args, env=environment(tmp_path / "runs"), cwd=tmp_path).returncode == 0


def test_killed_simulate_runs_leave_the_previous_sequence_intact(tmp_path):
    out = tmp_path / "walk"
    args = command(
        "cuetrack-simulate",
        "scenario=walk",
        "n_frames=30",
        "width=160",
        "height=120",
        f"out={out}",
        "overwrite=true",
    )
    kill_repeatedly(args, out, tmp_path, 5, check_sequence)


def test_killed_render_video_runs_leave_the_previous_video_intact(scene, tmp_path):
    tracks = tmp_path / "tracks.csv"
    subprocess.run(
        command(
            "cuetrack-track",
            f"sequence={scene}",
            "tracker=triangulation_kalman",
            f"output={tracks}",
        ),
        check=True,
        capture_output=True,
        env=environment(tmp_path / "runs"),
        cwd=tmp_path,
    )
    out = tmp_path / "clip.mp4"
    args = [
        *command("cuetrack-render-video", str(scene), str(tracks), f"out={out}"),
        "overwrite=true",
    ]

    def playable(path: Path) -> None:
        capture = cv2.VideoCapture(str(path))
        try:
            assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == N_FRAMES
            assert capture.read()[0]
        finally:
            capture.release()

    kill_repeatedly(args, out, tmp_path, 5, playable)
