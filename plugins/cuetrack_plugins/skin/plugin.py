"""Hook implementations of the skin plugin (thin: the cue's code, and cv2, load when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterCue
from cuetrack_plugins.skin.params import SkinCueParams


@hookimpl
def cuetrack_register_cues(register: RegisterCue) -> None:
    register(
        "skin",
        "cuetrack_plugins.skin.cue:build_skin_cue",
        schema=SkinCueParams,
        summary="skin-colour probability at the projected head (Eq. 15; HS histogram, UCI-trained)",
    )
