"""The heavy-tailed part of the constant-velocity noise."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.filtering.motion import ConstantVelocityMotion, ConstantVelocityParams
from cuetrack.state import make_states


def test_a_fraction_of_particles_moves_jump_scale_times_wider(rng):
    n = 200_000
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.1, 0.0, 0.0, 0.05, 0.2, jump_fraction=0.1, jump_scale=3.0)
    )
    states = make_states(np.zeros((n, 3)), None, 0.1)
    step = motion.propagate(states, 1.0, rng)[:, 0]
    # a mixture 0.9 N(0, 0.1^2) + 0.1 N(0, 0.3^2): its variance, and its tail beyond 4 sigma_bulk
    assert np.var(step) == pytest.approx(0.9 * 0.01 + 0.1 * 0.09, rel=0.03)
    tail = np.mean(np.abs(step) > 0.4)
    expected = 0.9 * 6.3e-5 + 0.1 * 0.1824  # P(|Z| > 4) and P(|Z| > 4/3)
    assert tail == pytest.approx(expected, rel=0.1)


def test_no_jumps_is_plain_gaussian_and_bad_values_are_refused(rng):
    motion = ConstantVelocityMotion(
        ConstantVelocityParams(0.1, 0.0, 0.0, 0.05, 0.2, jump_fraction=0.0)
    )
    step = motion.propagate(make_states(np.zeros((100_000, 3)), None, 0.1), 1.0, rng)[:, 0]
    assert np.mean(np.abs(step) > 0.4) < 3e-4
    with pytest.raises(ValueError, match="jump_fraction"):
        ConstantVelocityMotion(ConstantVelocityParams(0.1, 0.0, 0.0, 0.05, 0.2, jump_fraction=1.5))
    with pytest.raises(ValueError, match="jump_scale"):
        ConstantVelocityMotion(
            ConstantVelocityParams(0.1, 0.0, 0.0, 0.05, 0.2, jump_scale=0.5, jump_fraction=0.0)
        )
