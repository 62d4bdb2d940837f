"""Real Hydra composition of the shipped configs against the registered schemas."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_module
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from cuetrack.cli.common import prepare_plugins, validate_command_line
from cuetrack.config.build import BuildContext, build_tracker, to_params
from cuetrack.errors import ConfigError, CuetrackError
from cuetrack.filtering.particle_filter import ParticleFilterParams


@pytest.fixture(scope="module")
def host():
    return prepare_plugins()


def _compose(overrides):
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        return compose(config_name="track", overrides=overrides)


def test_default_track_config_composes_with_registered_params(host):
    cfg = _compose([])
    assert cfg.tracker._name == "particle_filter"
    assert cfg.tracker.n_particles == 400
    # every registered cue's parameters are present and typed
    for name in host.registry.names("cue"):
        assert name in cfg.tracker.cue_params
    assert "constant_velocity" in cfg.tracker.motion_params


def test_override_types_are_checked_at_compose_time(host):
    with pytest.raises((HydraException, OmegaConfBaseException)):
        _compose(["tracker.n_particles=many"])
    with pytest.raises((HydraException, OmegaConfBaseException)):
        _compose(["tracker.motion_params.constant_velocity.position_sdt=0.1"])
    with pytest.raises((HydraException, OmegaConfBaseException)):
        _compose(["unknown_key=1"])


def test_every_tracker_option_composes(host):
    for name in host.registry.names("tracker"):
        cfg = _compose([f"tracker={name}"])
        assert cfg.tracker._name == name


def test_command_line_validation_gives_one_line(host):
    with pytest.raises(CuetrackError) as err:
        validate_command_line("track", ["tracker=no_such_tracker"])
    assert "no_such_tracker" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(CuetrackError, match="unknown cue 'sknn'"):
        validate_command_line("track", ["tracker.cues=[sknn,body]"])
    with pytest.raises(CuetrackError, match="unknown cue 'outlne'"):
        validate_command_line("track", ["tracker.refine.cues=[outlne]"])
    with pytest.raises(CuetrackError, match="trackr"):
        validate_command_line("track", ["-m", "tracker=particle_filter,trackr"])


def test_to_params_rejects_unknown_keys_and_wrong_types():
    with pytest.raises(ConfigError, match="tracker"):
        to_params(ParticleFilterParams, {"n_particle": 3}, "tracker")
    with pytest.raises(ConfigError):
        to_params(ParticleFilterParams, {"n_particles": "x"}, "tracker")
    p = to_params(ParticleFilterParams, {"n_particles": 7}, "tracker")
    assert p.n_particles == 7 and p.cues == ["skin", "body", "stereo"]


def test_unknown_cue_fails_at_build_before_anything_runs(host):
    cfg = _compose([])
    cfg = OmegaConf.merge(cfg, {"tracker": {"cues": ["stereo", "nope"]}})
    import numpy as np

    from cuetrack.geometry.camera import Camera
    from cuetrack.geometry.rig import Rig

    cam = Camera(np.array([[500, 0, 320], [0, 500, 240], [0, 0, 1.0]]), np.zeros(5), 640, 480)
    rig = Rig.stereo(cam, cam, np.eye(3), [-0.2, 0, 0])
    with pytest.raises(ConfigError, match="unknown cue 'nope'"):
        build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=rig))


def test_a_one_camera_rig_is_a_one_line_error(host):
    import numpy as np

    from cuetrack.geometry.camera import Camera
    from cuetrack.geometry.rig import Rig

    cam = Camera(np.array([[500, 0, 320], [0, 500, 240], [0, 0, 1.0]]), np.zeros(5), 640, 480)
    rig = Rig((cam,), np.eye(3)[None], np.zeros((1, 3)))
    cfg = _compose([])
    with pytest.raises(ConfigError, match="two or more calibrated cameras") as err:
        build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=rig))
    assert "\n" not in str(err.value)


def test_missing_or_misshapen_skin_model_is_a_one_line_error(host, tmp_path):
    import numpy as np

    from cuetrack.geometry.camera import Camera
    from cuetrack.geometry.rig import Rig

    cam = Camera(np.array([[500, 0, 320], [0, 500, 240], [0, 0, 1.0]]), np.zeros(5), 640, 480)
    rig = Rig.stereo(cam, cam, np.eye(3), [-0.2, 0, 0])
    bad = tmp_path / "model.npz"
    np.savez(bad, histogram=np.ones((3, 4)))
    for model, needle in ((tmp_path / "nope.npz", "nope.npz"), (bad, "model.npz")):
        cfg = _compose([f"tracker.cue_params.skin.model={model}"])
        with pytest.raises(CuetrackError, match=needle) as err:
            build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=rig))
        assert "\n" not in str(err.value)
