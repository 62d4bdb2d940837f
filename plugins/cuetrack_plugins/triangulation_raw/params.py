"""Parameters of the ``triangulation_raw`` tracker (light: no OpenCV import)."""

from __future__ import annotations

from dataclasses import dataclass

from cuetrack.vision.face_search_config import FaceSearchConfig


@dataclass
class _TrackerName:
    _name: str = "triangulation_raw"


# Field order: ``_name`` first (as in every tracker schema), then the face-search fields.
@dataclass
class TriangulationRawParams(FaceSearchConfig, _TrackerName):
    """Parameters of the ``triangulation_raw`` tracker (the paper's bottom-up method as it is).

    The detection and matching fields are those of
    :class:`cuetrack.vision.face_search_config.FaceSearchConfig`.

    Attributes
    ----------
    whole_image_fallback : bool
        Search the whole image of a camera where the skin-gated search finds no face, and add
        the whole images' boxes when the boxes found give no consistent face (as
        ``triangulation_kalman``). False: the paper's skin-gated search alone.
    search_budget_px : int
        0 here (every camera searched in full in every frame): this tracker has no memory, so a
        search spread over frames would lose the faces of the frames it skips. A positive
        budget makes it fit a frame as ``triangulation_kalman`` does, at that cost.
    """

    whole_image_fallback: bool = True
    search_budget_px: int = 0
