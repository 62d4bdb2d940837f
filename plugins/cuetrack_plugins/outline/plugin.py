"""Hook implementations of the outline plugin (thin: the cue's code, and cv2, load when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterCue
from cuetrack_plugins.outline.params import OutlineCueParams


@hookimpl
def cuetrack_register_cues(register: RegisterCue) -> None:
    register(
        "outline",
        "cuetrack_plugins.outline.cue:build_outline_cue",
        schema=OutlineCueParams,
        summary="image gradient along the projected head's elliptical outline (Birchfield 1998)",
    )
