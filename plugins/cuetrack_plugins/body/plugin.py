"""Hook implementations of the body plugin (thin: the cue's code, and cv2, load when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterCue
from cuetrack_plugins.body.params import BodyCueParams


@hookimpl
def cuetrack_register_cues(register: RegisterCue) -> None:
    register(
        "body",
        "cuetrack_plugins.body.cue:build_body_cue",
        schema=BodyCueParams,
        summary="HSV histogram of the torso below the head vs the target's (Eqs. 16-18, Bhattacharyya)",
    )
