"""An example motion model: a random walk of the head (no velocity), registered as ``random_walk``.

A particle ``x = (p, v, r)`` moves as

    p_t = p_{t-1} + n_p,   v_t = 0,   r_t = r_{t-1} + n_r,   n ~ N(0, std^2 dt)

so over ``dt`` seconds the position spreads by ``position_std * sqrt(dt)`` whatever the frame rate.
It is the simplest model that fits cuetrack's ``MotionModel`` protocol; compare it with the
built-in ``constant_velocity`` (paper Eq. 8) by measurement (docs/how-to/add-a-motion-model.md).
"""

from __future__ import annotations

import math

import numpy as np

from cuetrack import ConfigError
from cuetrack_edge_cue.random_walk_params import RandomWalkParams

POSITION, VELOCITY, RADIUS = slice(0, 3), slice(3, 6), 6  # the columns of cuetrack's (N, 7) states


class RandomWalkMotion:
    """Brownian motion of the head centre and radius; velocities are kept at zero."""

    def __init__(self, params: RandomWalkParams) -> None:
        self.params = params

    def propagate(self, states: np.ndarray, dt: float, rng: np.random.Generator) -> np.ndarray:
        """``(N, 7) float64`` states ``dt`` seconds later; ``states`` is not modified.

        One ``(N, 4)`` standard-normal draw per call from ``rng`` (the filter's own stream), so
        runs are reproducible from the run seed.
        """
        scale = math.sqrt(max(float(dt), 0.0))
        out = np.array(states, dtype=np.float64)  # a copy: the input stays untouched
        noise = rng.standard_normal((out.shape[0], 4)) * scale
        out[:, POSITION] += self.params.position_std * noise[:, :3]
        out[:, VELOCITY] = 0.0
        radius = out[:, RADIUS] + self.params.radius_std * noise[:, 3]
        out[:, RADIUS] = np.clip(radius, self.params.min_radius, self.params.max_radius)
        return out


def build_random_walk(params: RandomWalkParams, context: object = None) -> RandomWalkMotion:
    """Factory registered as motion model ``random_walk``: ``factory(params, context)``."""
    where = getattr(context, "path", "") or "random_walk"
    if not (params.position_std >= 0 and params.radius_std >= 0):
        raise ConfigError(f"{where}: position_std and radius_std must be >= 0")
    if not 0 < params.min_radius <= params.max_radius:
        raise ConfigError(
            f"{where}: need 0 < min_radius <= max_radius, got {params.min_radius}, {params.max_radius}"
        )
    return RandomWalkMotion(params)
