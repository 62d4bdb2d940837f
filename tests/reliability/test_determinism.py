"""Determinism: the same seed gives byte-identical tracks.csv and metrics, in any process.

The particle filter (the stochastic tracker) runs on the pasted-face sequence, where its
initialiser finds the face in the first frame:

* ``cuetrack-track`` twice with seed 0 in separate processes: byte-identical tracks.csv; seed 1:
  the same frames and times, a different particle cloud (``n_eff``);
* ``cuetrack-eval -m seed=0,1`` with the basic launcher (one process, jobs in turn) and with
  ``hydra/launcher=joblib hydra.launcher.n_jobs=2`` (two worker processes): identical metrics.json
  but for the timing keys, byte-identical tracks.csv, and the same tracks as ``cuetrack-track``.

All the runs are independent processes, started together when the module's first test needs them.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from cuetrack.io.tracks import read_tracks

from .conftest import Run, run_command

# Small and short: the point is the bytes, not the accuracy.
TRACKER = ["tracker=particle_filter", "tracker.n_particles=150", "max_frames=5"]
N_FRAMES = 5
# Wall-clock measurements and the run's ids: the only keys of metrics.json allowed to differ.
TIMING_KEYS = {"fps", "tracking_s", "wall_s", "run_id", "sweep_id"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory, face_sequence) -> dict[str, tuple[Path, Run]]:
    """name -> (where the outputs are, the finished command)."""
    root = tmp_path_factory.mktemp("determinism")
    sequence = f"sequence={face_sequence}"
    jobs = {
        "track_seed0_a": ("cuetrack-track", [sequence, *TRACKER, "seed=0"]),
        "track_seed0_b": ("cuetrack-track", [sequence, *TRACKER, "seed=0"]),
        "track_seed1": ("cuetrack-track", [sequence, *TRACKER, "seed=1"]),
        "eval_basic": ("cuetrack-eval", ["-m", sequence, *TRACKER, "seed=0,1", "report.enabled=false"]),
        "eval_joblib": (
            "cuetrack-eval",
            ["-m", sequence, *TRACKER, "seed=0,1", "report.enabled=false",
             "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
        ),
    }  # fmt: skip

    def run(name: str) -> tuple[Path, Run]:
        script, args = jobs[name]
        work = root / name
        work.mkdir()
        if script == "cuetrack-track":
            args = [*args, f"output={work / 'tracks.csv'}"]
        return work, run_command(script, *args, cwd=work, runs_dir=work / "runs")

    with ThreadPoolExecutor(max_workers=3) as pool:
        done = dict(zip(jobs, pool.map(run, jobs)))
    for name, (_, result) in done.items():
        assert result.returncode == 0, (name, result.stderr)
    return done


def sweep_jobs(work: Path) -> dict[int, Path]:
    """Job number -> run folder of the one sweep under ``work``."""
    folders = sorted((work / "runs").glob("eval-multirun/*/[0-9]*"))
    return {int(folder.name): folder for folder in folders}


def test_same_seed_gives_byte_identical_tracks_in_separate_processes(runs):
    a = (runs["track_seed0_a"][0] / "tracks.csv").read_bytes()
    b = (runs["track_seed0_b"][0] / "tracks.csv").read_bytes()
    assert a == b
    tracks = read_tracks(runs["track_seed0_a"][0] / "tracks.csv")
    assert list(tracks["frame"]) == list(range(N_FRAMES))
    assert np.all(np.isfinite(tracks["x"]))  # the face is found and tracked: particles matter
    assert np.all(np.isfinite(tracks["n_eff"]))


def test_another_seed_gives_other_particles_on_the_same_frames(runs):
    seed0 = read_tracks(runs["track_seed0_a"][0] / "tracks.csv")
    seed1 = read_tracks(runs["track_seed1"][0] / "tracks.csv")
    np.testing.assert_array_equal(seed0["frame"], seed1["frame"])
    np.testing.assert_array_equal(seed0["t"], seed1["t"])
    assert not np.allclose(seed0["n_eff"], seed1["n_eff"])
    assert not np.allclose(seed0["x"], seed1["x"])


def test_one_or_two_worker_processes_give_the_same_metrics_and_tracks(runs):
    basic, joblib = sweep_jobs(runs["eval_basic"][0]), sweep_jobs(runs["eval_joblib"][0])
    assert sorted(basic) == sorted(joblib) == [0, 1]
    for job in basic:
        one = json.loads((basic[job] / "metrics.json").read_text())
        two = json.loads((joblib[job] / "metrics.json").read_text())
        assert set(one) == set(two)
        differing = {key for key in one if one[key] != two[key]}
        assert differing <= TIMING_KEYS, {key: (one[key], two[key]) for key in differing}
        assert one["seed"] == job and one["frames"] == N_FRAMES
        assert (basic[job] / "tracks.csv").read_bytes() == (joblib[job] / "tracks.csv").read_bytes()
    # The two seeds differ, and seed 0 of the sweep is the seed-0 run of cuetrack-track.
    assert (basic[0] / "tracks.csv").read_bytes() != (basic[1] / "tracks.csv").read_bytes()
    track_run = (runs["track_seed0_a"][0] / "tracks.csv").read_bytes()
    assert (basic[0] / "tracks.csv").read_bytes() == track_run
