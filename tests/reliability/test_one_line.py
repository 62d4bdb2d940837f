"""Faults of the machine and slips of the hand: one ``cuetrack:`` line, never a traceback.

Disk full is a real full file system: a 256 KiB tmpfs mounted for the test (skipped where the
test may not mount one). Read-only is a tmpfs mounted read-only (root ignores file permissions,
a read-only mount it cannot).
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from cuetrack.interfaces import Estimate
from cuetrack.io.tracks import TracksWriter

from .conftest import BIN, Run, command, copy_sequence, environment
from .test_interrupt import long_sequence


def mount_tmpfs(folder: Path, options: str) -> None:
    folder.mkdir()
    proc = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True
    )
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")


@pytest.fixture
def full_disk(tmp_path) -> Iterator[Path]:
    """A folder on a 256 KiB file system with a few hundred bytes free."""
    folder = tmp_path / "full"
    mount_tmpfs(folder, "size=256k")
    try:
        with open(folder / "filler", "wb", buffering=0) as filler:  # unbuffered: close cannot fail
            try:
                while True:
                    filler.write(b"\0" * 4096)
            except OSError:
                pass
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.fixture
def read_only(tmp_path) -> Iterator[Path]:
    folder = tmp_path / "ro"
    mount_tmpfs(folder, "ro,size=64k")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


def test_disk_full_while_tracking_is_one_line(cli, noise_sequence, full_disk):
    out = full_disk / "tracks.csv"
    run = cli(
        "cuetrack-track",
        f"sequence={noise_sequence}",
        f"output={out}",
        "tracker=triangulation_kalman",
    )
    run.one_line_error(f"{out}: cannot be written: disk full (no space left on device)")
    assert not out.exists()


def test_disk_full_while_simulating_is_one_line(cli, full_disk):
    out = full_disk / "walk"
    run = cli("cuetrack-simulate", "n_frames=4", "width=160", "height=120", f"out={out}")
    run.one_line_error("cannot be written: disk full (no space left on device)")
    assert not out.exists()


def test_report_into_a_file_or_a_read_only_folder_is_one_line(cli, tmp_path, read_only):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    file = tmp_path / "a_file"
    file.write_text("x")
    cli("cuetrack-report", str(run_dir), f"out={file}").one_line_error(
        f"{file}: out= is a file, not a folder"
    )
    assert file.read_text() == "x"
    cli("cuetrack-report", str(run_dir), f"out={read_only / 'report'}").one_line_error(
        "cannot be written: read-only file system"
    )


def test_a_negative_seed_is_one_line(cli, noise_sequence):
    run = cli("cuetrack-track", f"sequence={noise_sequence}", "seed=-1")
    run.one_line_error("seed=-1: must be a non-negative integer")


def test_train_skin_out_a_folder_is_one_line(cli, tmp_path):
    uci = tmp_path / "skin.txt"
    uci.write_text("10\t20\t200\t1\n")
    (tmp_path / "models").mkdir()
    run = cli("cuetrack-train-skin", "--uci", str(uci), "--out", str(tmp_path / "models"))
    run.one_line_error("--out is a folder; give a file name such as skin.npz")


def test_a_non_ascii_path_says_how_to_quote_it_and_the_quoting_works(cli, noise_sequence, tmp_path):
    sequence = copy_sequence(noise_sequence, tmp_path / "é x")
    run = cli("cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman")
    run.one_line_error("must be quoted for Hydra", f"""'sequence="{sequence}"'""")
    quoted = cli("cuetrack-track", f'sequence="{sequence}"', "tracker=triangulation_kalman")
    assert quoted.returncode == 0, quoted.stderr


def interrupt_when(args: list[str], cwd: Path, ready) -> subprocess.CompletedProcess:  # type: ignore[no-untyped-def]
    """Run ``args``, send SIGINT (Ctrl-C) once ``ready()`` is true; the finished process."""
    proc = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=environment(cwd / "runs"), cwd=cwd,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 180
        while not ready():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "never ready"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(args, proc.returncode, stdout, stderr)


def test_ctrl_c_in_render_video_exits_130_with_a_message(tmp_path):
    sequence = long_sequence(tmp_path / "long")
    tracks = tmp_path / "tracks.csv"
    with TracksWriter(tracks) as writer:
        for k in range(600):
            writer.write(k, k / 10.0, Estimate.none())
    out = tmp_path / "clip.mp4"
    out.write_bytes(b"an earlier video")
    args = [
        *command("cuetrack-render-video", str(sequence), str(tracks), f"out={out}"),
        "overwrite=true",
    ]
    done = interrupt_when(args, tmp_path, lambda: any(tmp_path.glob("clip.mp4.partial-*")))
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr
    assert [ln for ln in done.stderr.splitlines() if ln.startswith("cuetrack:")] == [
        "cuetrack: interrupted; no video written (an earlier one at out= is untouched)"
    ]
    assert out.read_bytes() == b"an earlier video"
    assert not list(tmp_path.glob("clip.mp4.partial-*"))


def test_ctrl_c_in_import_exits_130_with_a_message(shared_data, tmp_path):
    out = tmp_path / "imported"
    args = command(
        "cuetrack-import", "caliscope", str(shared_data / "caliscope" / "charuco_calibration"),
        f"out={out}",
    )  # fmt: skip
    done = interrupt_when(
        args,
        tmp_path,
        lambda: any(p.glob("left/*.png") for p in tmp_path.glob("imported.partial-*")),
    )
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr
    lines = [ln for ln in done.stderr.splitlines() if ln.startswith("cuetrack:")]
    assert len(lines) == 1 and lines[0].startswith("cuetrack: interrupted; nothing imported")
    assert not out.exists()


@pytest.mark.parametrize(
    "name, args",
    [
        ("cuetrack-simulate", ["scenario=walk", "n_frames=2", "width=64", "height=48"]),
        ("cuetrack-eval", ["scenario=walk", "n_frames=2", "tracker=triangulation_kalman"]),
    ],
    ids=["simulate", "eval"],
)
def test_a_slurm_launcher_without_slurm_is_one_line(tmp_path, name, args):
    env = environment(tmp_path / "runs")
    env["PATH"] = str(BIN)  # the console scripts, and no sbatch or srun whatever the machine has
    proc = subprocess.run(
        command(name, "-m", "hydra/launcher=submitit_slurm", "seed=0,1", *args),
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    Run(proc.returncode, proc.stdout, proc.stderr).one_line_error(
        "hydra/launcher=submitit_slurm: Slurm's sbatch and srun not found on PATH",
        "hydra/launcher=submitit_local",
    )
    assert not (tmp_path / "runs").exists()  # refused before any job or folder
