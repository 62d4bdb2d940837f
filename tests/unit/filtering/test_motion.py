"""Constant-velocity motion (Eq. 8)."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.config.build import to_params
from cuetrack.errors import ConfigError
from cuetrack.filtering.motion import (
    ConstantVelocityMotion,
    ConstantVelocityParams,
    build_constant_velocity,
)
from cuetrack.interfaces import MotionModel
from cuetrack.state import POSITION, RADIUS, VELOCITY, make_states


def _states(rng: np.random.Generator, n: int, radius: float = 0.1) -> np.ndarray:
    return make_states(
        rng.normal([0.0, 0.0, 1.5], 0.3, size=(n, 3)), rng.normal(0.0, 0.5, size=(n, 3)), radius
    )


def test_is_a_motion_model():
    assert isinstance(
        ConstantVelocityMotion(
            ConstantVelocityParams(0.1, 0.1, 0.01, 0.05, 0.2, jump_fraction=0.0)
        ),
        MotionModel,
    )


@pytest.mark.parametrize("noise_per", ["second", "frame"])
def test_zero_noise_is_exact_kinematics(rng, noise_per):
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.0, 0.0, 0.0, 0.05, 0.2, noise_per=noise_per, jump_fraction=0.0)
    )
    states = _states(rng, 10)
    out = motion.propagate(states, 0.25, rng)
    np.testing.assert_allclose(out[:, POSITION], states[:, POSITION] + 0.25 * states[:, VELOCITY])
    np.testing.assert_array_equal(out[:, VELOCITY], states[:, VELOCITY])
    np.testing.assert_array_equal(out[:, RADIUS], states[:, RADIUS])


def test_zero_dt_with_per_second_noise_changes_nothing(rng):
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.1, 0.5, 0.01, 0.05, 0.2, jump_fraction=0.0)
    )
    states = _states(rng, 10)
    np.testing.assert_array_equal(motion.propagate(states, 0.0, rng), states)


def test_input_is_not_modified_and_output_is_new(rng):
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.1, 0.5, 0.01, 0.05, 0.2, jump_fraction=0.0)
    )
    states = _states(rng, 100)
    before = states.copy()
    out = motion.propagate(states, 0.1, rng)
    np.testing.assert_array_equal(states, before)
    assert out is not states and not np.shares_memory(out, states)
    assert out.shape == (100, 7) and out.dtype == np.float64


@pytest.mark.parametrize("noise_per,dt", [("second", 1 / 6), ("second", 1 / 30), ("frame", 0.2)])
def test_increment_covariance_matches_the_model(noise_per, dt):
    rng = np.random.default_rng(5)
    sp, sv, sr = 0.05, 0.5, 0.01
    # Radius far from its limits so reflection never acts.
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(sp, sv, sr, 0.0, 10.0, noise_per=noise_per, jump_fraction=0.0)
    )
    n = 200_000
    states = _states(rng, n, radius=5.0)
    out = motion.propagate(states, dt, rng)
    noise = out - states
    noise[:, POSITION] -= dt * states[:, VELOCITY]
    scale = dt if noise_per == "second" else 1.0
    expected = np.diag(np.array([sp] * 3 + [sv] * 3 + [sr]) ** 2 * scale)
    cov = np.cov(noise.T)
    # Relative standard error of a variance from n samples: sqrt(2/n) = 0.3 %.
    np.testing.assert_allclose(np.diag(cov), np.diag(expected), rtol=0.02)
    off = cov - np.diag(np.diag(cov))
    sd = np.sqrt(np.diag(cov))
    assert np.all(np.abs(off) <= 0.02 * np.outer(sd, sd))
    np.testing.assert_allclose(noise.mean(axis=0), 0.0, atol=5 * sd.max() / np.sqrt(n))


def test_per_second_noise_is_frame_rate_independent():
    """Five steps at 30 fps spread the particles as much as one step at 6 fps."""
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.05, 0.0, 0.0, 0.05, 0.2, jump_fraction=0.0)
    )
    n = 100_000
    start = make_states(np.zeros((n, 3)), None, 0.1)
    slow = motion.propagate(start, 1 / 6, np.random.default_rng(1))
    fast = start
    fast_rng = np.random.default_rng(2)
    for _ in range(5):
        fast = motion.propagate(fast, 1 / 30, fast_rng)
    var_slow = slow[:, POSITION].var(axis=0)
    var_fast = fast[:, POSITION].var(axis=0)
    np.testing.assert_allclose(var_fast, var_slow, rtol=0.03)
    np.testing.assert_allclose(var_slow, 0.05**2 / 6, rtol=0.03)


def test_noise_std_scaling():
    per_second = ConstantVelocityMotion(
        ConstantVelocityParams(0.05, 0.5, 0.01, 0.05, 0.2, jump_fraction=0.0)
    )
    per_frame = ConstantVelocityMotion(
        ConstantVelocityParams(0.05, 0.5, 0.01, 0.05, 0.2, noise_per="frame", jump_fraction=0.0)
    )
    np.testing.assert_allclose(
        per_second.noise_std(0.25), np.array([0.05] * 3 + [0.5] * 3 + [0.01]) * 0.5
    )
    np.testing.assert_allclose(per_frame.noise_std(0.25), [0.05] * 3 + [0.5] * 3 + [0.01])


def test_radius_stays_within_limits_and_is_reflected(rng):
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.0, 0.0, 0.5, 0.05, 0.2, noise_per="frame", jump_fraction=0.0)
    )
    out = motion.propagate(_states(rng, 10_000, radius=0.06), 1.0, rng)
    r = out[:, RADIUS]
    assert np.all((r >= 0.05) & (r <= 0.2))
    # Reflection (not clipping) leaves no mass piled on the limits.
    assert np.mean((r == 0.05) | (r == 0.2)) < 0.01
    # Wide noise folds back and forth: the radius ends up roughly uniform over the interval.
    assert np.histogram(r, bins=3, range=(0.05, 0.2))[0].min() > 2500
    np.testing.assert_allclose(
        motion_reflect(np.array([0.04, 0.21, 0.1, 0.05, 0.2, 0.36])),
        [0.06, 0.19, 0.1, 0.05, 0.2, 0.06],
    )


def motion_reflect(r: np.ndarray) -> np.ndarray:
    """Radii after a zero-noise step from ``r`` (limits 0.05 and 0.2): the reflection alone."""
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.0, 0.0, 0.0, 0.05, 0.2, jump_fraction=0.0)
    )
    return motion.propagate(
        make_states(np.zeros((r.size, 3)), None, r), 0.1, np.random.default_rng(0)
    )[:, RADIUS]


def test_same_seed_same_result(rng):
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.05, 0.5, 0.01, 0.05, 0.2, jump_fraction=0.0)
    )
    states = _states(rng, 50)
    a = motion.propagate(states, 0.1, np.random.default_rng(9))
    b = motion.propagate(states, 0.1, np.random.default_rng(9))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"position_std": -1.0},
        {"velocity_std": np.nan},
        {"min_radius": 0.3},
        {"noise_per": "minute"},
    ],
)
def test_bad_parameters_are_rejected(kwargs):
    args = {
        "position_std": 0.05,
        "velocity_std": 0.5,
        "radius_std": 0.01,
        "min_radius": 0.05,
        "max_radius": 0.2,
    } | kwargs
    with pytest.raises(ValueError):
        ConstantVelocityMotion(ConstantVelocityParams(**args, jump_fraction=0.0))


def test_bad_states_and_dt_are_rejected(rng):
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.05, 0.5, 0.01, 0.05, 0.2, jump_fraction=0.0)
    )
    with pytest.raises(ValueError):
        motion.propagate(np.zeros((4, 6)), 0.1, rng)
    with pytest.raises(ValueError):
        motion.propagate(np.zeros((4, 7)), -0.1, rng)


def test_factory_builds_from_defaults_and_reports_bad_config():
    params = to_params(ConstantVelocityParams, {"velocity_std": 0.8}, "tracker.motion")
    motion = build_constant_velocity(params, None)
    assert isinstance(motion, ConstantVelocityMotion)
    assert (
        motion.velocity_std == 0.8 and motion.position_std == ConstantVelocityParams().position_std
    )
    assert motion.noise_per == "second"
    with pytest.raises(ConfigError, match="noise_per"):
        build_constant_velocity(ConstantVelocityParams(noise_per="minute"), None)
