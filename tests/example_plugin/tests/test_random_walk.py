"""The example motion model ``random_walk`` (docs/how-to/add-a-motion-model.md)."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack import ConfigError, MotionModel
from cuetrack.plugin_host.host import PluginHost

random_walk = pytest.importorskip(
    "cuetrack_edge_cue.random_walk", reason="pip install ./tests/example_plugin"
)
RandomWalkParams = pytest.importorskip("cuetrack_edge_cue.random_walk_params").RandomWalkParams


def states(n: int) -> np.ndarray:
    out = np.zeros((n, 7))
    out[:, 2] = 2.5
    out[:, 3:6] = 1.0  # a velocity the model must drop
    out[:, 6] = 0.1
    return out


def test_is_registered_with_its_schema():
    spec = PluginHost().registry.get("motion", "random_walk")
    assert spec.schema is RandomWalkParams and spec.distribution == "cuetrack-edge-cue"
    assert isinstance(spec.factory(RandomWalkParams(), None), MotionModel)


def test_spread_grows_with_sqrt_dt_and_velocity_is_zero(rng):
    model = random_walk.build_random_walk(RandomWalkParams(position_std=0.3))
    before = states(20000)
    after = model.propagate(before, 0.25, rng)
    assert np.array_equal(before, states(20000)), "the input must not change"
    assert after.shape == (20000, 7) and after.dtype == np.float64
    np.testing.assert_allclose(after[:, :3].std(axis=0), 0.3 * np.sqrt(0.25), rtol=0.03)
    np.testing.assert_allclose(after[:, :3].mean(axis=0), [0, 0, 2.5], atol=0.01)
    assert np.all(after[:, 3:6] == 0.0)
    assert after[:, 6].min() >= 0.05 and after[:, 6].max() <= 0.2


def test_same_generator_state_gives_the_same_particles():
    model = random_walk.build_random_walk(RandomWalkParams())
    a = model.propagate(states(50), 0.1, np.random.default_rng(7))
    b = model.propagate(states(50), 0.1, np.random.default_rng(7))
    assert np.array_equal(a, b)


def test_bad_radius_limits_are_a_config_error():
    with pytest.raises(ConfigError, match="min_radius"):
        random_walk.build_random_walk(RandomWalkParams(min_radius=0.0))
