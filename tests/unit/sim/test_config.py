"""Simulator configs: every scenario composes (API and Hydra), bad values fail with one line."""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf import OmegaConf

from cuetrack.errors import ConfigError
from cuetrack.sim import SimulatedSource, compose_config, list_scenarios
from cuetrack.sim.config import config_hash, n_frames_of, to_simulate_config
from cuetrack.sim.scene import Scene
from cuetrack.sim.schema import SimulateConfig, store_schemas

SCENARIOS = [
    "walk",
    "occlusion",
    "turn_away",
    "lighting",
    "distractor",
    "fast",
    "crouch",
    "leave_return",
]


def test_every_issue_scenario_ships():
    assert set(SCENARIOS) <= set(list_scenarios())


@pytest.fixture
def hydra_compose():
    store_schemas()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        yield compose
    GlobalHydra.instance().clear()


@pytest.mark.parametrize("name", SCENARIOS)
def test_hydra_and_api_compose_the_same_config(hydra_compose, name):
    cfg = hydra_compose(config_name="simulate", overrides=[f"scenario={name}"])
    from_hydra = to_simulate_config(cfg)
    from_api = compose_config(name)
    assert isinstance(from_hydra, SimulateConfig)
    assert from_hydra.scenario.name == name
    assert config_hash(from_hydra) == config_hash(from_api)


def test_hydra_rejects_a_misspelt_key_at_compose_time(hydra_compose):
    with pytest.raises(HydraException, match="focl"):
        hydra_compose(config_name="simulate", overrides=["camera.focl=400"])
    with pytest.raises(HydraException, match="keyframes|tt"):
        hydra_compose(config_name="simulate", overrides=["scenario.person.keyframes=[{tt: 0}]"])


def test_defaults_are_the_papers_rig():
    cfg = compose_config("walk")
    scene = Scene(cfg)
    left, right = scene.rig.cameras
    assert (left.width, left.height) == (640, 480)
    assert left.K[0, 0] == pytest.approx(525.0)
    assert np.linalg.norm(scene.rig.camera_centre(1)) == pytest.approx(0.2)
    assert cfg.fps == 15.0 and n_frames_of(cfg) == round(cfg.scenario.duration * 15)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"scenario": "nope"}, "unknown scenario 'nope'; known: camera_fault, crouch"),
        ({"fps": -5.0}, "config 'fps': must be positive, got -5.0"),
        ({"n_frames": 0}, "config 'n_frames': must be at least 1"),
        ({"noise": {"std": -1}}, "config 'noise.std'"),
        ({"camera": {"focl": 3}}, "Key 'focl' not in 'CameraConfig'"),
        ({"width": "wide"}, "width"),
    ],
)
def test_bad_values_are_one_line_config_errors(kwargs, message):
    scenario = kwargs.pop("scenario", "walk")
    with pytest.raises(ConfigError, match=message) as info:
        compose_config(scenario, **kwargs)
    assert "\n" not in str(info.value)


def test_bad_scenario_contents_name_the_key(tmp_path):
    bad = {"person": {"shirt": {"colour": "blue"}}}
    with pytest.raises(ConfigError, match=r"scenario.person.shirt.colour.*'#rrggbb'"):
        compose_config(bad)
    with pytest.raises(ConfigError, match="keyframe times must increase"):
        compose_config({"person": {"keyframes": [{"t": 1}, {"t": 0}]}})
    with pytest.raises(ConfigError, match=r"faults\[0\].kind"):
        compose_config({"faults": [{"kind": "smoke", "t0": 0, "t1": 1}]})
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nduration: 2\nperson:\n  keyframes:\n    - {t: 0, x: 0.1, z: 2}\n")
    assert compose_config(str(path)).scenario.name == "mine"  # a user's own file, no code


def test_head_outside_both_views_for_the_whole_scene_is_an_error():
    away = {
        "name": "away",
        "person": {"keyframes": [{"t": 0, "x": 25.0, "z": 2.0}]},
        "room": {"width": 60},
    }
    with pytest.raises(ConfigError, match="outside both camera views in all"):
        SimulatedSource(away, width=64, height=48)


def test_config_hash_changes_with_pixels_not_with_output():
    a = compose_config("walk", seed=1)
    assert config_hash(a) == config_hash(compose_config("walk", seed=1, out="/x", progress=False))
    assert config_hash(a) != config_hash(compose_config("walk", seed=2))
    assert config_hash(a) != config_hash(compose_config("walk", seed=1, noise={"std": 3.0}))
    assert OmegaConf.structured(a).scenario.name == "walk"


def test_camera_faults_are_part_of_the_cache_key():
    """A faulty scene never reuses the clean scene's cached folder (or another fault's)."""
    from cuetrack.sim.sequence import cache_key

    def with_fault(**fault):
        scenario = OmegaConf.to_container(OmegaConf.structured(compose_config("walk").scenario))
        scenario["faults"] = [{"camera": 1, "kind": "black", "t0": 1.0, "t1": 2.0, **fault}]
        return compose_config(scenario)

    clean = compose_config("walk")
    keys = {cache_key(c) for c in (clean, with_fault(), with_fault(kind="frozen"),
                                    with_fault(camera=0), with_fault(t1=2.5))}  # fmt: skip
    assert len(keys) == 5


def test_camera_fault_scenario_has_each_fault_kind_once():
    cfg = compose_config("camera_fault")
    assert [(f.camera, f.kind) for f in cfg.scenario.faults] == [
        (1, "black"),
        (1, "frozen"),
        (1, "missing"),
    ]
    assert all(f.t1 - f.t0 < 1.5 for f in cfg.scenario.faults)  # shorter than the PF's loss time
