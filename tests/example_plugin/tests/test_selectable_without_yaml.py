"""The example plugins reach cuetrack only through their entry points, and change tracking.

Nothing in cuetrack's ``conf/`` or source names them, yet ``tracker.cues=[skin,body,edge]`` and
``tracker.motion=random_walk`` compose, build and track; with the edge cue the track differs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_module

from cuetrack.cli.common import check_config, prepare_plugins
from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.io.sequence import SequenceFolder
from cuetrack.runner import run_tracker
from cuetrack.sim import ensure_sequence

pytest.importorskip("cuetrack_edge_cue", reason="pip install ./tests/example_plugin")
REPO = Path(__file__).resolve().parents[3]
NAMES = (
    "cuetrack_edge_cue",
    "cuetrack-edge-cue",
    "EdgeCueParams",
    "random_walk",
    "RandomWalkParams",
)


def test_no_yaml_or_source_of_cuetrack_names_the_example():
    roots = [REPO / "conf", REPO / "framework", REPO / "plugins"]
    files = [p for root in roots for p in root.rglob("*") if p.suffix in (".yaml", ".py", ".toml")]
    files.append(REPO / "pyproject.toml")
    for path in files:
        text = path.read_text(encoding="utf-8")
        hits = [n for n in NAMES if n in text] + (
            ["edge"] if "edge" in text.split() and path.suffix == ".yaml" else []
        )
        assert not hits, f"{path.relative_to(REPO)} names the example plugin: {hits}"


def _compose(overrides: list[str]):
    prepare_plugins()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        cfg = compose(config_name="track", overrides=overrides)
    check_config(cfg)
    return cfg


def _track(cfg, sequence: Path) -> np.ndarray:
    source = SequenceFolder(sequence)
    context = BuildContext(registry=prepare_plugins().registry, rig=source.rig, seed=0)
    return run_tracker(build_tracker(cfg.tracker, context), source).positions


def test_edge_cue_and_random_walk_are_selectable_and_change_the_track(tmp_path):
    sequence = ensure_sequence("walk", seed=0, n_frames=10, cache_dir=tmp_path)
    base = _track(_compose(["tracker.n_particles=200"]), sequence)
    edge = _track(
        _compose(["tracker.n_particles=200", "tracker.cues=[skin,body,stereo,edge]"]), sequence
    )
    walk = _track(_compose(["tracker.n_particles=200", "tracker.motion=random_walk"]), sequence)
    assert np.isfinite(base).all() and np.isfinite(edge).all() and np.isfinite(walk).all()
    # Same seed, same images: only the added cue (or the motion model) makes the tracks differ.
    assert np.abs(edge - base).max() > 1e-3
    assert np.abs(walk - base).max() > 1e-3
    assert np.array_equal(base, _track(_compose(["tracker.n_particles=200"]), sequence))
