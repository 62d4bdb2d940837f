"""Bottom-up baseline: faces detected and triangulated every frame, Kalman-smoothed and gated.

Each frame: faces in every camera (``detector``: MTCNN by default, or Viola-Jones; near the
predicted face first, then over the whole image, or inside skin regions and then the whole image
where those find nothing:
:class:`~cuetrack.vision.guided_face_search.GuidedFaceSearch`), every geometrically consistent
combination of one box per camera triangulated (lens distortion undone,
:func:`~cuetrack.geometry.triangulation.triangulate_rays`), and a constant-velocity Kalman filter
(filterpy) updated with the best combination inside its innovation gate. Frames without an
accepted face are predicted through for up to ``max_coast_s``; then the track is dropped and
restarts at the next frame's best face, wherever it is.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Estimate, Frame
from cuetrack.vision.face_search import FaceMatch, FaceSearchConfig, valid_matches
from cuetrack.vision.guided_face_search import GuidedFaceSearch, best_match, predicted_windows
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


def mahalanobis2(innovation: np.ndarray, S: np.ndarray) -> float:
    """Squared Mahalanobis distance ``v^T S^-1 v`` of a ``(3,)`` innovation."""
    return float(innovation @ np.linalg.solve(S, innovation))


class TriangulationKalmanTracker:
    """Bottom-up tracker: per-frame face triangulation, Kalman-smoothed with a gate.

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
    - ``"tracking"``: an accepted face this frame, or a prediction within ``max_coast_s`` of the
      last one (``extra["coasting"] = 1``);
    - ``"lost"``: the track was dropped (no estimate) and waits for the next face.

    ``extra`` also carries ``n_views`` (cameras of the accepted face), ``gated`` (1 when faces
    were found but all outside the gate), ``mahalanobis2`` (of the accepted face, else of the
    nearest rejected one), ``search`` (0 near the prediction, 1 the full search, 2 with the
    whole images of every camera) and ``restarted`` (1 when the track restarted this frame).
    """

    def __init__(self, rig: Rig, params: TriangulationKalmanParams, skin_model: Any = None) -> None:
        name = params._name
        if rig.n_cameras < 2:
            raise ConfigError(
                f"tracker '{name}' needs two or more cameras, the rig has {rig.n_cameras}"
            )
        for key in ("measurement_std", "accel_std", "initial_velocity_std", "gate_chi2"):
            if getattr(params, key) <= 0:
                raise ConfigError(f"tracker '{name}': {key} must be > 0")
        for key in ("centre_std", "max_coast_s", "near_extent", "full_search_every"):
            if getattr(params, key) < 0:
                raise ConfigError(f"tracker '{name}': {key} must be >= 0")
        if params.near_face_px < 24:
            raise ConfigError(
                f"tracker '{name}': near_face_px must be >= 24 (the cascade's smallest face)"
            )
        self.rig = rig
        self.params = params
        if skin_model is None:  # the skin plugin's shipped model
            skin_model = default_skin_model()
        self.config = FaceSearchConfig.from_params(params)
        self.search = GuidedFaceSearch(
            self.config,
            skin_model=skin_model,
            whole_image_fallback=params.whole_image_fallback,
            rig=rig,
        )
        self.reset()

    def reset(self) -> None:
        """Forget the track; the next frame starts from detection."""
        self._kf: KalmanFilter | None = None
        self._t_prev: float | None = None
        self._t_update = float("nan")
        self._radius = float("nan")
        self._ever_detected = False
        self._frames_tracked = 0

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
        self._frames_tracked = 0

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

    def _predicted_views(self) -> tuple[list[np.ndarray], list[float], list[float]]:
        """Per camera: predicted face-box centre (pixels), expected box width and window half-side."""
        assert self._kf is not None
        return predicted_windows(
            self.rig, self._kf.x[:3, 0], self._kf.P[:3, :3], self._radius, self.params.near_extent
        )

    def _gated(
        self, boxes: list[np.ndarray | None], prior: np.ndarray, P: np.ndarray
    ) -> tuple[FaceMatch | None, float, int]:
        """The best match inside the gate (or None), its squared Mahalanobis distance (else the
        smallest of the rejected ones, NaN without matches) and the number of valid matches."""
        matches = valid_matches(self.rig, boxes, self.config)
        inside, d2_min = [], float("nan")
        for m in matches:
            d2 = mahalanobis2(m.position - prior, P + self._measurement_cov(m))
            if d2 <= self.params.gate_chi2:
                inside.append((m, d2))
            elif not d2 >= d2_min:  # also replaces NaN
                d2_min = d2
        if not inside:
            return None, d2_min, len(matches)
        match = best_match([m for m, _ in inside])
        return match, next(d2 for m, d2 in inside if m is match), len(matches)

    def _search_tracked(
        self, frame: Frame, prior: np.ndarray, P: np.ndarray
    ) -> tuple[FaceMatch | None, float, int, int]:
        """Near the prediction, then the full search, then the whole images: the first accepted
        face. Returns (match or None, mahalanobis2, search level, matches found)."""
        centres, widths, half_sides = self._predicted_views()
        full_frame = (
            self.params.full_search_every > 0
            and self._frames_tracked % self.params.full_search_every == 0
        )
        near: list[np.ndarray | None] | None = None
        d2, n_found = float("nan"), 0
        if self.params.near_search and not full_frame:
            near = [
                None
                if frame.images[c] is None
                else self.search.near(frame, c, centres[c], widths[c], half_sides[c])
                for c in range(self.rig.n_cameras)
            ]
            match, d2, n_found = self._gated(near, prior, P)
            if match is not None:
                return match, d2, 0, n_found
        full = self.search.full(frame, widths)
        if near is not None:  # keep the near boxes where they exist (found at the expected size)
            full = [n if n is not None and len(n) else f for n, f in zip(near, full)]
        match, d2_full, n_full = self._gated(full, prior, P)
        if match is not None or not self.search.whole_image_fallback:
            return match, d2_full, 1, n_full
        match, d2_union, n_union = self._gated(self.search.union(frame, widths), prior, P)
        return match, d2_union, 2, max(n_found, n_full, n_union)

    # -- the step ------------------------------------------------------------------------------

    def step(self, frame: Frame) -> Estimate:
        """Consume one frame, return this frame's estimate."""
        t = float(frame.timestamp)
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        self._t_prev = t

        if self._kf is None:
            match, level = self.search.find(frame, self.rig)
            if match is None:
                return self._not_found()
            self._ever_detected = True
            self._start(match, t)
            return self._estimate(
                "tracking", n_views=match.n_views, coasting=0, gated=0, search=level, restarted=1
            )

        kf = self._kf
        if dt > 0:  # equal timestamps: no time passed, nothing to predict
            F, Q = constant_velocity_model(dt, self.params.accel_std)
            kf.predict(F=F, Q=Q)
        self._frames_tracked += 1
        prior = kf.x[:3, 0].copy()
        P = kf.P[:3, :3].copy()
        match, d2, level, n_found = self._search_tracked(frame, prior, P)

        n_views = 0
        if match is not None:
            kf.update(match.position, R=self._measurement_cov(match))
            self._t_update = t
            self._radius = match.radius
            n_views = match.n_views
        elif t - self._t_update > self.params.max_coast_s:
            # Coasted too long: drop the track; the best face of this very frame restarts it.
            self._kf = None
            restart, level = self.search.find(frame, self.rig)  # the boxes are cached in the frame
            if restart is None:
                return Estimate.none(state="lost")
            self._start(restart, t)
            return self._estimate(
                "tracking",
                n_views=restart.n_views,
                coasting=0,
                gated=0,
                search=level,
                restarted=1,
            )

        return self._estimate(
            "tracking",
            n_views=n_views,
            coasting=int(match is None),
            gated=int(match is None and n_found > 0),
            mahalanobis2=d2,
            search=level,
            restarted=0,
        )


def build(params: TriangulationKalmanParams, context: Any) -> TriangulationKalmanTracker:
    """Factory of the ``triangulation_kalman`` tracker: ``context.rig`` is the camera rig."""
    if context.rig is None:
        raise ConfigError(f"tracker '{params._name}' needs a camera rig (none in the context)")
    return TriangulationKalmanTracker(context.rig, params)
