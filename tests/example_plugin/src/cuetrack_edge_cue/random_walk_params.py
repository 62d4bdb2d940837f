"""Parameters of the ``random_walk`` motion model (light: imported when cuetrack discovers plugins)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RandomWalkParams:
    """Parameters of the ``random_walk`` motion model (``tracker.motion_params.random_walk.*``)."""

    position_std: float = 0.3
    """Position noise, metres per square-root second (the spread of one second of motion)."""
    radius_std: float = 0.01
    """Head-radius noise, metres per square-root second."""
    min_radius: float = 0.05
    """Smallest head radius, metres (the radius is clipped to [min_radius, max_radius])."""
    max_radius: float = 0.2
    """Largest head radius, metres."""
