"""The body colour cue (paper Eqs. 16-18): does the torso below the head look like the target's?

Region ``R(x)`` is the square of side ``2 r'`` centred at ``(u_x, u_y + 2 r')`` (Eq. 16), ``r'``
the projected head radius. Its HSV histogram (Eq. 12: ``n_h * n_s`` hue-saturation bins plus
``n_v`` value bins) is compared to the camera's target histogram ``q*`` by the Bhattacharyya
distance ``D`` (Eq. 17); the log-likelihood is ``log N(D; 0, sigma^2)`` (Eq. 18).

The target of each camera is captured in :meth:`BodyHistogramCue.start` from the detected face box
``(x, y, w, h)`` (head centre ``(x + w/2, y + h/2)``, ``r' = w/2``). A camera without a face box
takes its target from the mean projection of the initial particles; a camera that had no image
(or whose region fell outside it) captures it the first frame it can. With ``adapt_rate > 0`` the
target follows slow appearance changes (Nummiaro et al. 2003): after each step the particle
filter calls :meth:`BodyHistogramCue.end_step` with the estimate, and ``q*`` moves towards the
estimate's histogram when that matches well (``D <= adapt_max_distance``).

A particle whose region a camera cannot see (not visible, or the region entirely outside the
image) gets the worst attainable value there, ``log N(1; 0, sigma^2)``: that of a region disjoint
from the target (see :mod:`cuetrack.vision.cue_utils`).
"""

from __future__ import annotations

import math

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.interfaces import Estimate, Frame, ParticleViews, TargetInfo
from cuetrack.vision.colour import (
    HsvBinning,
    bhattacharyya_distance,
    frame_bins_lazy,
    grid_bhattacharyya,
    grid_sample_bins,
    sample_histograms,
)
from cuetrack.vision.cue_utils import sum_over_cameras
from cuetrack_plugins.body.params import BodyCueParams

REGION_OFFSET_RADII = 2.0  # Eq. 16: the torso square is centred 2 r' below the head centre


def torso_regions(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 16: region centres ``(N, 2)`` and half sides ``(N,)`` from head centres and radii."""
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    region_centres = centres + np.stack([np.zeros_like(radii), REGION_OFFSET_RADII * radii], axis=1)
    return region_centres, radii


def face_box_head(box: np.ndarray) -> tuple[np.ndarray, float]:
    """Head centre ``(2,)`` and projected radius of a face box ``(x, y, w, h)``."""
    x, y, w, h = (float(v) for v in np.asarray(box).ravel()[:4])
    return np.array([x + w / 2.0, y + h / 2.0]), w / 2.0


class BodyHistogramCue:
    """Torso colour-histogram likelihood (Eqs. 16-18) with optional target adaptation.

    Parameters
    ----------
    params : BodyCueParams
        Validated parameters (:func:`validate`); the defaults live there.
    """

    name = "body"

    def __init__(self, params: BodyCueParams | None = None) -> None:
        params = BodyCueParams() if params is None else params
        self.params = params
        self.sigma2 = float(params.sigma2)
        self.n_h, self.n_s, self.n_v = int(params.n_h), int(params.n_s), int(params.n_v)
        self.s_min, self.v_min = float(params.s_min), float(params.v_min)
        self.binning = HsvBinning(self.n_h, self.n_s, self.n_v, self.s_min, self.v_min)
        self.n_bins = self.binning.n_bins
        self.samples_per_side = int(params.samples_per_side)
        self.adapt_rate = float(params.adapt_rate)
        self.adapt_max_distance = float(params.adapt_max_distance)
        self._log_norm = -0.5 * math.log(2.0 * math.pi * self.sigma2)
        self.unseen_log_lik = self.log_likelihood_of_distance(np.float64(1.0)).item()
        self.targets: list[np.ndarray | None] = []

    # -- pieces --------------------------------------------------------------------------------

    def log_likelihood_of_distance(self, distance: np.ndarray | np.float64) -> np.ndarray:
        """Eq. 18: ``log N(D; 0, sigma^2)``."""
        return -np.square(distance) / (2.0 * self.sigma2) + self._log_norm

    def _samples(
        self, frame: Frame, cam: int, centres: np.ndarray, radii: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Bins ``(N, K) uint16`` (``n_bins`` outside the image) and in-image counts ``(N,)``.

        None where the camera has no image. Only the rectangle the samples cover is converted
        and binned, once per frame for all cues (:func:`cuetrack.vision.colour.frame_bins_lazy`).
        """
        bins = frame_bins_lazy(frame, cam, self.binning)
        if bins is None:
            return None
        region_centres, half = torso_regions(centres, radii)
        return grid_sample_bins(bins, region_centres, half, self.samples_per_side)

    def histograms(
        self, frame: Frame, cam: int, centres: np.ndarray, radii: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Torso histograms ``(N, n_bins)`` and validity ``(N,)`` in camera ``cam`` (None: no image)."""
        samples = self._samples(frame, cam, centres, radii)
        if samples is None:
            return None
        sample_bins = samples[0]
        inside = sample_bins < self.n_bins
        return sample_histograms(np.minimum(sample_bins, self.n_bins - 1), inside, self.n_bins)

    def distances(
        self, frame: Frame, cam: int, centres: np.ndarray, radii: np.ndarray, target: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Bhattacharyya distances ``(N,)`` to ``target`` and validity ``(N,)`` (None: no image)."""
        bins = frame_bins_lazy(frame, cam, self.binning)
        if bins is None:
            return None
        region_centres, half = torso_regions(centres, radii)
        coefficient, n_inside = grid_bhattacharyya(
            bins, region_centres, half, self.samples_per_side, target
        )
        return np.sqrt(np.maximum(0.0, 1.0 - coefficient)), n_inside > 0

    def _capture(
        self, frame: Frame, cam: int, centre: np.ndarray, radius: float
    ) -> np.ndarray | None:
        if not (np.all(np.isfinite(centre)) and np.isfinite(radius) and radius > 0):
            return None
        result = self.histograms(
            frame, cam, np.asarray(centre, dtype=np.float64)[None, :], np.array([radius])
        )
        if result is None or not result[1][0]:
            return None
        return result[0][0]

    @staticmethod
    def _mean_projection(views: ParticleViews, cam: int) -> tuple[np.ndarray, float] | None:
        seen = views.visible[cam] & np.isfinite(views.radii[cam])
        if not np.any(seen):
            return None
        return views.centres[cam, seen].mean(axis=0), float(views.radii[cam, seen].mean())

    # -- the Cue protocol ----------------------------------------------------------------------

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        """Capture one target histogram per camera (face box, else the particles' mean projection)."""
        n_cams = views.visible.shape[0]
        boxes = list(target.face_boxes) if target.face_boxes is not None else []
        self.targets = [None] * n_cams
        for cam in range(n_cams):
            box = boxes[cam] if cam < len(boxes) else None
            head = face_box_head(box) if box is not None else self._mean_projection(views, cam)
            if head is not None:
                self.targets[cam] = self._capture(frame, cam, *head)

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """``(N,) float64`` sum over cameras of ``log N(D; 0, sigma^2)``; finite everywhere."""
        n_cams, n = views.visible.shape
        if len(self.targets) < n_cams:
            self.targets.extend([None] * (n_cams - len(self.targets)))
        values = np.full((n_cams, n), self.unseen_log_lik)
        observed = views.visible.copy()
        for cam in range(n_cams):  # cameras only; particles are vectorised
            if self.targets[cam] is None:
                head = self._mean_projection(views, cam)  # late capture (see the module docstring)
                if head is not None:
                    self.targets[cam] = self._capture(frame, cam, *head)
            target = self.targets[cam]
            result = (
                None
                if target is None
                else self.distances(frame, cam, views.centres[cam], views.radii[cam], target)
            )
            if result is None:
                observed[cam] = False
                continue
            distance, valid = result
            values[cam] = self.log_likelihood_of_distance(distance)
            observed[cam] &= valid
        return sum_over_cameras(values, observed, self.unseen_log_lik)

    def end_step(self, frame: Frame, estimate_views: ParticleViews, estimate: Estimate) -> None:
        """Nummiaro's target update ``q* <- (1 - a) q* + a q(E[x])`` where the estimate matches well."""
        if self.adapt_rate <= 0.0:
            return
        for cam, target in enumerate(self.targets):
            if (
                target is None
                or cam >= estimate_views.visible.shape[0]
                or not estimate_views.visible[cam, 0]
            ):
                continue
            result = self.histograms(
                frame, cam, estimate_views.centres[cam, :1], estimate_views.radii[cam, :1]
            )
            if result is None or not result[1][0]:
                continue
            hist = result[0]
            if float(bhattacharyya_distance(hist[0], target)) <= self.adapt_max_distance:
                updated = (1.0 - self.adapt_rate) * target + self.adapt_rate * hist[0]
                self.targets[cam] = updated / updated.sum()


def validate(params: BodyCueParams, where: str = "body") -> None:
    """Raise ConfigError (naming the key and value) for unusable parameters."""
    if not (math.isfinite(params.sigma2) and params.sigma2 > 0.0):
        raise ConfigError(f"{where}.sigma2 = {params.sigma2!r}: must be > 0")
    for key in ("n_h", "n_s", "n_v"):
        value = getattr(params, key)
        if not 1 <= value <= 256:
            raise ConfigError(f"{where}.{key} = {value!r}: must be in [1, 256]")
    if params.n_h > 180:
        raise ConfigError(f"{where}.n_h = {params.n_h!r}: at most 180 (OpenCV's 8-bit hues)")
    for key in ("s_min", "v_min"):
        value = getattr(params, key)
        if not 0.0 <= value <= 1.0:
            raise ConfigError(f"{where}.{key} = {value!r}: must be in [0, 1]")
    if params.samples_per_side < 1:
        raise ConfigError(f"{where}.samples_per_side = {params.samples_per_side!r}: must be >= 1")
    if not 0.0 <= params.adapt_rate <= 1.0:
        raise ConfigError(f"{where}.adapt_rate = {params.adapt_rate!r}: must be in [0, 1]")
    if not 0.0 <= params.adapt_max_distance <= 1.0:
        raise ConfigError(
            f"{where}.adapt_max_distance = {params.adapt_max_distance!r}: must be in [0, 1]"
        )


def build_body_cue(params: BodyCueParams, context: object = None) -> BodyHistogramCue:
    """Factory registered as cue ``body``."""
    validate(params, getattr(context, "path", "") or "body")
    return BodyHistogramCue(params)
