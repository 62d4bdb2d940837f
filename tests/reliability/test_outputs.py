"""Outputs never replace inputs, never appear half-written, and one output has one writer.

Through the installed commands: an output pointed at (or into) an input is refused with one
line before anything is written; a second run on an output another run is writing refuses; an
interrupted run keeps the earlier output and says where its own rows are.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import subprocess
import time
from pathlib import Path

import numpy as np

from cuetrack.io.tracks import read_tracks

from .conftest import command, copy_sequence, environment
from .test_interrupt import complete_rows, long_sequence


def tree_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for file in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(str(file.relative_to(folder)).encode())
        h.update(file.read_bytes())
    return h.hexdigest()


def test_record_into_the_sequence_being_read_is_refused(cli, face_sequence, tmp_path):
    sequence = copy_sequence(face_sequence, tmp_path / "seq")
    before = tree_digest(sequence)
    run = cli(
        "cuetrack-track",
        f"sequence={sequence}",
        f"record={sequence}",
        "overwrite=true",
        "tracker=triangulation_kalman",
    )
    run.one_line_error(f"{sequence}: record= is the input {sequence}", "choose another record=")
    assert tree_digest(sequence) == before


def test_record_into_a_folder_inside_the_sequence_is_refused(cli, face_sequence, tmp_path):
    sequence = copy_sequence(face_sequence, tmp_path / "seq")
    run = cli("cuetrack-track", f"sequence={sequence}", f"record={sequence}/left", "overwrite=true")
    run.one_line_error("record= lies inside the input")
    assert len(list((sequence / "left").iterdir())) == 8


def test_output_over_the_ground_truth_is_refused(cli, face_sequence, tmp_path):
    sequence = copy_sequence(face_sequence, tmp_path / "seq")
    truth = (sequence / "groundtruth.csv").read_bytes()
    run = cli(
        "cuetrack-track",
        f"sequence={sequence}",
        f"output={sequence}/groundtruth.csv",
        "overwrite=true",
        "tracker=triangulation_kalman",
    )
    run.one_line_error("groundtruth.csv: output= lies inside the input", "choose another output=")
    assert (sequence / "groundtruth.csv").read_bytes() == truth


def test_render_video_over_its_tracks_is_refused(cli, noise_sequence, tmp_path):
    tracks = tmp_path / "tracks.csv"
    tracks.write_text("frame,t,x,y,z\n0,0.0,,,\n")
    run = cli(
        "cuetrack-render-video", str(noise_sequence), str(tracks), f"out={tracks}", "overwrite=true"
    )
    run.one_line_error("out= is the input", str(tracks))
    assert tracks.read_text() == "frame,t,x,y,z\n0,0.0,,,\n"


def write_uci(path: Path) -> Path:
    """A small file in the UCI Skin Segmentation format: ``B G R label`` (1 = skin)."""
    rng = np.random.default_rng(3)
    skin = np.column_stack(
        [rng.integers(60, 120, 200), rng.integers(90, 150, 200), rng.integers(150, 230, 200)]
    )
    other = rng.integers(0, 256, (200, 3))
    lines = [f"{b}\t{g}\t{r}\t1" for b, g, r in skin] + [f"{b}\t{g}\t{r}\t2" for b, g, r in other]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_train_skin_never_overwrites_an_input_or_an_unasked_model(cli, tmp_path):
    uci = write_uci(tmp_path / "skin.txt")
    text = uci.read_text()
    cli("cuetrack-train-skin", "--uci", str(uci), "--out", str(uci)).one_line_error(
        "--out is the input"
    )
    assert uci.read_text() == text
    model = tmp_path / "skin.npz"
    first = cli("cuetrack-train-skin", "--uci", str(uci), "--out", str(model))
    assert first.returncode == 0, first.stderr
    saved = model.read_bytes()
    again = cli("cuetrack-train-skin", "--uci", str(uci), "--out", str(model), "--bins-h", "10")
    again.one_line_error("--out exists", "--overwrite")
    assert model.read_bytes() == saved
    replaced = cli(
        "cuetrack-train-skin",
        "--uci",
        str(uci),
        "--out",
        str(model),
        "--bins-h",
        "10",
        "--overwrite",
    )
    assert replaced.returncode == 0, replaced.stderr
    assert model.read_bytes() != saved
    assert [p.name for p in tmp_path.iterdir() if ".partial-" in p.name] == []


def test_a_second_run_on_the_same_output_refuses(tmp_path):
    sequence = long_sequence(tmp_path / "long")
    out = tmp_path / "tracks.csv"
    out.write_text("frame,t,x,y,z\n0,0.0,1.0,2.0,3.0\n")  # an earlier run's results
    args = [
        f"sequence={sequence}",
        "tracker=triangulation_kalman",
        f"output={out}",
        "overwrite=true",
    ]
    env = environment(tmp_path / "runs")
    first = subprocess.Popen(
        command("cuetrack-track", *args), stderr=subprocess.DEVNULL, env=env, cwd=tmp_path
    )
    try:
        deadline = time.monotonic() + 120
        while complete_rows(out, partial_only=True) < 2:  # the first run is writing its rows
            assert first.poll() is None
            assert time.monotonic() < deadline, "no row written in 120 s"
            time.sleep(0.05)
        second = subprocess.run(
            command("cuetrack-track", *args), capture_output=True, text=True, env=env, cwd=tmp_path
        )
    finally:
        first.kill()
        first.wait()
    assert second.returncode == 2, second.stderr
    assert "Traceback" not in second.stderr
    lines = [ln for ln in second.stderr.splitlines() if ln.startswith("cuetrack:")]
    assert lines == [
        f"cuetrack: {out}: another cuetrack run is writing this output (lock .tracks.csv.lock); "
        f"wait for it to finish or choose another output"
    ]
    assert read_tracks(out)["x"].tolist() == [1.0]  # both runs left the earlier file alone


def test_a_lock_file_left_by_a_dead_run_does_not_block(cli, noise_sequence, tmp_path):
    out = tmp_path / "tracks.csv"
    (tmp_path / ".tracks.csv.lock").write_text("")  # a killed run cannot remove its lock file
    run = cli(
        "cuetrack-track",
        f"sequence={noise_sequence}",
        f"output={out}",
        "tracker=triangulation_kalman",
    )
    assert run.returncode == 0, run.stderr
    assert not (tmp_path / ".tracks.csv.lock").exists()  # released and removed on exit


def test_a_held_lock_on_a_simulated_sequence_refuses(cli, tmp_path):
    out = tmp_path / "walk"
    fd = os.open(tmp_path / ".walk.lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # as a running cuetrack-simulate holds it
        run = cli("cuetrack-simulate", "n_frames=2", "width=160", "height=120", f"out={out}")
    finally:
        os.close(fd)
    run.one_line_error("another cuetrack run is writing this output")
    assert not out.exists()


def test_overwrite_keeps_a_users_files_in_the_sequence_folder(cli, tmp_path):
    out = tmp_path / "walk"
    args = ("cuetrack-simulate", "n_frames=2", "width=160", "height=120", f"out={out}")
    assert cli(*args).returncode == 0
    (out / "notes.txt").write_text("my notes")
    run = cli(*args, "seed=1", "overwrite=true")
    assert run.returncode == 0, run.stderr
    assert (out / "notes.txt").read_text() == "my notes"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("walk")) == ["walk"]


def test_symbolic_links_planted_beside_an_output_are_never_followed(cli, noise_sequence, tmp_path):
    """Another user of a shared folder plants links at names a writer might use; the victim they
    point at is never written, and the output itself is a new file, never written through a link.
    """
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "tracks.csv"
    planted = ["tracks.csv.tmp", ".tracks.csv.tmp", "tracks.csv.partial", "tracks.csv.partial-0"]
    for name in planted:
        (tmp_path / name).symlink_to(victim)
    out.symlink_to(victim)  # even the output: overwrite=true replaces the link, not its target
    args = (f"sequence={noise_sequence}", f"output={out}", "tracker=triangulation_kalman")
    run = cli("cuetrack-track", *args, "overwrite=true")
    assert run.returncode == 0, run.stderr
    assert victim.read_text() == "precious"
    assert not out.is_symlink() and len(read_tracks(out)["frame"]) == 6
    assert all((tmp_path / name).is_symlink() for name in planted)

    # The lock's name is known in advance: a link there is refused (O_NOFOLLOW), not followed.
    (tmp_path / ".tracks.csv.lock").symlink_to(victim)
    before = out.read_bytes()
    run = cli("cuetrack-track", *args, "overwrite=true")
    run.one_line_error(str(out), "cannot be written", "symbolic links")
    assert victim.read_text() == "precious" and out.read_bytes() == before
