"""Hook implementations of the outline plugin (thin: the cue's code imports cv2 only when built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack_plugins.outline.params import OutlineCueParams


def _build(params, context):
    from cuetrack_plugins.outline.cue import build_outline_cue

    return build_outline_cue(params, context)


@hookimpl
def cuetrack_register_cues(register):
    register(
        "outline",
        _build,
        schema=OutlineCueParams,
        summary="image gradient along the projected head's elliptical outline (Birchfield 1998)",
    )
