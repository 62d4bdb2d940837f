"""Parameters of the ``face_detection`` initialiser (light: no OpenCV import)."""

from __future__ import annotations

from dataclasses import dataclass

from cuetrack.vision.face_search_config import FaceSearchConfig


@dataclass
class FaceDetectionParams(FaceSearchConfig):
    """Parameters of the ``face_detection`` initialiser.

    The detection and matching fields are inherited from
    :class:`cuetrack.vision.face_search_config.FaceSearchConfig` (see there); the fields below
    shape the starting particle set.

    Attributes
    ----------
    position_std, velocity_std, radius_std : float
        Standard deviations of the Gaussian noise of Eq. 23 (m, m/s, m). The position spread
        covers the triangulation's depth uncertainty (a few cm at 1-2 m over a 20 cm baseline).
    weight_std : float
        ``sigma`` of Eq. 24 (metres): log weight ``log N(d; 0, sigma^2)`` of a particle at distance
        ``d`` from ``x_f``.
    candidate_position_std : float
        Position spread (m) of the particles around an unconfirmed candidate (a skin blob matched
        across cameras, see ``candidates``): a blob's centre is a rougher measurement of the head
        than a face box (neck, the side of the face, a blob cut by the image border).
    """

    position_std: float = 0.05
    velocity_std: float = 0.1
    radius_std: float = 0.01
    weight_std: float = 0.05
    candidate_position_std: float = 0.15
