"""A plugin cue that breaks the cue contract, run through ``cuetrack-track``: one line, exit 2.

The probe plugin below is registered for real, through pluggy and the real
:class:`~cuetrack.plugin_host.host.PluginHost` (as an installed plugin would be, minus the entry
point), in a fresh interpreter that then runs the ``cuetrack-track`` command's own ``main`` on a
short built-in scene.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cuetrack.io.tracks import read_tracks

PLUGIN = '''
"""A cue whose result is chosen by its ``mode`` parameter, and an initialiser that always finds."""
from dataclasses import dataclass

import numpy as np

from cuetrack import hookimpl
from cuetrack.interfaces import Initialisation, TargetInfo
from cuetrack.state import make_states


@dataclass
class ProbeParams:
    mode: str = "ok"


class ProbeCue:
    name = "probe"

    def __init__(self, mode):
        self.mode = mode

    def start(self, frame, views, target):
        pass

    def log_likelihood(self, views, frame):
        n = views.n_particles
        if self.mode == "scalar":
            return 0.0 * float(n)
        if self.mode == "list":
            return [0.0] * n
        if self.mode == "nan":
            return np.full(n, np.nan)
        if self.mode == "write_states":
            views.states[:, 0] += 3.0  # would move the filter's particles 3 m
            return np.zeros(n)
        if self.mode == "some_minus_inf":
            out = np.zeros(n)
            out[::2] = -np.inf
            return out
        return -0.5 * np.sum((views.states[:, :3] - [0.0, 0.0, 2.5]) ** 2, axis=1)


class FindsAlways:
    def initialise(self, frame, n, rng):
        states = make_states(np.array([0.0, 0.0, 2.5]) + rng.normal(0, 0.05, (n, 3)), None, 0.1)
        return Initialisation(states, np.zeros(n), TargetInfo(np.zeros(3), 0.1, [None, None]))


@hookimpl
def cuetrack_register_cues(register):
    register("probe", lambda params, context: ProbeCue(params.mode), schema=ProbeParams,
             summary="a cue for the contract tests")


@hookimpl
def cuetrack_register_initialisers(register):
    register("finds_always", lambda params, context: FindsAlways(), summary="always finds")
'''

RUNNER = """
import sys
sys.path.insert(0, sys.argv[1])
import probe_plugin
from cuetrack.plugin_host import host
host._DEFAULT = host.PluginHost(extra=[("probe", probe_plugin)])
from cuetrack.cli.track import main
main(sys.argv[2:])
"""


def _track(tmp_path: Path, mode: str) -> subprocess.CompletedProcess:
    (tmp_path / "probe_plugin.py").write_text(textwrap.dedent(PLUGIN), encoding="utf-8")
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"))
    args = [
        "scenario=walk",
        "n_frames=4",
        "tracker.n_particles=50",
        "tracker.cues=[probe]",
        "tracker.refine.cues=[]",
        "tracker.initialiser=finds_always",
        f"tracker.cue_params.probe.mode={mode}",
        f"output={tmp_path / f'{mode}.csv'}",
    ]
    return subprocess.run(
        [sys.executable, "-c", RUNNER, str(tmp_path), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        cwd=tmp_path,
    )


def _error_line(result: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in result.stderr.splitlines() if ln.startswith("cuetrack: cue")]
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    assert len(lines) == 1, result.stderr
    return lines[0]


@pytest.mark.parametrize(
    ("mode", "expected"),
    [
        ("scalar", "cuetrack: cue 'probe' returned a float, expected an array of shape (50,)"),
        ("list", "cuetrack: cue 'probe' returned a list, expected an array of shape (50,)"),
        ("nan", "cuetrack: cue 'probe' returned NaN for 50 of 50 particles"),
        (
            "write_states",
            "cuetrack: cue 'probe' wrote into the particle views, which are read-only",
        ),
    ],
)
def test_a_cue_breaking_the_contract_stops_the_run_with_one_line(tmp_path, mode, expected):
    line = _error_line(_track(tmp_path, mode))
    assert line.startswith(expected), line


@pytest.mark.parametrize("mode", ["ok", "some_minus_inf"])
def test_a_cue_keeping_the_contract_tracks(tmp_path, mode):
    result = _track(tmp_path, mode)
    assert result.returncode == 0, result.stderr
    tracks = read_tracks(tmp_path / f"{mode}.csv")
    states = list(tracks.states) if hasattr(tracks, "states") else None
    assert states is None or states.count("tracking") == 4, states
