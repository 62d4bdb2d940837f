"""Every experiment config (conf/experiment/*.yaml) smoke-runs end to end on tiny scenes.

The sweep is the experiment's own (every tracker and sequence it lists) with one tracker seed
(``seed=0``: the other seeds only repeat the same jobs); the scenes are made tiny from the command
line (160 x 120, 8 frames), as a user would to try it out. Where
the real data exists, the paper experiment's real recording is a tiny import of it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from docs_helpers import REPO, SHARED_DATA

BIN = Path(sys.executable).parent
EXPERIMENTS = sorted(p.stem for p in (REPO / "conf" / "experiment").glob("*.yaml"))
TINY = [
    "seed=0",
    "n_frames=8",
    "max_frames=8",
    "scene.width=160",
    "scene.height=120",
    "progress=false",
    "report.plots=false",
]
#: Experiments too large to smoke-run whole (240 jobs), narrowed from the command line to one
#: job on a development seed (the held-out seeds are run only by the evaluation command).
NARROW = {
    name: ["sequence=family:walk", "scene_seed=0", "tracker=particle_filter"]
    for name in ("generalisation", "development")
}


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_experiment_smoke_runs_on_a_tiny_scene(tmp_path, scene_cache, experiment):
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUETRACK_")}
    env.update(CUETRACK_RUNS_DIR=str(tmp_path / "runs"), CUETRACK_CACHE=str(scene_cache))
    real = SHARED_DATA / "caliscope" / "charuco_calibration"
    if real.is_dir():
        sequence = tmp_path / "real"
        subprocess.run(
            [
                str(BIN / "cuetrack-import"),
                "caliscope",
                str(real),
                "cams=[0,1]",
                f"out={sequence}",
                "max_frames=4",
            ],
            check=True,
            capture_output=True,
            env=env,
        )
        env["CUETRACK_REAL_SEQUENCE"] = str(sequence)
    sweep = tmp_path / "sweep"
    proc = subprocess.run(
        [
            str(BIN / "cuetrack-eval"),
            "-m",
            f"experiment={experiment}",
            *TINY,
            *NARROW.get(experiment, []),
            f"hydra.sweep.dir={sweep}",
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (sweep / "report.md").is_file() and (sweep / "results.csv").is_file()
    jobs = sorted(p for p in sweep.iterdir() if p.name.isdigit())
    assert jobs, "the sweep ran no job"
    done = [j for j in jobs if (j / "metrics.json").is_file()]
    assert done, proc.stdout[-2000:]
    config = yaml.safe_load((done[0] / "config.yaml").read_text())
    assert config["scene"]["width"] == 160, (
        "the command line must override the experiment's scene size"
    )
