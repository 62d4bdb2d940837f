"""Constant-velocity motion with additive Gaussian noise (paper Eq. 8).

A particle ``x = (p, v, r)`` moves as

    p_t = p_{t-1} + dt * v_{t-1} + n_p
    v_t = v_{t-1}               + n_v
    r_t = r_{t-1}               + n_r

with independent zero-mean Gaussian noise on every component and ``dt`` the time between the two
frames (from their timestamps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.state import POSITION, RADIUS, STATE_DIM, VELOCITY

NOISE_PER = ("second", "frame")


@dataclass
class ConstantVelocityParams:
    """Parameters of the ``constant_velocity`` motion model.

    The paper's "0.96 m, 1.44 m/s, 0.48 m" cannot be per-frame metres (metre-scale noise per
    frame cannot track a head); these are starting points, to be tuned by measurement.

    Attributes
    ----------
    position_std : float
        m/sqrt(s): 5 cm over one second of pure diffusion, about 2 cm per frame at 6 fps.
    velocity_std : float
        m/s/sqrt(s): lets a head go from rest to walking pace within a second or two.
    radius_std : float
        m/sqrt(s).
    min_radius, max_radius : float
        Head radius limits in metres.
    noise_per : str
        ``"second"`` (std per sqrt(second), frame-rate independent) or ``"frame"`` (the paper's
        literal per-step noise).
    """

    position_std: float = 0.1
    velocity_std: float = 1.0
    radius_std: float = 0.01
    min_radius: float = 0.05
    max_radius: float = 0.2
    noise_per: str = "second"
    jump_fraction: float = 0.1
    """Share of particles whose noise is ``jump_scale`` times wider in a step (heavy tail)."""
    jump_scale: float = 3.0


class ConstantVelocityMotion:
    """Eq. 8 with noise that scales with the frame interval.

    Noise scaling (``noise_per``)
    -----------------------------
    ``"second"`` (default): the standard deviations are per square-root second. Each component
    is a random walk, so over ``dt`` seconds its increment has standard deviation
    ``std * sqrt(dt)``: two steps of ``dt/2`` add the same variance as one step of ``dt``. The
    same configuration therefore means the same motion at 6 fps and at 30 fps, and a dropped
    frame (a doubled ``dt``) widens the cloud as much as two steps would. With per-frame noise
    (the paper's literal reading) the spread per second would grow with the frame rate, so every
    camera rate would need its own tuning.

    ``"frame"``: the paper's literal per-step noise, ``std`` per step whatever ``dt`` is.

    Radius
    ------
    The radius is reflected at ``min_radius`` and ``max_radius``: a step that would leave the
    interval by ``d`` lands ``d`` inside it (repeatedly, if the noise is wider than the
    interval). Reflection keeps the random walk's density smooth near the limits instead of
    piling particles onto them, as clipping would; values already inside are unchanged.

    Parameters
    ----------
    params : ConstantVelocityParams, optional
        The noise (``position_std`` m/sqrt(s), ``velocity_std`` m/s/sqrt(s), ``radius_std``
        m/sqrt(s), or per frame with ``noise_per="frame"``), the radius limits in metres and the
        heavy tail (``jump_fraction``, ``jump_scale``); None: the defaults.
    """

    def __init__(self, params: ConstantVelocityParams | None = None) -> None:
        params = params if params is not None else ConstantVelocityParams()
        position_std, velocity_std, radius_std = (
            params.position_std,
            params.velocity_std,
            params.radius_std,
        )
        min_radius, max_radius, noise_per = params.min_radius, params.max_radius, params.noise_per
        jump_fraction, jump_scale = params.jump_fraction, params.jump_scale
        stds = {
            "position_std": position_std,
            "velocity_std": velocity_std,
            "radius_std": radius_std,
        }
        for key, value in stds.items():
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{key} must be finite and >= 0, got {value}")
        if not (
            math.isfinite(min_radius)
            and math.isfinite(max_radius)
            and 0 <= min_radius <= max_radius
        ):
            raise ValueError(
                f"need 0 <= min_radius <= max_radius, got {min_radius} and {max_radius}"
            )
        if noise_per not in NOISE_PER:
            raise ValueError(f"noise_per must be one of {NOISE_PER}, got {noise_per!r}")
        self.position_std = float(position_std)
        self.velocity_std = float(velocity_std)
        self.radius_std = float(radius_std)
        self.min_radius = float(min_radius)
        self.max_radius = float(max_radius)
        self.noise_per = noise_per
        if not (0.0 <= jump_fraction <= 1.0 and jump_scale >= 1.0):
            raise ValueError(
                f"need 0 <= jump_fraction <= 1 and jump_scale >= 1, got {jump_fraction}, {jump_scale}"
            )
        self.jump_fraction = float(jump_fraction)
        self.jump_scale = float(jump_scale)
        # Per-column standard deviation for one unit of noise time (a second or a frame).
        self._std = np.empty(STATE_DIM, dtype=np.float64)
        self._std[POSITION] = self.position_std
        self._std[VELOCITY] = self.velocity_std
        self._std[RADIUS] = self.radius_std

    def noise_std(self, dt: float) -> np.ndarray:
        """``(7,)`` standard deviation of the noise added over a step of ``dt`` seconds."""
        scale = math.sqrt(dt) if self.noise_per == "second" else 1.0
        return self._std * scale

    def propagate(self, states: np.ndarray, dt: float, rng: np.random.Generator) -> np.ndarray:
        """Move every particle ``dt`` seconds ahead.

        Parameters
        ----------
        states : (N, 7) float64
            ``x y z vx vy vz r``; not modified.
        dt : float
            Seconds since the previous frame, ``>= 0``.
        rng : np.random.Generator
            Draws one ``(N, 7)`` standard-normal array per call.

        Returns
        -------
        (N, 7) float64
            New states.
        """
        states = np.asarray(states, dtype=np.float64)
        if states.ndim != 2 or states.shape[1] != STATE_DIM:
            raise ValueError(f"states must be (N, {STATE_DIM}), got shape {states.shape}")
        dt = float(dt)
        if not (math.isfinite(dt) and dt >= 0):
            raise ValueError(f"dt must be finite and >= 0, got {dt}")
        noise = rng.standard_normal(states.shape) * self.noise_std(dt)
        if self.jump_fraction > 0:
            # Heavy-tailed process noise: a few particles explore a sudden change of motion
            # that the narrow bulk would need many frames to follow.
            jumpers = rng.random(states.shape[0]) < self.jump_fraction
            noise[jumpers] *= self.jump_scale
        out = states + noise  # a new array: the input stays untouched
        out[:, POSITION] += dt * states[:, VELOCITY]
        out[:, RADIUS] = _reflect(out[:, RADIUS], self.min_radius, self.max_radius)
        return out

    def __repr__(self) -> str:
        return (
            f"ConstantVelocityMotion(position_std={self.position_std}, "
            f"velocity_std={self.velocity_std}, radius_std={self.radius_std}, "
            f"min_radius={self.min_radius}, max_radius={self.max_radius}, "
            f"noise_per={self.noise_per!r})"
        )


def _reflect(r: np.ndarray, low: float, high: float) -> np.ndarray:
    """Fold values into ``[low, high]`` by reflecting at both limits as often as needed."""
    width = high - low
    if width <= 0:
        return np.full_like(r, low)
    # Reflection at both ends is periodic with period 2 * width: fold once into [0, 2 width),
    # then mirror the upper half.
    y = np.mod(r - low, 2 * width)
    y = np.where(y > width, 2 * width - y, y)
    return low + y


def build_constant_velocity(params: ConstantVelocityParams, context: Any) -> ConstantVelocityMotion:
    """Factory for the registry: ``ConstantVelocityParams`` -> :class:`ConstantVelocityMotion`.

    An unusable value is a :class:`~cuetrack.errors.ConfigError` naming the config path.
    """
    where = getattr(context, "path", "") or "motion"
    try:
        return ConstantVelocityMotion(params)
    except ValueError as exc:
        raise ConfigError(f"config '{where}': {exc}") from None
