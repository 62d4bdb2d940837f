"""Seeded accuracy of both trackers on a rendered scene with exact ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.cli.common import prepare_plugins
from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.evaluation.run_metrics import evaluate_run
from cuetrack.io.sequence import SequenceFolder
from cuetrack.runner import run_tracker
from cuetrack.sim import ensure_sequence


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """The first 4 s of the built-in ``walk`` scene (60 frames, 640x480, 15 fps)."""
    return SequenceFolder(
        ensure_sequence("walk", seed=0, n_frames=60, cache_dir=tmp_path_factory.mktemp("sim"))
    )


def _run(source, tracker_name: str, seed: int, **overrides):
    from hydra import compose, initialize_config_module

    host = prepare_plugins()
    extra = [f"tracker.{k}={v}" for k, v in overrides.items()]
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        cfg = compose(config_name="track", overrides=[f"tracker={tracker_name}", *extra])
    tracker = build_tracker(
        cfg.tracker, BuildContext(registry=host.registry, rig=source.rig, seed=seed)
    )
    result = run_tracker(tracker, source)
    return result, evaluate_run(
        result.frames, result.positions, source.groundtruth, result.timestamps
    )


def test_particle_filter_on_walk_is_accurate_and_deterministic(walk):
    result, m = _run(walk, "particle_filter", seed=0)
    assert result.states[0] == "tracking"  # starts by itself on the first frame
    assert m["coverage"] >= 0.95
    assert m["mean_error_cm"] < 8.0, m
    assert m["y_mean_cm"] < 4.0, m
    again, _ = _run(walk, "particle_filter", seed=0)
    assert np.array_equal(result.positions, again.positions)


def test_stereo_cue_fixes_depth(walk):
    """The stereo cue's own effect: both runs without the outline refinement, which also
    measures depth (an outline fitted in both images fixes the disparity)."""
    no_refine = {"refine.cues": "[]"}
    _, with_stereo = _run(walk, "particle_filter", seed=1, **no_refine)
    _, paper_only = _run(walk, "particle_filter", seed=1, cues="[skin,body]", **no_refine)
    assert with_stereo["xz_mean_cm"] < 0.5 * paper_only["xz_mean_cm"], (with_stereo, paper_only)


def test_particle_filter_beats_the_baseline_on_capped_error(walk):
    _, pf = _run(walk, "particle_filter", seed=0)
    _, baseline = _run(walk, "triangulation_kalman", seed=0)
    assert baseline["coverage"] > 0.3  # the baseline works here, it just misses frames
    assert pf["capped_error_cm"] < baseline["capped_error_cm"], (pf, baseline)
