"""The hook that registers the example motion model ``random_walk`` (thin: no heavy imports)."""

from __future__ import annotations

from cuetrack import hookimpl
from cuetrack_edge_cue.random_walk_params import RandomWalkParams


def _build(params: RandomWalkParams, context):
    from cuetrack_edge_cue.random_walk import build_random_walk

    return build_random_walk(params, context)


@hookimpl
def cuetrack_register_motion_models(register):
    register(
        "random_walk",
        _build,
        schema=RandomWalkParams,
        summary="random walk of the head centre and radius, no velocity (example plugin)",
    )
