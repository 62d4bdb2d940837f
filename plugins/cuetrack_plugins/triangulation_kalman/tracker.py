"""The paper's bottom-up baseline: faces detected and triangulated in every frame.

Each frame: Viola-Jones faces (inside skin regions) in every camera, the consistent face
combination triangulated (the same code as the ``face_detection`` initialiser). The paper uses
these points as they are (``smoothing=False``: its jumping track). With ``smoothing=True`` a
constant-velocity Kalman filter (filterpy) smooths them, using the time between frames as ``dt``,
an innovation gate that rejects outlier detections, and prediction through frames without
detections for up to ``max_coast_s``; after that the track is dropped and restarts at the next
detection.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Estimate, Frame
from cuetrack.vision.face_search import FaceMatch, FaceSearch, FaceSearchConfig
from cuetrack_plugins.skin.default_model import default_skin_model
from cuetrack_plugins.triangulation_kalman.params import TriangulationKalmanParams

# Measurement matrix: the filter observes the position part of (x, y, z, vx, vy, vz).
_H = np.hstack([np.eye(3), np.zeros((3, 3))])


def constant_velocity_model(dt: float, accel_std: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition ``F`` and process noise ``Q`` (both ``(6, 6)``) of state ``x y z vx vy vz``.

    ``Q`` is filterpy's piecewise white-noise acceleration model with variance ``accel_std^2``.
    """
    F = np.eye(6)
    F[:3, 3:] = dt * np.eye(3)
    Q = Q_discrete_white_noise(dim=2, dt=dt, var=accel_std**2, block_size=3, order_by_dim=False)
    return F, Q


class TriangulationKalmanTracker:
    """Bottom-up tracker: per-frame face triangulation, optionally Kalman-smoothed.

    Parameters
    ----------
    rig : Rig
        Two or more calibrated cameras.
    params : TriangulationKalmanParams
    skin_model : object with ``skin_mask(bgr, threshold)``, optional
        Defaults to the packaged skin model (when ``use_skin_roi``).

    Notes
    -----
    ``step`` returns ``Estimate`` with ``state``:

    - ``"detecting"``: no face has been found since the start (or :meth:`reset`);
    - ``"tracking"``: a detection this frame, or a prediction within ``max_coast_s`` of the last
      accepted one (``extra["coasting"] = 1``);
    - ``"lost"``: the track was dropped (no estimate) and waits for the next detection.

    ``extra`` also carries ``n_views`` (cameras of the chosen face), ``gated`` (1 when a
    detection was rejected by the innovation gate) and ``mahalanobis2``.
    """

    def __init__(self, rig: Rig, params: TriangulationKalmanParams, skin_model: Any = None) -> None:
        if rig.n_cameras < 2:
            raise ConfigError(
                f"tracker 'triangulation_kalman' needs two or more cameras, the rig has {rig.n_cameras}"
            )
        for key in ("measurement_std", "accel_std", "initial_velocity_std", "gate_chi2"):
            if getattr(params, key) <= 0:
                raise ConfigError(f"tracker 'triangulation_kalman': {key} must be > 0")
        if params.centre_std < 0 or params.max_coast_s < 0:
            raise ConfigError(
                "tracker 'triangulation_kalman': centre_std and max_coast_s must be >= 0"
            )
        self.rig = rig
        self.params = params
        if skin_model is None:  # the skin plugin's shipped model
            skin_model = default_skin_model()
        self.search = FaceSearch(FaceSearchConfig.from_params(params), skin_model=skin_model)
        self.reset()

    def reset(self) -> None:
        """Forget the track; the next frame starts from detection."""
        self._kf: KalmanFilter | None = None
        self._t_prev: float | None = None
        self._t_update = float("nan")
        self._radius = float("nan")
        self._ever_detected = False

    # -- helpers ---------------------------------------------------------------------------

    def _measurement_cov(self, match: FaceMatch) -> np.ndarray:
        return match.covariance(self.params.centre_std, self.params.measurement_std)

    def _start(self, match: FaceMatch, t: float) -> None:
        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.x = np.concatenate([match.position, np.zeros(3)]).reshape(6, 1)
        kf.P = np.zeros((6, 6))
        kf.P[:3, :3] = self._measurement_cov(match)
        kf.P[3:, 3:] = self.params.initial_velocity_std**2 * np.eye(3)
        kf.H = _H.copy()
        self._kf = kf
        self._t_update = t
        self._radius = match.radius

    def _estimate(self, state: str, **extra: float) -> Estimate:
        assert self._kf is not None
        x = self._kf.x[:, 0]
        return Estimate(
            position=x[:3].copy(),
            velocity=x[3:].copy(),
            radius=self._radius,
            state=state,
            extra={k: float(v) for k, v in extra.items()},
        )

    def _not_found(self) -> Estimate:
        return Estimate.none(state="lost" if self._ever_detected else "detecting")

    # -- the step ------------------------------------------------------------------------------

    def step(self, frame: Frame) -> Estimate:
        """Consume one frame, return this frame's estimate."""
        t = float(frame.timestamp)
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        self._t_prev = t

        if not self.params.smoothing:
            # The paper's raw bottom-up method: each frame's triangulated face, nothing else.
            match, _ = self.search.find(frame, self.rig)
            if match is None:
                return self._not_found()
            self._ever_detected = True
            return Estimate(
                position=match.position.copy(),
                radius=match.radius,
                state="tracking",
                extra={"n_views": float(match.n_views)},
            )

        if self._kf is None:
            match, _ = self.search.find(frame, self.rig)
            if match is None:
                return self._not_found()
            self._ever_detected = True
            self._start(match, t)
            return self._estimate("tracking", n_views=match.n_views, coasting=0, gated=0)

        kf = self._kf
        if dt > 0:  # equal timestamps: no time passed, nothing to predict
            F, Q = constant_velocity_model(dt, self.params.accel_std)
            kf.predict(F=F, Q=Q)
        prior = kf.x[:3, 0]
        prior_cov = kf.P[:3, :3] + self.params.measurement_std**2 * np.eye(3)
        match, _ = self.search.find(frame, self.rig, prior=prior, prior_cov=prior_cov)

        gated, d2, n_views = 0, float("nan"), 0
        if match is not None:
            R = self._measurement_cov(match)
            innovation = match.position - prior
            S = kf.P[:3, :3] + R
            d2 = float(innovation @ np.linalg.solve(S, innovation))
            if d2 <= self.params.gate_chi2:
                kf.update(match.position, R=R)
                self._t_update = t
                self._radius = match.radius
                n_views = match.n_views
            else:
                gated = 1

        if t - self._t_update > self.params.max_coast_s:
            # Coasted too long: drop the track; a detection in this very frame restarts it.
            self._kf = None
            restart = self.search.find(frame, self.rig)[0] if match is not None else None
            if restart is None:
                return Estimate.none(state="lost")
            self._start(restart, t)
            return self._estimate("tracking", n_views=restart.n_views, coasting=0, gated=0)

        coasting = int(self._t_update < t)
        return self._estimate(
            "tracking", n_views=n_views, coasting=coasting, gated=gated, mahalanobis2=d2
        )


def build(params: TriangulationKalmanParams, context: Any) -> TriangulationKalmanTracker:
    """Factory of the ``triangulation_kalman`` tracker: ``context.rig`` is the camera rig."""
    if context.rig is None:
        raise ConfigError("tracker 'triangulation_kalman' needs a camera rig (none in the context)")
    return TriangulationKalmanTracker(context.rig, params)
