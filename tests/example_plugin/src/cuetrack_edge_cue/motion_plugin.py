"""The hook that registers the example motion model ``random_walk`` (thin: no heavy imports)."""

from __future__ import annotations

from cuetrack import hookimpl
from cuetrack_edge_cue.random_walk_params import RandomWalkParams


@hookimpl
def cuetrack_register_motion_models(register):
    register(
        "random_walk",
        "cuetrack_edge_cue.random_walk:build_random_walk",
        schema=RandomWalkParams,
        summary="random walk of the head centre and radius, no velocity (example plugin)",
    )
