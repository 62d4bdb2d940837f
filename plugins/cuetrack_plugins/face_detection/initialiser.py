"""The paper's automatic user detection as an initialiser (Sec. 6, Eqs. 20-24).

Faces in every camera (the default: MTCNN over the whole image; the paper's: Viola-Jones inside
skin regions, ``detector=haar use_skin_roi=true``) -> the geometrically consistent face
combination -> triangulated head centre ``x_f`` and radius ``r_0`` -> particles drawn around
``(x_f, v = 0, r_0)`` (Eq. 23) with log weights of a Gaussian in their distance to ``x_f`` (Eq. 24).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, Initialisation, TargetInfo
from cuetrack.state import POSITION, make_states
from cuetrack.vision.face_search import (
    FaceMatch,
    FaceSearch,
    FaceSearchConfig,
    match_candidates,
    valid_matches,
)
from cuetrack.vision.guided_face_search import GuidedFaceSearch, best_match, predicted_windows
from cuetrack_plugins.face_detection.params import FaceDetectionParams
from cuetrack_plugins.skin.default_model import default_skin_model


def draw_particles(
    position: np.ndarray,
    radius: float,
    n_particles: int,
    rng: np.random.Generator,
    position_std: float,
    velocity_std: float,
    radius_std: float,
    weight_std: float,
    min_radius: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]:
    """Starting particles around ``(x_f, 0, r_0)`` (Eq. 23) and their log weights (Eq. 24).

    Parameters
    ----------
    position : (3,) float64
        ``x_f``, reference metres.
    radius : float
        ``r_0``, metres.
    n_particles : int
    rng : numpy Generator
    position_std, velocity_std, radius_std, weight_std : float
        See :class:`FaceDetectionParams`.
    min_radius : float
        Radii are kept at least this large (a negative head radius has no meaning).

    Returns
    -------
    states : (N, 7) float64
    log_weights : (N,) float64
        ``log N(d_i; 0, weight_std^2)`` with ``d_i = |x_i - x_f|``.
    """
    noise = rng.standard_normal((n_particles, 7))
    scale = np.array([position_std] * 3 + [velocity_std] * 3 + [radius_std])
    states = make_states(np.asarray(position, dtype=np.float64).reshape(1, 3), None, radius)
    states = np.repeat(states, n_particles, axis=0) + noise * scale
    states[:, 6] = np.maximum(states[:, 6], min_radius)
    d2 = np.sum((states[:, POSITION] - np.asarray(position).reshape(1, 3)) ** 2, axis=1)
    log_weights = -0.5 * d2 / weight_std**2 - 0.5 * np.log(2.0 * np.pi * weight_std**2)
    return states, log_weights


def inside_border(boxes: np.ndarray, width: int, height: int, margin: int = 2) -> np.ndarray:
    """The boxes ``(K, 4)`` ``x, y, w, h`` not touching the image border: a blob cut by the
    border has its centre in the wrong place, and triangulating it gives a wrong depth."""
    boxes = np.asarray(boxes).reshape(-1, 4)
    x, y, w, h = boxes.T
    keep = (x >= margin) & (y >= margin) & (x + w <= width - margin) & (y + h <= height - margin)
    return boxes[keep]


class FaceDetectionInitialiser:
    """Finds the one visible person by face detection and triangulation; draws the particles.

    Parameters
    ----------
    rig : Rig
        Two or more calibrated cameras.
    params : FaceDetectionParams
    skin_model : object with ``skin_mask(bgr, threshold)``, optional
        Default: the skin plugin's shipped model (:func:`~cuetrack_plugins.skin.default_model.default_skin_model`).
    """

    def __init__(self, rig: Rig, params: FaceDetectionParams, skin_model: Any = None) -> None:
        if rig.n_cameras < 2:
            raise ConfigError(
                f"initialiser 'face_detection' needs two or more cameras, the rig has {rig.n_cameras}"
            )
        for key in ("position_std", "velocity_std", "radius_std", "weight_std"):
            if getattr(params, key) <= 0:
                raise ConfigError(f"initialiser 'face_detection': {key} must be > 0")
        self.rig = rig
        self.params = params
        if skin_model is None:  # the skin plugin's shipped model
            skin_model = default_skin_model()
        config = FaceSearchConfig.from_params(params)
        self.search = FaceSearch(config, skin_model=skin_model, rig=rig)
        # The search near a predicted head (for the particle filter's proposal).
        self.guided = GuidedFaceSearch(config, whole_image_fallback=False, gated=self.search)
        self.last_match: FaceMatch | None = None

    def detect(self, frame: Frame) -> FaceMatch | None:
        """The consistent face of ``frame`` in two or more cameras, or None."""
        match, _ = self.search.find(frame, self.rig)
        self.last_match = match
        return match

    def detect_near(
        self, frame: Frame, position: np.ndarray, cov: np.ndarray, radius: float
    ) -> FaceMatch | None:
        """The consistent face near a predicted head, or None.

        The detector runs only on a window around the prediction in every camera
        (:func:`~cuetrack.vision.guided_face_search.predicted_windows`, ``near_extent``), resized
        so that the expected face is ``near_face_px`` wide: a few milliseconds per camera
        instead of the whole image.
        """
        centres, widths, half_sides = predicted_windows(
            self.rig, position, cov, radius, self.params.near_extent
        )
        boxes = [
            None
            if frame.images[c] is None or not np.isfinite(widths[c])
            else self.guided.near(frame, c, centres[c], widths[c], half_sides[c])
            for c in range(self.rig.n_cameras)
        ]
        return best_match(valid_matches(self.rig, boxes, self.search.config))

    def initialise(
        self, frame: Frame, n_particles: int, rng: np.random.Generator
    ) -> Initialisation | None:
        """Return the starting particles, or None while no consistent face is found."""
        match = self.detect(frame)
        if match is None:
            return None
        return self._draw(match, n_particles, rng)

    def candidates(
        self, frame: Frame, n_particles: int, rng: np.random.Generator, limit: int = 4
    ) -> list[Initialisation]:
        """Unconfirmed hypotheses: skin blobs matched across cameras, best geometry first.

        No face detector confirms them (a person seen from the side has no frontal face), so
        they are only worth what a tracker's cues, with the targets of an earlier track, say of
        them: the particle filter uses them to re-acquire a lost person (``tracker.reacquire``).
        """
        boxes = [
            None if b is None else inside_border(b, image.shape[1], image.shape[0])  # type: ignore[union-attr]
            for b, image in zip(self.search.skin_boxes(frame), frame.images)
        ]
        matches = match_candidates(self.rig, boxes, self.search.config, limit)
        spread = self.params.candidate_position_std
        return [self._draw(m, n_particles, rng, spread) for m in matches]

    def _draw(
        self,
        match: FaceMatch,
        n_particles: int,
        rng: np.random.Generator,
        position_std: float | None = None,
    ) -> Initialisation:
        """Particles around a match, and the match's boxes.

        ``position_std`` (default: the params') is the particles' spread and their weights'
        ``sigma`` (Eq. 24), so a wider candidate cloud is not re-concentrated by its weights.
        """
        p = self.params
        states, log_weights = draw_particles(
            match.position,
            match.radius,
            n_particles,
            rng,
            p.position_std if position_std is None else position_std,
            p.velocity_std,
            p.radius_std,
            p.weight_std if position_std is None else position_std,
        )
        target = TargetInfo(
            position=match.position.copy(),
            radius=match.radius,
            face_boxes=[None if b is None else b.copy() for b in match.boxes],
        )
        return Initialisation(states=states, log_weights=log_weights, target=target)


def build(params: FaceDetectionParams, context: Any) -> FaceDetectionInitialiser:
    """Factory of the ``face_detection`` initialiser: ``context.rig`` is the camera rig."""
    if context.rig is None:
        raise ConfigError("initialiser 'face_detection' needs a camera rig (none in the context)")
    return FaceDetectionInitialiser(context.rig, params)
