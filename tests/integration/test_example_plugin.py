"""A third-party cue, pip-installed, is discovered, listed, selectable and validated from the command line.

The distribution is ``tests/example_plugin`` (``cuetrack-edge-cue``, cue ``edge``). Nothing in
cuetrack names it: it reaches cuetrack only through its ``cuetrack`` entry point. The test command
of README.md installs it; without it these tests skip.
"""

from __future__ import annotations

import importlib.metadata as md
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import cuetrack.sim
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io.sequence_writer import SequenceWriter
from cuetrack.io.tracks import read_tracks
from cuetrack.plugin_host.host import PluginHost
from cuetrack.vision.face_paste import FaceTemplate, render_head_views, textured_background
from cuetrack.vision.faces import FaceDetector

DISTRIBUTION = "cuetrack-edge-cue"
BIN = Path(sys.executable).parent
FACE = Path(cuetrack.sim.__file__).parent / "assets" / "face.png"
N_FRAMES = 8

try:
    md.distribution(DISTRIBUTION)
except md.PackageNotFoundError:
    pytest.skip(
        f"the example plugin distribution '{DISTRIBUTION}' is not installed: pip install ./tests/example_plugin",
        allow_module_level=True,
    )


def _run(tmp_path: Path, script: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(
        os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"), CUETRACK_CACHE=str(tmp_path / "cache")
    )
    return subprocess.run(
        [str(BIN / script), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        cwd=tmp_path,
    )


def _rig() -> Rig:
    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 320, 240)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def _head_at(i: int) -> np.ndarray:
    return np.array([-0.1 + 0.02 * i, 0.0, 1.4 + 0.01 * i])


@pytest.fixture(scope="module")
def sequence(tmp_path_factory) -> Path:
    """A real face photo (the simulator's face asset) pasted into two views of a moving head."""
    if not FACE.is_file():
        pytest.skip(f"face asset {FACE} not found")
    photo = cv2.imread(str(FACE))
    template = FaceTemplate.from_photo(photo, FaceDetector().detect(photo)[0], context=0.4)
    rng = np.random.default_rng(3)
    backgrounds = [textured_background(240, 320, rng) for _ in range(2)]
    path = tmp_path_factory.mktemp("data") / "pasted"
    rig = _rig()
    with SequenceWriter(path, rig, fps=10.0, name="pasted") as writer:
        for i in range(N_FRAMES):
            writer.write(
                i, render_head_views(rig, template, _head_at(i), 0.09, backgrounds), i / 10.0
            )
            writer.write_truth(i, _head_at(i), 0.09)
    return path


def test_entry_point_is_installed_once():
    eps = [ep for ep in md.entry_points(group="cuetrack") if ep.name == "edge"]
    assert len(eps) == 1
    assert eps[0].value == "cuetrack_edge_cue.plugin"
    assert eps[0].dist is not None and eps[0].dist.name == DISTRIBUTION


def test_plugin_host_discovers_the_cue():
    host = PluginHost()
    spec = host.registry.get("cue", "edge")
    assert spec.provider == "edge" and spec.distribution == DISTRIBUTION
    info = next(p for p in host.plugins if p.name == "edge")
    assert info.distribution == DISTRIBUTION and info.module.endswith("cuetrack_edge_cue/plugin.py")


def test_plugin_host_can_block_it():
    assert "edge" not in PluginHost(block=["edge"]).registry.names("cue")


def test_cuetrack_plugins_lists_it(tmp_path):
    proc = _run(tmp_path, "cuetrack-plugins", "--kind", "cue")
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines()]
    assert ["cue", "edge", "edge", f"({DISTRIBUTION})"] in [row[:4] for row in rows]
    assert any(row[:2] == ["edge", DISTRIBUTION] for row in rows)  # the plugins table


def test_track_with_the_edge_cue(tmp_path, sequence):
    out = tmp_path / "tracks.csv"
    proc = _run(
        tmp_path,
        "cuetrack-track",
        f"sequence={sequence}",
        "tracker.cues=[skin,body,edge]",
        "tracker.cue_params.edge.gain=5.0",
        "tracker.n_particles=200",
        f"max_frames={N_FRAMES - 2}",
        f"output={out}",
        "progress=false",
    )
    assert proc.returncode == 0, proc.stderr
    tracks = read_tracks(out)
    assert list(tracks["frame"]) == list(range(N_FRAMES - 2))
    tracked = np.isfinite(tracks["x"])
    assert tracked.sum() >= 3  # the face is found and the filter, edge cue included, tracks it
    assert "error vs ground truth" in proc.stdout
    assert not (tmp_path / "outputs").exists()


def test_track_the_built_in_scene_with_the_edge_cue(tmp_path):
    out = tmp_path / "tracks.csv"
    proc = _run(
        tmp_path,
        "cuetrack-track",
        "tracker.cues=[skin,body,stereo,edge]",
        "n_frames=8",
        "max_frames=8",
        f"output={out}",
        "progress=false",
    )
    assert proc.returncode == 0, proc.stderr
    tracks = read_tracks(out)
    assert list(tracks["frame"]) == list(range(8))
    assert np.isfinite(tracks["x"]).sum() >= 2, proc.stdout  # detected within the first frames
    assert "error vs ground truth" in proc.stdout


@pytest.mark.parametrize(
    "override, needles",
    [
        ("tracker.cue_params.edge.gian=1", ["gian", "EdgeCueParams"]),
        ("tracker.cue_params.edge.gain=strong", ["gain", "strong"]),
        ("tracker.cues=[skin,edgy]", ["edgy", "edge"]),
    ],
    ids=["misspelt-key", "wrong-type", "unknown-cue"],
)
def test_bad_edge_config_fails_at_compose_time(tmp_path, override, needles):
    proc = _run(tmp_path, "cuetrack-track", "tracker.cues=[skin,body,edge]", override)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cuetrack: "), proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_bad_edge_value_is_one_line_naming_the_key(tmp_path, sequence):
    proc = _run(
        tmp_path,
        "cuetrack-track",
        f"sequence={sequence}",
        "tracker.cues=[skin,body,edge]",
        "tracker.cue_params.edge.samples=1",
        f"output={tmp_path / 'tracks.csv'}",
    )
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("cuetrack:")]
    assert len(lines) == 1 and "tracker.cue_params.edge.samples = 1" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
