"""Hook implementations of the stereo plugin (thin: the cue's code, and cv2, load when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterCue
from cuetrack_plugins.stereo.params import StereoCueParams


@hookimpl
def cuetrack_register_cues(register: RegisterCue) -> None:
    register(
        "stereo",
        "cuetrack_plugins.stereo.cue:build_stereo_cue",
        schema=StereoCueParams,
        summary="cross-camera consistency (NCC of head/torso patches) + head-radius prior: fixes depth",
    )
