"""Hook implementations of the triangulation_raw plugin (thin: heavy imports live in the implementation)."""

from __future__ import annotations

from typing import Any

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack_plugins.triangulation_raw.params import TriangulationRawParams


def build_triangulation_raw(params: TriangulationRawParams, context: Any) -> Any:
    """Factory: imports OpenCV only when the tracker is actually built."""
    from cuetrack_plugins.triangulation_raw.tracker import build

    return build(params, context)


@hookimpl
def cuetrack_register_trackers(register: Any) -> None:
    register(
        "triangulation_raw",
        build_triangulation_raw,
        schema=TriangulationRawParams,
        summary="the paper's bottom-up method: faces triangulated every frame, no smoothing",
    )
