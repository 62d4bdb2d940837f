"""Parameters of the ``face`` cue (light: no OpenCV import)."""

from __future__ import annotations

from dataclasses import dataclass

from cuetrack.vision.face_search_config import FaceSearchConfig


@dataclass
class FaceCueParams(FaceSearchConfig):
    """Parameters of the ``face`` cue (``tracker.cue_params.face.*``).

    The detection and matching fields are inherited from
    :class:`cuetrack.vision.face_search_config.FaceSearchConfig`. The search here runs in the
    region the particle cloud covers, at full resolution, so the skin-region fields
    (``use_skin_roi``, ``skin_*``, ``roi_pad``) and ``max_detect_width`` do not apply.

    Attributes
    ----------
    sigma : float
        Standard deviation (metres) of the triangulated face position as a measurement of the
        head centre.
    max_penalty : float
        The most (natural log units) a particle far from the detected face loses: the cue is
        robust, ``log(exp(-max_penalty) + exp(-d^2 / (2 sigma^2)))``, so one wrong detection
        cannot empty the cloud.
    every_frames : int
        Detect on every this-many-th tracking frame (1: every frame); other frames add nothing.
    search_margin : float
        The search region per camera is the bounding box of the visible particles' projected heads
        grown by this many projected head radii on every side.
    size_tolerance : float
        Face boxes are searched between ``2 r / size_tolerance`` and ``2 r * size_tolerance``
        pixels wide, ``r`` the median projected head radius of the cloud.
    face_px : float
        The search region is scaled down so that the expected face is about this many pixels
        wide (never up); 0: always at full resolution.
    """

    sigma: float = 0.06
    max_penalty: float = 8.0
    every_frames: int = 1
    search_margin: float = 1.0
    size_tolerance: float = 2.0
    face_px: float = 48.0
