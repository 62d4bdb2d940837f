"""Hook implementations of the face cue plugin (thin: the cue's code, and OpenCV, load when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterCue
from cuetrack_plugins.face_cue.params import FaceCueParams


@hookimpl
def cuetrack_register_cues(register: RegisterCue) -> None:
    register(
        "face",
        "cuetrack_plugins.face_cue.cue:build_face_cue",
        schema=FaceCueParams,
        summary="faces detected near the particle cloud, triangulated: a robust 3D measurement",
    )
