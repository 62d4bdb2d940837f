"""A user's script that uses the Python API type-checks with mypy against the installed package
(editable installs included) and imports cuetrack from any folder, even beside a clone named
``cuetrack`` (build_backend/cuetrack_build.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent

USER_SCRIPT = """\
from __future__ import annotations

import numpy as np

import cuetrack


def mean_error(spec: str, n_particles: int) -> float:
    seq = cuetrack.open_sequence(spec, n_frames=10)
    tracker: cuetrack.ComposedTracker = cuetrack.compose_tracker(
        [f"tracker.n_particles={n_particles}"], rig=seq.rig
    )
    for est in tracker.track(seq, max_frames=3):
        position: np.ndarray = est.position
        print(est.frame, est.state, position)
    result: cuetrack.TrackResult = tracker.run(seq, output="tracks.csv", overwrite=True)
    metrics: dict[str, float] = cuetrack.evaluate(result, seq)
    return metrics["mean_error_cm"]


try:
    cuetrack.compose_tracker(["tracker.n_particle=3"])
except cuetrack.ConfigError as exc:
    print(exc)
"""

WRONG_SCRIPT = """\
import cuetrack

frames: str = cuetrack.compose_tracker([]).run(cuetrack.open_sequence("sim:walk")).frames
"""


def _mypy(folder: Path, script: str) -> subprocess.CompletedProcess:
    path = folder / "user_script.py"
    path.write_text(script, encoding="utf-8")
    return subprocess.run(
        [str(BIN / "mypy"), "--strict", "--no-incremental", path.name],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_mypy_passes_on_a_script_using_the_api(tmp_path):
    proc = _mypy(tmp_path, USER_SCRIPT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success" in proc.stdout


def test_mypy_sees_the_apis_types(tmp_path):
    """Not a pass by default: mypy finds the package and reads its annotations."""
    proc = _mypy(tmp_path, WRONG_SCRIPT)
    assert proc.returncode == 1, proc.stdout
    assert "Incompatible types in assignment" in proc.stdout and "ndarray" in proc.stdout


def test_a_folder_named_cuetrack_does_not_shadow_the_package(tmp_path):
    (tmp_path / "cuetrack" / "docs").mkdir(parents=True)  # a clone beside the user's script
    (tmp_path / "script.py").write_text("import cuetrack\nprint(cuetrack.__version__)\n")
    proc = subprocess.run(
        [sys.executable, "script.py"], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    import importlib.metadata as md

    assert proc.stdout.strip() == md.version("cuetrack")
