"""The skin colour cue (paper Eq. 15): is the projected head skin-coloured?

Per camera, ``p(S | x)`` is the skin model's probability at the particle's projected head centre
(``mode="centre"``, the paper) or the mean over a fixed pattern of points in the projected head
disk (``mode="disk"``): a single pixel is a noisy measurement (eyes, nostrils, highlights), the
disk mean is smoother at almost no cost. The log-likelihood is ``weight * log(max(p, floor))``,
summed over cameras; a camera that cannot see a particle contributes ``weight * log(floor)``,
the worst value an in-view particle can get (see :mod:`cuetrack.vision.cue_utils`).

Only the sampled pixels are looked up (``N * disk_samples`` per camera) in the frame's shared HSV
image, which is cheaper than a full skin-probability image for a few hundred particles.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.interfaces import Frame, ParticleViews, TargetInfo
from cuetrack.vision.colour import LazyImage, frame_hsv_lazy
from cuetrack.vision.cue_utils import sum_over_cameras, unit_disk_pattern
from cuetrack.vision.kernels import disk_table_mean
from cuetrack.vision.skin_model import SkinModel
from cuetrack_plugins.skin.default_model import default_skin_model
from cuetrack_plugins.skin.params import SkinCueParams

MODES = ("disk", "centre")


class SkinColourCue:
    """Skin-colour likelihood of the projected head (Eq. 15).

    Parameters
    ----------
    params : SkinCueParams
        Validated parameters (:func:`validate`; the defaults and their meaning live there).
    model : SkinModel
        The model ``params.model`` names (:func:`load_model`).
    """

    name = "skin"

    def __init__(self, params: SkinCueParams, model: SkinModel) -> None:
        self.params = params
        self.model = model
        self.mode = params.mode
        self.floor = float(params.floor)
        self.weight = float(params.weight)
        self.disk_scale = float(params.disk_scale)
        self.face_drop = float(params.face_drop)
        self.pattern = unit_disk_pattern(params.disk_samples if params.mode == "disk" else 1)
        # q_skin of every raw (H, S) byte pair, indexed by (H << 8) | S (the model's public lookup).
        keys = np.arange(65536)
        self.table = np.ascontiguousarray(
            model.probability_of_hsv(keys >> 8, keys & 255), dtype=np.float32
        )
        self.unseen_log_lik = self.weight * math.log(self.floor)

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        """Nothing to capture: the skin model is fixed."""

    def probabilities(
        self, hsv: LazyImage | np.ndarray, centres: np.ndarray, radii: np.ndarray
    ) -> np.ndarray:
        """Mean skin probability of each particle's sampled points in one image.

        Parameters
        ----------
        hsv : LazyImage (:func:`~cuetrack.vision.colour.frame_hsv_lazy`) or (H, W, 3) uint8 HSV
            Only the rectangle the samples cover is converted.
        centres : (N, 2) float64 projected head centres
        radii : (N,) float64 projected head radii (pixels)

        Returns
        -------
        (N,) float64; 0 where no sample falls inside the image.
        """
        if not isinstance(hsv, LazyImage):
            image = np.ascontiguousarray(hsv, dtype=np.uint8)
            hsv = LazyImage(
                image.shape[:2], 3, np.uint8, lambda y0, y1, x0, x1, out: image[y0:y1, x0:x1]
            )
        if self.face_drop:
            # The face is the lower part of the head (hair above): sample it there.
            centres = centres + np.stack([np.zeros_like(radii), self.face_drop * radii], axis=1)
        return disk_table_mean(hsv, centres, radii * self.disk_scale, self.pattern, self.table)

    def per_camera_log_likelihood(
        self, views: ParticleViews, frame: Frame
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(C, N)`` log-likelihoods and the ``(C, N)`` mask of where they apply."""
        n_cams, n = views.visible.shape
        values = np.full((n_cams, n), self.unseen_log_lik)
        observed = views.visible.copy()
        for cam in range(n_cams):  # cameras only; particles are vectorised
            hsv = frame_hsv_lazy(frame, cam)
            if hsv is None:
                observed[cam] = False
                continue
            prob = self.probabilities(hsv, views.centres[cam], views.radii[cam])
            values[cam] = self.weight * np.log(np.maximum(prob, self.floor))
        return values, observed

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """``(N,) float64`` log p(S | x) summed over cameras; finite everywhere."""
        values, observed = self.per_camera_log_likelihood(views, frame)
        return sum_over_cameras(values, observed, self.unseen_log_lik)


def load_model(spec: str, where: str) -> SkinModel:
    """``"default"`` or a path -> SkinModel (file problems are a one-line DataError naming it)."""
    if spec == "default":
        return default_skin_model()
    if not spec:
        raise ConfigError(
            f"{where}.model is empty: give 'default' or the path of a .npz skin model"
        )
    return SkinModel.load(Path(spec).expanduser())


def validate(params: SkinCueParams, where: str = "skin") -> None:
    """Raise ConfigError (naming the key and value) for unusable parameters."""
    if params.mode not in MODES:
        raise ConfigError(
            f"{where}.mode = {params.mode!r}: unknown skin cue mode; expected one of {', '.join(MODES)}"
        )
    if not isinstance(params.disk_samples, int) or params.disk_samples < 1:
        raise ConfigError(
            f"{where}.disk_samples = {params.disk_samples!r}: must be an integer >= 1"
        )
    if not (math.isfinite(params.disk_scale) and 0.0 < params.disk_scale <= 2.0):
        raise ConfigError(f"{where}.disk_scale = {params.disk_scale!r}: must be in (0, 2]")
    if not (math.isfinite(params.floor) and 0.0 < params.floor < 1.0):
        raise ConfigError(f"{where}.floor = {params.floor!r}: must be in (0, 1)")
    if not (math.isfinite(params.weight) and params.weight >= 0.0):
        raise ConfigError(f"{where}.weight = {params.weight!r}: must be finite and >= 0")
    if not (math.isfinite(params.face_drop) and -1.0 <= params.face_drop <= 1.0):
        raise ConfigError(
            f"{where}.face_drop = {params.face_drop!r}: must be in [-1, 1] (head radii)"
        )


def build_skin_cue(params: SkinCueParams, context: object = None) -> SkinColourCue:
    """Factory registered as cue ``skin``."""
    where = getattr(context, "path", "") or "skin"
    validate(params, where)
    return SkinColourCue(params, load_model(params.model, where))
