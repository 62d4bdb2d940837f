"""The face cue: a face detected near the cloud in two or more cameras measures the head in 3D.

The colour cues say "skin here" and "this shirt below"; neither pins the head along the viewing
ray, and a fast reversal can leave the cloud sliding in depth with plausible colours in both
views. A frontal face found by Viola-Jones in two cameras and triangulated is a direct, if
intermittent, measurement of the head centre (the bottom-up baseline's only input). This cue runs
the detector only where the cloud projects (a few hundred pixels square instead of the image),
at the face sizes the cloud predicts, matches the boxes across cameras with the initialiser's
geometric checks, and scores each particle by its distance ``d`` to the triangulated head centre:

    log L = log(exp(-max_penalty) + exp(-d^2 / (2 sigma^2)))

robust on purpose: a wrong detection (a distractor's face) costs at most ``max_penalty``. Where
no face is found (turned away, occluded, profile) the cue adds nothing and the colour cues carry
the track. A cloud far from a detected face makes the step's evidence drop by up to
``max_penalty``, which the particle filter's loss criterion sees, and its re-detection restarts the
track at the face.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, ParticleViews, TargetInfo
from cuetrack.state import POSITION
from cuetrack.vision.detectors import make_face_detector
from cuetrack.vision.face_search import FaceMatch, match_faces
from cuetrack.vision.face_search_config import FaceSearchConfig
from cuetrack.vision.faces import search_reduced
from cuetrack_plugins.face_cue.params import FaceCueParams


def search_region(
    centres: np.ndarray, radii: np.ndarray, margin: float, width: int, height: int
) -> np.ndarray | None:
    """Bounding box of projected heads grown by ``margin`` radii, clipped to the image.

    Parameters
    ----------
    centres : (N, 2) float64
        Projected head centres (pixels) of the particles a camera sees.
    radii : (N,) float64
        Their projected head radii (pixels).

    Returns
    -------
    (4,) int ``x, y, w, h``, or None when the region is empty.
    """
    if centres.shape[0] == 0:
        return None
    grow = (1.0 + margin) * radii
    x0 = int(np.floor(max(np.min(centres[:, 0] - grow), 0.0)))
    y0 = int(np.floor(max(np.min(centres[:, 1] - grow), 0.0)))
    x1 = int(np.ceil(min(np.max(centres[:, 0] + grow), width)))
    y1 = int(np.ceil(min(np.max(centres[:, 1] + grow), height)))
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    return np.array([x0, y0, x1 - x0, y1 - y0])


class FaceDetectionCue:
    """Distance of each particle to the face triangulated near the cloud (see module doc)."""

    name = "face"

    def __init__(self, rig: Rig, params: FaceCueParams) -> None:
        for key in ("sigma", "max_penalty", "size_tolerance"):
            if not getattr(params, key) > 0:
                raise ConfigError(
                    f"tracker.cue_params.face.{key} must be > 0, got {getattr(params, key)}"
                )
        if params.size_tolerance < 1.0:
            raise ConfigError(
                f"tracker.cue_params.face.size_tolerance must be >= 1, got {params.size_tolerance}"
            )
        if params.every_frames < 1:
            raise ConfigError(
                f"tracker.cue_params.face.every_frames must be >= 1, got {params.every_frames}"
            )
        self.rig = rig
        self.params = params
        self.config = FaceSearchConfig.from_params(params)
        self.detector = make_face_detector(self.config, roi_pad=0.0)  # it crops its own region
        self._steps = 0
        self.last_match: FaceMatch | None = None

    def boxes(self, views: ParticleViews, frame: Frame) -> list[np.ndarray | None]:
        """Face boxes per camera inside the region the cloud covers (None: camera not searched)."""
        p = self.params
        out: list[np.ndarray | None] = []
        for cam, image in enumerate(frame.images):
            seen = views.visible[cam]
            if image is None or not np.any(seen):
                out.append(None)
                continue
            centres, radii = views.centres[cam][seen], views.radii[cam][seen]
            height, width = image.shape[:2]
            roi = search_region(centres, radii, p.search_margin, width, height)
            if roi is None:
                out.append(None)
                continue
            # A face box is about the head's diameter wide (see FaceSearchConfig.radius_from_faces);
            # the smallest window dominates the cascade's cost, so the range is the cloud's typical
            # projected size times the tolerance, not its extremes.
            diameter = 2.0 * float(np.median(radii))
            x, y, w, h = roi
            # A large face is found as well at a few dozen pixels: search a reduced copy, so the
            # cost does not grow with the face's size (a face 1 m from a 1280x720 camera).
            scale = min(1.0, p.face_px / diameter) if p.face_px > 0 else 1.0
            min_side = max(self.config.min_size, int(diameter * scale / p.size_tolerance))
            max_side = max(min_side + 1, int(np.ceil(diameter * scale * p.size_tolerance)))
            detect = partial(self.detector.detect, min_size=min_side, max_size=max_side)
            found = search_reduced(image[y : y + h, x : x + w], scale, detect)
            out.append(found + np.array([x, y, 0, 0], dtype=np.int32))  # detect merged duplicates
        return out

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        self._steps = 0

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """``(N,) float64``: robust Gaussian in the distance to the detected face; 0 without one."""
        n = views.states.shape[0]
        self._steps += 1
        self.last_match = None
        if (self._steps - 1) % self.params.every_frames:
            return np.zeros(n)
        positions = views.states[:, POSITION]
        prior = positions.mean(axis=0)
        spread = np.cov(positions.T) if n > 1 else np.zeros((3, 3))
        prior_cov = spread + np.eye(3) * self.params.sigma**2
        match = match_faces(
            self.rig, self.boxes(views, frame), self.config, prior=prior, prior_cov=prior_cov
        )
        if match is None:
            return np.zeros(n)
        self.last_match = match
        d2 = np.sum((positions - match.position) ** 2, axis=1)
        gauss = -0.5 * d2 / self.params.sigma**2
        return np.logaddexp(gauss, -self.params.max_penalty)


def build_face_cue(params: FaceCueParams, context: Any) -> FaceDetectionCue:
    """Factory registered as cue ``face``."""
    rig = getattr(context, "rig", None)
    if rig is None or rig.n_cameras < 2:
        raise ConfigError("cue 'face' needs a rig of two or more calibrated cameras")
    return FaceDetectionCue(rig, params)
