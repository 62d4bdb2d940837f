"""The paper's bottom-up method (Sec. 6) as a tracker: each frame's triangulated face, nothing else.

Every frame: faces in every camera (``detector``: MTCNN by default, or Viola-Jones; over the
whole image, or inside skin regions and the whole image where those find none, :class:`~cuetrack.vision.guided_face_search.GuidedFaceSearch`), the geometrically best
combination of one box per camera triangulated with the lens distortion undone. No smoothing, no
memory: the estimate is NaN in a frame without a consistent face, and jumps with the detections.
"""

from __future__ import annotations

from typing import Any

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Estimate, Frame
from cuetrack.vision.face_search import FaceSearchConfig
from cuetrack.vision.guided_face_search import GuidedFaceSearch
from cuetrack_plugins.skin.default_model import default_skin_model
from cuetrack_plugins.triangulation_raw.params import TriangulationRawParams


class TriangulationRawTracker:
    """Per-frame face triangulation (paper Sec. 6, Eqs. 20-22), no state between frames.

    Parameters
    ----------
    rig : Rig
        Two or more calibrated cameras.
    params : TriangulationRawParams
    skin_model : object with ``skin_mask(bgr, threshold)``, optional

    Notes
    -----
    ``state`` is ``"tracking"`` in a frame with a face, else ``"detecting"`` before the first
    face and ``"lost"`` after it. ``extra``: ``n_views`` and ``search`` (1: skin-gated boxes with
    the whole image where those are empty, 2: with the whole images of every camera added).
    """

    def __init__(self, rig: Rig, params: TriangulationRawParams, skin_model: Any = None) -> None:
        if rig.n_cameras < 2:
            raise ConfigError(
                f"tracker 'triangulation_raw' needs two or more cameras, the rig has {rig.n_cameras}"
            )
        self.rig = rig
        self.params = params
        self.config = FaceSearchConfig.from_params(params)
        if skin_model is None:  # the skin plugin's shipped model
            skin_model = default_skin_model()
        self.search = GuidedFaceSearch(
            self.config,
            skin_model=skin_model,
            whole_image_fallback=params.whole_image_fallback,
            rig=rig,
        )
        self.reset()

    def reset(self) -> None:
        """Forget whether a face was seen (the only state)."""
        self._ever_detected = False

    def step(self, frame: Frame) -> Estimate:
        """Consume one frame, return its triangulated face (or no estimate)."""
        match, level = self.search.find(frame, self.rig)
        if match is None:
            return Estimate.none(state="lost" if self._ever_detected else "detecting")
        self._ever_detected = True
        return Estimate(
            position=match.position.copy(),
            radius=match.radius,
            state="tracking",
            extra={"n_views": float(match.n_views), "search": float(level)},
        )


def build(params: TriangulationRawParams, context: Any) -> TriangulationRawTracker:
    """Factory of the ``triangulation_raw`` tracker: ``context.rig`` is the camera rig."""
    if context.rig is None:
        raise ConfigError("tracker 'triangulation_raw' needs a camera rig (none in the context)")
    return TriangulationRawTracker(context.rig, params)
