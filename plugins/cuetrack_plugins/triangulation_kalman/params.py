"""Parameters of the ``triangulation_kalman`` baseline tracker (light: no OpenCV import)."""

from __future__ import annotations

from dataclasses import dataclass

from cuetrack.vision.face_search_config import FaceSearchConfig


@dataclass
class _TrackerName:
    _name: str = "triangulation_kalman"


# Bases are listed so that dataclass field order (reverse MRO) puts ``_name`` first, as in every
# tracker schema, then the shared face-search fields, then this tracker's own.
@dataclass
class TriangulationKalmanParams(FaceSearchConfig, _TrackerName):
    """Parameters of the ``triangulation_kalman`` tracker (bottom-up, Kalman-smoothed).

    The detection and matching fields (``skin_threshold`` ... ``same_face_distance``) are inherited
    from :class:`cuetrack.vision.face_search_config.FaceSearchConfig`, as in the
    ``face_detection`` initialiser, so that both see the same faces.

    Attributes
    ----------
    whole_image_fallback : bool
        Where the skin-gated search finds no face in a camera, search its whole image; where the
        boxes found give no consistent face, add the whole images' boxes in every camera. The
        skin regions then only speed the search up and never lose a face the detector finds.
    near_search : bool
        While tracking, search first in a window around the predicted face in every camera
        (:meth:`cuetrack.vision.guided_face_search.GuidedFaceSearch.near`), and the full search
        only where that finds no accepted face.
    full_search_every : int
        Also run the full search every this many frames while tracking (0: only when the near
        search fails).
    measurement_std : float
        Isotropic measurement noise floor (metres), added to the ray-geometry covariance.
    centre_std : float
        Face-box centre jitter in face widths; with the viewing geometry it gives each
        measurement's covariance (large along the rays, small across). 0: isotropic only.
    accel_std : float
        White-noise acceleration of the constant-velocity model (m/s^2).
    initial_velocity_std : float
        Velocity uncertainty when a track starts (m/s).
    gate_chi2 : float
        Innovation gate: a face whose squared Mahalanobis distance to the prediction (innovation
        covariance ``P + R``) exceeds this is not used (3 degrees of freedom; 16.27 is the 99.9 %
        quantile). Among the faces inside the gate the geometrically best one (reprojection
        error, size agreement between views) updates the track.
    max_coast_s : float
        Predict through frames without (accepted) detections for at most this long; then the
        track is dropped and restarts at the best face of that frame or a later one, wherever it
        is.

    Defaults were chosen on the simulator's ``walk`` (seed 0, 180 frames at 15 fps, 1.6-3.9 m)
    and checked on the caliscope recording: two-view box centres there reproject within a median
    0.03 face widths (``centre_std``); a walking head turns within half a second, so coasting
    longer mostly extrapolates past it (``max_coast_s`` 1.0 s: mean error 0.10 m, 0.5 s: 0.05 m);
    ``accel_std`` 2 -> 4 m/s^2 cut the lag (mean error 0.062 -> 0.049 m at 0.05 face widths).
    """

    whole_image_fallback: bool = True
    near_search: bool = True
    full_search_every: int = 0
    measurement_std: float = 0.01
    centre_std: float = 0.03
    accel_std: float = 4.0
    initial_velocity_std: float = 0.5
    gate_chi2: float = 16.27
    max_coast_s: float = 0.5
