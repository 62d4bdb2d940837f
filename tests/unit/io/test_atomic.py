"""``cuetrack.io.atomic``: temporary names beside the target, renames, folder swaps, locks.

Real files in a temporary folder; the commands' side of the same guarantees is in
``tests/reliability`` (killed runs, planted links, two runs on one output).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from cuetrack.errors import DataError
from cuetrack.io import atomic
from cuetrack.io.atomic import (
    PARTIAL,
    atomic_path,
    atomic_write_text,
    commit,
    discard,
    output_lock,
    partial_file,
    partial_folder,
    refuse_input_overlap,
    replace_folder,
)


def umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_partial_file_is_new_beside_its_target_with_an_unpredictable_name(tmp_path):
    target = tmp_path / "run.rrd"
    first, second = partial_file(target, ".rrd"), partial_file(target, ".rrd")
    for partial in (first, second):
        assert partial.parent == tmp_path
        assert partial.name.startswith(f"run.rrd{PARTIAL}") and partial.suffix == ".rrd"
        assert partial.stat().st_size == 0
        assert stat.S_IMODE(partial.stat().st_mode) == 0o666 & ~umask()  # not mkstemp's 0600
    assert first != second  # two writers of one target never share a temporary file
    assert not target.exists()


def test_commit_replaces_only_when_asked(tmp_path):
    target = tmp_path / "tracks.csv"
    target.write_text("old")
    partial = partial_file(target)
    partial.write_text("new")
    with pytest.raises(DataError, match="exists; not overwritten"):
        commit(partial, target, overwrite=False)
    assert target.read_text() == "old" and partial.exists()
    assert commit(partial, target) == target
    assert target.read_text() == "new" and not partial.exists()


def test_atomic_path_keeps_the_target_when_the_writer_fails(tmp_path):
    target = tmp_path / "clip.mp4"
    target.write_text("earlier video")
    with pytest.raises(RuntimeError, match="encoder died"):
        with atomic_path(target) as partial:
            assert partial.suffix == ".mp4"  # libraries pick the format by the extension
            partial.write_text("half a video")
            raise RuntimeError("encoder died")
    assert target.read_text() == "earlier video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]


def test_a_link_at_the_target_is_replaced_not_written_through(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    target = tmp_path / "report.md"
    target.symlink_to(victim)
    atomic_write_text(target, "# report\n")
    assert victim.read_text() == "precious"
    assert not target.is_symlink() and target.read_text() == "# report\n"


def make_folder(path: Path, text: str) -> Path:
    path.mkdir()
    (path / "frame.txt").write_text(text)
    return path


@pytest.mark.parametrize("exchange", [True, False], ids=["exchange", "two-renames"])
def test_replace_folder_swaps_in_the_new_folder_and_deletes_the_old(
    tmp_path, monkeypatch, exchange
):
    if not exchange:  # a file system without RENAME_EXCHANGE
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    target = make_folder(tmp_path / "walk", "old")
    partial = partial_folder(target)
    (partial / "frame.txt").write_text("new")
    assert replace_folder(partial, target) == target
    assert (target / "frame.txt").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk"]  # no .old- or .partial- left


def test_the_exchange_swaps_two_folders_in_one_step(tmp_path):
    a, b = make_folder(tmp_path / "a", "a"), make_folder(tmp_path / "b", "b")
    if not atomic._exchange(a, b):
        pytest.skip("this file system has no renameat2(RENAME_EXCHANGE)")
    assert (a / "frame.txt").read_text() == "b" and (b / "frame.txt").read_text() == "a"


def test_replace_folder_into_a_new_place(tmp_path):
    partial = partial_folder(tmp_path / "walk")
    (partial / "frame.txt").write_text("new")
    replace_folder(partial, tmp_path / "walk")
    assert (tmp_path / "walk" / "frame.txt").read_text() == "new"


def test_a_second_lock_on_one_output_refuses_and_a_released_lock_is_removed(tmp_path):
    target = tmp_path / "tracks.csv"
    with output_lock(target) as lock:
        assert lock == tmp_path / ".tracks.csv.lock"
        with pytest.raises(DataError, match="another cuetrack run is writing this output"):
            with output_lock(target):
                pass
    assert not lock.exists()
    with output_lock(target):  # free again
        pass


def test_a_link_at_the_lock_name_is_refused_not_followed(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (tmp_path / ".tracks.csv.lock").symlink_to(victim)
    with pytest.raises(DataError, match="cannot be written"):
        with output_lock(tmp_path / "tracks.csv"):
            pass
    assert victim.read_text() == "precious"


def test_an_output_inside_or_holding_an_input_is_refused(tmp_path):
    sequence = make_folder(tmp_path / "seq", "frame")
    with pytest.raises(DataError, match="output= lies inside the input"):
        refuse_input_overlap(sequence / "groundtruth.csv", [sequence], "output=")
    with pytest.raises(DataError, match="record= is the input"):
        refuse_input_overlap(sequence, [None, sequence], "record=")
    with pytest.raises(DataError, match="out= holds the input"):
        refuse_input_overlap(tmp_path, [sequence / "frame.txt"], "out=")
    refuse_input_overlap(tmp_path / "elsewhere.csv", [sequence], "output=")  # fine


def test_discard_removes_files_and_folders_and_ignores_what_is_gone(tmp_path):
    folder = make_folder(tmp_path / "x.partial-abc", "half")
    file = partial_file(tmp_path / "y")
    discard(folder)
    discard(file)
    discard(file)
    discard(None)
    assert list(tmp_path.iterdir()) == []
