"""The face detector a :class:`~cuetrack.vision.face_search_config.FaceSearchConfig` names."""

from __future__ import annotations

import dataclasses

from cuetrack.errors import ConfigError
from cuetrack.vision.face_search_config import FaceSearchConfig
from cuetrack.vision.faces import FaceBoxDetector, FaceDetector
from cuetrack.vision.mtcnn import MtcnnDetector

#: ``detector`` values and their classes.
FACE_DETECTORS: dict[str, type[FaceDetector] | type[MtcnnDetector]] = {
    "haar": FaceDetector,
    "mtcnn": MtcnnDetector,
}


def make_face_detector(config: FaceSearchConfig, roi_pad: float | None = None) -> FaceBoxDetector:
    """The detector of ``config.detector``; ``roi_pad`` overrides the config's (a caller that
    crops its own regions passes 0).

    Raises
    ------
    ConfigError
        An unknown ``detector`` name.
    """
    cls = FACE_DETECTORS.get(config.detector)
    if cls is None:
        raise ConfigError(
            f"detector={config.detector!r}: unknown face detector; choose one of "
            f"{', '.join(FACE_DETECTORS)}"
        )
    if roi_pad is not None:
        config = dataclasses.replace(config, roi_pad=roi_pad)
    return cls(config)
