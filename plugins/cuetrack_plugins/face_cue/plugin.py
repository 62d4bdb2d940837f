"""Hook implementations of the face cue plugin (thin: OpenCV is imported when the cue is built)."""

from __future__ import annotations

from typing import Any

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack_plugins.face_cue.params import FaceCueParams


def _build(params: FaceCueParams, context: Any) -> Any:
    from cuetrack_plugins.face_cue.cue import build_face_cue

    return build_face_cue(params, context)


@hookimpl
def cuetrack_register_cues(register: Any) -> None:
    register(
        "face",
        _build,
        schema=FaceCueParams,
        summary="Viola-Jones faces near the particle cloud, triangulated: a robust 3D measurement",
    )
