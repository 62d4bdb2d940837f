"""Hook implementations of the edge-cue plugin.

Kept thin: cuetrack imports this module while it discovers plugins (``cuetrack-plugins``, every
command start), so the cue is named by a ``"module:factory"`` reference: OpenCV and the cue's
code load only when the cue is built.
"""

from __future__ import annotations

from cuetrack import hookimpl
from cuetrack_edge_cue.params import EdgeCueParams


@hookimpl
def cuetrack_register_cues(register):
    register(
        "edge",
        "cuetrack_edge_cue.cue:build_edge_cue",
        schema=EdgeCueParams,
        summary="image gradient along the projected head outline, normal to the circle (example plugin)",
    )
