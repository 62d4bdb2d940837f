"""Hook implementations of the triangulation_kalman plugin (thin: OpenCV and filterpy load when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterTracker
from cuetrack_plugins.triangulation_kalman.params import TriangulationKalmanParams


@hookimpl
def cuetrack_register_trackers(register: RegisterTracker) -> None:
    register(
        "triangulation_kalman",
        "cuetrack_plugins.triangulation_kalman.tracker:build",
        schema=TriangulationKalmanParams,
        summary="bottom-up baseline: faces triangulated every frame, constant-velocity Kalman smoothing",
    )
