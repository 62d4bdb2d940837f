"""SimulatedSource as a Source, camera faults, the scene cache and the cuetrack-simulate command."""

from __future__ import annotations

import gc
import os
import shutil
import subprocess
import sys
import weakref
from pathlib import Path

import numpy as np
import pytest

from cuetrack.interfaces import Frame, Source
from cuetrack.io.sequence import SequenceFolder, check_sequence
from cuetrack.sim import SimulatedSource, ensure_sequence
from cuetrack.sim.sequence import VISIBILITY_HEADER

TINY = {"width": 96, "height": 72}


def test_source_yields_frames_with_timestamps_and_truth():
    source = SimulatedSource("walk", seed=3, n_frames=4, fps=10.0, **TINY)
    assert isinstance(source, Source) and source.name == "walk" and source.fps == 10.0
    frames = list(source)
    assert [f.index for f in frames] == [0, 1, 2, 3]
    assert all(isinstance(f, Frame) for f in frames)
    assert [f.timestamp for f in frames] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert all(
        img.shape == (72, 96, 3) and img.dtype == np.uint8 for f in frames for img in f.images
    )
    truth = source.truth_at(2)
    assert truth.shape == (4,) and truth[3] == pytest.approx(0.1) and 1.5 < truth[2] < 4
    assert source.truth_at(4) is None and source.truth_at(-1) is None
    np.testing.assert_array_equal(source.groundtruth.at(2), truth)
    # Random access renders the same pixels as iteration (noise is keyed by frame, not order).
    np.testing.assert_array_equal(source.frame(2).images[1], frames[2].images[1])


def test_memory_stays_flat_over_a_long_run():
    """Nothing per frame is kept: every yielded image is freed once the caller drops it."""
    source = SimulatedSource("fast", seed=0, n_frames=10_000, **TINY)
    refs = []
    for frame in source:
        refs.extend(weakref.ref(image) for image in frame.images)
        if frame.index == 40:
            break
    del frame
    gc.collect()
    assert len(refs) == 82 and all(ref() is None for ref in refs)
    assert len(source) == 10_000


def test_loop_frames_streams_a_long_run_from_a_few_renders():
    source = SimulatedSource("walk", seed=0, n_frames=25, fps=10.0, loop_frames=4, **TINY)
    assert len(source) == 25 and "loop_frames=4" in repr(source)
    frames = list(source)
    assert [f.timestamp for f in frames] == pytest.approx(np.arange(25) / 10.0)
    assert frames[9].images[0] is frames[1].images[0]  # rendered once, delivered again
    np.testing.assert_array_equal(source.truth_table()[9], source.truth_table()[1])
    np.testing.assert_array_equal(source.truth_at(9), source.truth_at(1))
    assert len(source._looped) == 4
    plain = SimulatedSource("walk", seed=0, n_frames=4, fps=10.0, **TINY)
    np.testing.assert_array_equal(frames[3].images[1], plain.frame(3).images[1])
    with pytest.raises(ValueError, match="loop_frames"):
        SimulatedSource("walk", n_frames=3, loop_frames=5, **TINY)


def test_faults_black_frozen_missing():
    faults = [
        {"camera": 0, "kind": "black", "t0": 0.2, "t1": 0.4},
        {"camera": 1, "kind": "frozen", "t0": 0.3, "t1": 0.6},
        {"camera": 1, "kind": "missing", "t0": 0.6, "t1": 0.8},
    ]
    scenario = {
        "name": "faulty",
        "duration": 1.0,
        "faults": faults,
        "person": {"keyframes": [{"t": 0, "x": -0.3, "z": 2}, {"t": 1, "x": 0.5, "z": 2.5}]},
    }
    source = SimulatedSource(scenario, fps=10.0, **TINY)
    frames = list(source)
    assert frames[1].images[0].any() and frames[4].images[0].any()
    assert not frames[2].images[0].any() and not frames[3].images[0].any()
    np.testing.assert_array_equal(frames[3].images[1], frames[2].images[1])  # frozen at t0
    np.testing.assert_array_equal(frames[5].images[1], frames[2].images[1])
    assert frames[6].images[1] is None and frames[7].images[1] is None
    assert frames[8].images[1] is not None


def test_render_sequence_writes_missing_frames_as_unreadable_files(tmp_path):
    from cuetrack.sim import compose_config, render_sequence

    scenario = {
        "name": "drop",
        "duration": 0.5,
        "faults": [{"camera": 1, "kind": "missing", "t0": 0.1, "t1": 0.2}],
    }
    out = render_sequence(compose_config(scenario, fps=10.0, **TINY), tmp_path / "seq")
    assert (out / "right" / "000001.png").stat().st_size == 0
    with pytest.warns(UserWarning, match="000001.png"):
        frames = list(SequenceFolder(out))
    assert frames[1].images[1] is None and frames[1].images[0] is not None
    lines = (out / "visibility.csv").read_text().splitlines()
    assert lines[0] == VISIBILITY_HEADER and len(lines) == 6


def test_ensure_sequence_renders_once_and_keys_on_the_config(tmp_path):
    first = ensure_sequence("walk", seed=1, n_frames=2, cache_dir=tmp_path, **TINY)
    check_sequence(first)
    stamp = (first / "left" / "000000.png").stat().st_mtime_ns
    again = ensure_sequence("walk", seed=1, n_frames=2, cache_dir=tmp_path, **TINY)
    assert again == first and (again / "left" / "000000.png").stat().st_mtime_ns == stamp
    other = ensure_sequence(
        "walk", seed=1, n_frames=2, cache_dir=tmp_path, noise={"std": 0.0}, **TINY
    )
    assert other != first and other.parent == first.parent
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [first.name, other.name]
    )  # no temp left


def test_ensure_sequence_default_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("CUETRACK_CACHE", str(tmp_path / "cache"))
    path = ensure_sequence("crouch", n_frames=1, **TINY)
    assert path.parent == tmp_path / "cache"


def _simulate(args, tmp_path):
    exe = Path(sys.executable).with_name("cuetrack-simulate")
    if not exe.exists():
        pytest.skip("cuetrack-simulate is not installed in this environment")
    env = {**os.environ, "CUETRACK_RUNS_DIR": str(tmp_path / "runs")}
    return subprocess.run(
        [str(exe), *args], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300
    )


def test_cli_writes_a_sequence(tmp_path):
    done = _simulate(
        ["scenario=turn_away", "out=seq", "n_frames=2", "width=96", "height=72", "seed=4"], tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert "turn_away: 2 frames, 96x72 @ 15 fps, seed 4" in done.stdout
    check_sequence(tmp_path / "seq")
    assert not (tmp_path / "outputs").exists()  # nothing in the working directory but out=
    shutil.rmtree(tmp_path / "seq")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["scenario=nope"],
            "cuetrack: config: In 'simulate': Could not find 'scenario/nope' "
            "Available options in 'scenario': camera_fault, crouch, distractor",
        ),
        (["fps=-5"], "cuetrack: config 'fps': must be positive, got -5.0"),
        (
            ["scenario.person.keyframes=[{t:0,x:30,z:2}]", "scenario.room.width=80"],
            "cuetrack: config 'scenario.person.keyframes': the head is outside both camera views",
        ),
    ],
)
def test_cli_bad_config_is_one_line_and_exit_2(tmp_path, args, message):
    done = _simulate([*args, "out=x", "width=64", "height=48"], tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip().startswith(message) and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()
