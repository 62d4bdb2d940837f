"""``cuetrack-eval sequence=family:NAME scene_seed=N``: the family scene, its label, the split in
metrics.json, and one-line errors for seeds in no split and for settings the seed draws."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import pytest
from omegaconf import OmegaConf

from cuetrack.errors import ConfigError
from cuetrack.evaluation.sources import sequence_spec

BIN = Path(sys.executable).parent


def run_eval(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUETRACK_")}
    env.update(CUETRACK_RUNS_DIR=str(tmp_path / "runs"), CUETRACK_CACHE=str(tmp_path / "cache"))
    return subprocess.run(
        [str(BIN / "cuetrack-eval"), *args, "progress=false"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )


def test_family_sequence_runs_and_reports_family_seed_and_split(tmp_path):
    run = tmp_path / "run"
    proc = run_eval(
        tmp_path,
        "sequence=family:crouch",
        "scene_seed=7",
        "n_frames=3",
        "scene.width=80",
        "scene.height=60",
        "tracker=triangulation_kalman",
        f"hydra.run.dir={run}",
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "triangulation_kalman on crouch@7" in proc.stdout
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["sequence"] == "crouch@7" and metrics["family"] == "crouch"
    assert metrics["scene_seed"] == 7 and metrics["split"] == "dev"
    assert metrics["frames"] == 3
    # Rendered once into the cache, at the size asked for, with the family's description.
    (folder,) = (tmp_path / "cache").iterdir()
    assert folder.name.startswith("crouch_7-seed7-")
    assert "family crouch, scene seed 7 (dev split)" in (folder / "sequence.yml").read_text()
    images = sorted((folder / "left").glob("*.png"))
    assert len(images) == 3 and cv2.imread(str(images[0])).shape == (60, 80, 3)


def _eval_node(**keys):
    """An eval config node as Hydra composes it (the schema with the given keys)."""
    from cuetrack.evaluation.config import EvalConfig

    return OmegaConf.merge(OmegaConf.structured(EvalConfig), keys)


def test_family_spec_checks_seed_family_and_drawn_settings():
    spec = sequence_spec(_eval_node(sequence="family:lens", scene_seed=10003))
    assert spec.label == "lens@10003" and spec.family == "lens" and spec.split == "heldout"
    assert spec.is_simulated and spec.overrides == {}
    sized = sequence_spec(
        _eval_node(sequence="family:lens", scene_seed=3, scene={"width": 80, "height": 60})
    )
    assert sized.overrides == {"width": 80, "height": 60} and sized.split == "dev"
    # Two families with the same seed are two scenes (a sweep keys its scenes by scenario).
    assert sequence_spec(_eval_node(sequence="family:walk", scene_seed=3)).scenario != (
        sized.scenario
    )
    for keys, expected in (
        ({"scene_seed": 5000}, "development seeds are 0-999"),
        ({"scene_seed": 1, "scene": {"camera": {"baseline": 0.5}}}, "scene.camera cannot be set"),
        ({"scene_seed": 1, "scene": {"fps": 30.0}}, "scene.fps cannot be set"),
    ):
        with pytest.raises(ConfigError, match=expected):
            sequence_spec(_eval_node(sequence="family:walk", **keys))
    with pytest.raises(ConfigError, match="unknown scene family 'walkk'"):
        sequence_spec(_eval_node(sequence="family:walkk"))


def test_a_seed_in_no_split_is_one_line_from_the_command(tmp_path):
    proc = run_eval(tmp_path, "sequence=family:walk", "scene_seed=5000")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr[-2000:]
    assert "scene_seed=5000" in lines[0] and "0-999" in lines[0]
