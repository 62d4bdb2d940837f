"""Hook implementations of the face_detection plugin (thin: OpenCV loads when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterInitialiser
from cuetrack_plugins.face_detection.params import FaceDetectionParams


@hookimpl
def cuetrack_register_initialisers(register: RegisterInitialiser) -> None:
    register(
        "face_detection",
        "cuetrack_plugins.face_detection.initialiser:build",
        schema=FaceDetectionParams,
        summary="faces in every camera (MTCNN; or the paper's skin regions + Viola-Jones), triangulated (paper Sec. 6)",
    )
