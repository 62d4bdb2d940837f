"""Runs killed with SIGKILL at a random moment never damage the earlier output.

Each command first writes a complete output, then is run again with ``overwrite=true`` and
killed 20 times (SIGKILL: no handler runs, as when the machine's OOM killer or ``kill -9``
strikes) at moments drawn from a seeded generator over the whole run: start-up, writing, the
final rename and exit (see :func:`kill_repeatedly`). Every time, the earlier output must still
be byte-identical and readable. What a killed run wrote is left beside it under a ``.partial-``
name, and its lock (a killed process cannot remove it) must not block the next run. Inputs are
tiny (64x48 images, 24 frames) so that the 60 runs stay cheap.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.io.sequence import check_sequence
from cuetrack.io.tracks import read_tracks

from .conftest import command, environment, write_noise_sequence

SEED = 18
RUNS = 20  # killed runs of each command
N_FRAMES = 24  # enough frames that a run spends a while writing its output
SIZE = (64, 48)  # tiny images: a run is mostly start-up, and the kills land all over it


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    """A tiny scene: 24 frames of 64x48 noise (nothing to track: fast)."""
    return write_noise_sequence(
        tmp_path_factory.mktemp("kill") / "noise", n_frames=N_FRAMES, size=SIZE
    )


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


def start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        env=environment(cwd / "runs"),
    )


def wait_for_new_partial(proc: subprocess.Popen[str], out: Path, earlier: set[Path]) -> Path | None:
    """Wait until the run's own temporary output appears: its path (None if the run ended)."""
    while proc.poll() is None:
        new = set(partials(out)) - earlier
        if new:
            return new.pop()
        time.sleep(0.002)
    return None


@dataclass
class Timing:
    """The phases of a complete run, in seconds."""

    startup: float  # until its temporary output appears
    writing: float  # from then until it is renamed into place
    exit: float  # from then until the process has ended

    @property
    def total(self) -> float:
        return self.startup + self.writing + self.exit


def timed_run(args: list[str], out: Path, cwd: Path) -> Timing:
    """Run a command to completion, timing its phases."""
    begin = time.monotonic()
    proc = start(args, cwd)
    partial = wait_for_new_partial(proc, out, set(partials(out)))
    appeared = time.monotonic()
    while partial is not None and partial.exists() and proc.poll() is None:
        time.sleep(0.002)
    renamed = time.monotonic()
    _, stderr = proc.communicate()
    assert proc.returncode == 0, stderr
    assert partial is not None, "the run wrote no temporary output"
    return Timing(appeared - begin, renamed - appeared, time.monotonic() - renamed)


def kill_at(
    args: list[str],
    out: Path,
    cwd: Path,
    delay: float,
    from_writing: bool,
    signum: int = signal.SIGKILL,
) -> bool:
    """Start ``args`` and send it ``signum`` ``delay`` seconds after its start or,
    ``from_writing``, after its temporary output appeared. Whether it was killed (False: it had
    finished)."""
    proc = start(args, cwd)
    try:
        if from_writing:
            wait_for_new_partial(proc, out, set(partials(out)))
        proc.wait(timeout=delay)
        return False  # finished before the kill: a complete output replaced the old one
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signum)
        return True
    finally:
        proc.communicate()  # reaps it; a few lines of stderr at most


def kill_repeatedly(args: list[str], out: Path, cwd: Path, check) -> list[bool]:  # type: ignore[no-untyped-def]
    """Kill ``RUNS`` overwriting runs of ``args`` at random moments; after each the output at
    ``out`` is byte-identical to the first complete one and passes ``check``.

    The moments come from one seeded generator. Even runs: anywhere in a full run, from its
    start to its exit. Odd runs: from when the run's temporary output appears to a little past
    its rename into place, so that half the kills land while it writes or renames (a few tenths
    of a second, after seconds of start-up on a loaded machine).
    """
    # Two complete runs; the faster is the measure (the first may pay for cold caches).
    timing = min(timed_run(args, out, cwd), timed_run(args, out, cwd), key=lambda t: t.total)
    before = digest(out)
    check(out)
    rng = np.random.default_rng(SEED)
    killed = []
    for k in range(RUNS):
        from_writing = k % 2 == 1
        span = 1.2 * timing.writing if from_writing else timing.total
        killed.append(kill_at(args, out, cwd, float(rng.uniform(0.0, span)), from_writing))
        assert digest(out) == before, f"run {k} changed the earlier output"
        check(out)
    left = partials(out)
    print(f"{out.name}: {sum(killed)} of {RUNS} runs killed, {len(left)} killed while writing "
          f"(a .partial- output left); a full run: {timing.startup:.2f} s start-up, "
          f"{timing.writing:.2f} s writing, {timing.exit:.2f} s after the rename")  # fmt: skip
    # Runs really were killed while writing: what they wrote is left under a .partial- name
    # (about 7 of the 10 odd runs; the writing of a later run may be shorter than measured).
    assert len(left) >= 3, f"too few runs were killed while writing ({len(left)})"
    return killed


def track_command(scene: Path, out: Path) -> list[str]:
    return command(
        "cuetrack-track",
        f"sequence={scene}",
        "tracker=triangulation_kalman",
        f"output={out}",
        "overwrite=true",
    )


def readable(path: Path) -> None:
    assert read_tracks(path)["frame"].tolist() == list(range(N_FRAMES))


def test_killed_track_runs_leave_the_previous_tracks_intact(scene, tmp_path):
    out = tmp_path / "tracks.csv"
    args = track_command(scene, out)
    kill_repeatedly(args, out, tmp_path, readable)
    for partial in partials(out):  # a killed run's rows: complete lines under a partial name
        assert partial.read_text().startswith("frame,t,x,y,z")
    # The lock left by a killed run does not block the next one.
    assert subprocess.run(args, env=environment(tmp_path / "runs"), cwd=tmp_path).returncode == 0


def test_terminated_track_runs_leave_the_previous_tracks_intact(scene, tmp_path):
    """SIGTERM (what ``kill``, systemd and a cluster's scheduler send first) while writing."""
    out = tmp_path / "tracks.csv"
    args = track_command(scene, out)
    writing = timed_run(args, out, tmp_path).writing
    before = digest(out)
    rng = np.random.default_rng(SEED + 1)
    for _ in range(3):
        kill_at(args, out, tmp_path, float(rng.uniform(0.0, writing)), True, signal.SIGTERM)
        assert digest(out) == before
        readable(out)
    assert partials(out), "no run was terminated while writing"


def test_killed_simulate_runs_leave_the_previous_sequence_intact(tmp_path):
    out = tmp_path / "walk"
    args = command(
        "cuetrack-simulate",
        "scenario=walk",
        f"n_frames={N_FRAMES}",
        f"width={SIZE[0]}",
        f"height={SIZE[1]}",
        f"out={out}",
        "overwrite=true",
    )
    kill_repeatedly(args, out, tmp_path, check_sequence)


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

    kill_repeatedly(args, out, tmp_path, playable)
