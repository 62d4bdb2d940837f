"""Head-outline cue: is there an edge along the particle's projected head outline?

The colour cues are blob cues: the skin cue's disk is as skin-coloured on the chin and neck as on
the face, and hair is not skin, so a particle slightly below the head scores as well as one on
it (measured: the estimate sits 2-3 cm low on rendered heads and low on the face on the real
recording). The outline of a head against what is behind it does not slide: Birchfield ("Elliptical
head tracking using intensity gradients and color histograms", CVPR 1998) pairs a colour cue with
the image gradient along the head's elliptical outline for exactly this reason. The outline is
there whichever way the head is turned.

For every particle and camera, ``samples`` points are laid on an ellipse around the projected
head centre: ``width`` head radii wide, ``width * aspect`` tall, its vertical axis the projection
of the rig's down direction (so a rolled camera sees a rolled ellipse). At each point the image
gradient ``g`` (Sobel of the blurred grey image, grey levels per pixel, bilinear) is compared with
the ellipse's outward normal ``n``:

    score = sum_k |n_k . g_k| / sum_k (|g_k| + gradient_floor)

1 for a strong edge along the whole outline, about 2/pi for strong texture of every orientation,
near 0 for a flat image (the floor). The log-likelihood is ``sharpness * (score - 1)`` summed over
cameras; a camera that cannot see the particle (fewer than ``min_valid`` of its points inside the
image) contributes ``-sharpness``, the worst value (see :mod:`cuetrack.vision.cue_utils`).

The cue is a few pixels wide in each image, far sharper than a predicted cloud: weighed with the
other cues it leaves almost all weight on one particle and loses fast motion. cuetrack therefore
uses it as a *refining* cue (``tracker.refine.cues=[outline]``, the default), weighed after the
others in annealed layers (:meth:`cuetrack.filtering.sir.SIRCore.refine`;
measured in docs/explanation/measured-defaults.md, section 9).

The gradient is computed once per camera and frame, over the rectangle the outlines cover
(:class:`GradientCache`, shared by the layers of a step); the sums over the outline points are
a compiled loop (:func:`cuetrack_plugins.outline.kernels.outline_sums`, numpy twin without numba).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, ParticleViews, TargetInfo
from cuetrack.state import POSITION
from cuetrack_plugins.outline import kernels
from cuetrack_plugins.outline.params import OutlineCueParams


def ellipse_pattern(samples: int, width: float, aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """Points and outward unit normals of the head outline in head-radius units.

    Returns
    -------
    points : (K, 2) float64
        ``(right, down)`` coefficients of each point, in head radii.
    normals : (K, 2) float64
        The outward normal's ``(right, down)`` coefficients (unit length in that orthonormal frame).
    """
    theta = np.arange(samples) * (2.0 * np.pi / samples)
    a, b = width, width * aspect
    points = np.stack([a * np.cos(theta), b * np.sin(theta)], axis=1)
    normals = np.stack([np.cos(theta) / a, np.sin(theta) / b], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return points, normals


def image_gradient(crop: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """``(h, w) float32`` x and y gradients (grey levels per pixel) of a BGR or grey crop."""
    grey = cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY) if crop.ndim == 3 else crop
    grey = np.asarray(grey, dtype=np.float32)
    if sigma > 0:
        grey = cv2.GaussianBlur(grey, (0, 0), sigma)
    # Sobel 3x3 weighs the central difference by 4 x 2 pixels: / 8 gives grey levels per pixel.
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
    return gx, gy


class GradientCache:
    """One camera's image gradient on one frame, over a rectangle that grows as it is asked for.

    Kept in ``frame.cache``: the annealing layers of a step score clouds that cover nearly the
    same pixels, so the gradient is computed once per frame, over the first request's rectangle
    grown by ``margin`` pixels, and again only when a later request leaves it. Each crop is
    filtered with a border of the filters' reach, so its values are those of the whole image's
    gradient.
    """

    def __init__(self, image: np.ndarray, sigma: float, margin: int = 16) -> None:
        self.image, self.sigma, self.margin = image, float(sigma), int(margin)
        # OpenCV's Gaussian kernel for float images reaches 4 sigma; Sobel one pixel more.
        self.pad = int(math.ceil(4.0 * self.sigma)) + 2 if self.sigma > 0 else 2
        self.box: tuple[int, int, int, int] | None = None  # y0, y1, x0, x1 (exclusive ends)
        self.gx = self.gy = np.zeros((0, 0), np.float32)

    def covering(
        self, y0: int, y1: int, x0: int, x1: int
    ) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
        """``gx, gy`` over a rectangle containing rows ``y0..y1-1`` and columns ``x0..x1-1``, and its origin."""
        h, w = self.image.shape[:2]
        y0, y1, x0, x1 = max(y0, 0), min(y1, h), max(x0, 0), min(x1, w)
        box = self.box
        if box is None or y0 < box[0] or y1 > box[1] or x0 < box[2] or x1 > box[3]:
            if box is not None:  # grow: the union of what was asked for
                y0, y1, x0, x1 = min(y0, box[0]), max(y1, box[1]), min(x0, box[2]), max(x1, box[3])
            m = self.margin
            box = (max(y0 - m, 0), min(y1 + m, h), max(x0 - m, 0), min(x1 + m, w))
            cy0, cy1 = max(box[0] - self.pad, 0), min(box[1] + self.pad, h)
            cx0, cx1 = max(box[2] - self.pad, 0), min(box[3] + self.pad, w)
            gx, gy = image_gradient(np.ascontiguousarray(self.image[cy0:cy1, cx0:cx1]), self.sigma)
            inner = (slice(box[0] - cy0, box[1] - cy0), slice(box[2] - cx0, box[3] - cx0))
            self.gx, self.gy = np.ascontiguousarray(gx[inner]), np.ascontiguousarray(gy[inner])
            self.box = box
        return self.gx, self.gy, (box[0], box[2])


class HeadOutlineCue:
    """Gradient along the projected head ellipse (see module doc)."""

    name = "outline"

    def __init__(self, rig: Rig, params: OutlineCueParams) -> None:
        self.rig = rig
        self.params = params
        self.points, self.normals = ellipse_pattern(params.samples, params.width, params.aspect)
        down = np.mean([rig.image_down(c) for c in range(rig.n_cameras)], axis=0)
        self.down = down / np.linalg.norm(down)  # the rig's mean image-down, reference frame
        self.unseen_log_lik = -float(params.sharpness)

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        """Nothing to capture: the outline is measured frame by frame."""

    def image_down(self, views: ParticleViews, cam: int) -> np.ndarray:
        """``(N, 2)`` pixel vector of one head radius down at every particle in camera ``cam``.

        The image direction of the rig's down direction at the head centre (the pinhole
        projection's derivative there: a rolled camera sees it turned, a head off-axis slightly
        tilted), so the outline stands upright in the room, scaled to the projected head radius.
        Lens distortion across a head is ignored, as the radius does (Eq. 10).
        """
        pc = self.rig.to_camera(views.states[:, POSITION], cam)  # (N, 3)
        d = self.rig.R[cam] @ self.down  # the down direction in camera coordinates
        with np.errstate(divide="ignore", invalid="ignore"):
            tilt = d[2] / pc[:, 2]
            du = d[0] - pc[:, 0] * tilt
            dv = d[1] - pc[:, 1] * tilt
            scale = views.radii[cam] / np.hypot(du, dv)
        return np.stack([du * scale, dv * scale], axis=1)

    def outline(self, views: ParticleViews, cam: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every particle's outline points and normals in camera ``cam``.

        Returns
        -------
        u, v : (N, K) float64
            Pixel positions of the outline points.
        normals : (N, K, 2) float64
            Outward unit normals in the image.
        """
        u, v, nx, ny = kernels.outline_geometry(
            views.centres[cam], self.image_down(views, cam), self.points, self.normals
        )
        return u, v, np.stack([nx, ny], axis=2)

    def scores(self, frame: Frame, cam: int, views: ParticleViews) -> np.ndarray:
        """``(N,) float64`` outline score of every particle in camera ``cam`` (NaN: not scored).

        NaN where the camera cannot see the particle or fewer than ``min_valid`` of its outline
        points fall inside the image.
        """
        down = self.image_down(views, cam)
        # The farthest an outline point lies from its centre (|down| is the projected radius).
        reach = views.radii[cam] * (self.params.width * max(self.params.aspect, 1.0))
        ok = views.visible[cam] & np.isfinite(views.centres[cam]).all(axis=1) & np.isfinite(reach)
        if not np.any(ok):
            return np.full(views.n_particles, np.nan)
        uv0 = np.where(ok[:, None], views.centres[cam], np.nan)
        # The rectangle every outline point lies in (+1: bilinear reads the next pixel too).
        lo = np.floor(np.min(uv0[ok] - reach[ok, None], axis=0)).astype(int)
        hi = np.ceil(np.max(uv0[ok] + reach[ok, None], axis=0)).astype(int) + 2
        gx, gy, origin = self._gradient(frame, cam).covering(
            int(lo[1]), int(hi[1]), int(lo[0]), int(hi[0])
        )
        sums = kernels.outline_sums(uv0, down, self.points, self.normals, gx, gy, origin)
        aligned, magnitude, count = sums[:, 0], sums[:, 1], sums[:, 2]
        score = aligned / np.maximum(magnitude + self.params.gradient_floor * count, 1e-12)
        return np.where(ok & (count >= self.params.min_valid * self.points.shape[0]), score, np.nan)

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """``(N,) float64`` ``sharpness * (score - 1)`` summed over cameras; finite everywhere."""
        total = np.zeros(views.n_particles)
        for cam in range(self.rig.n_cameras):
            image = frame.images[cam] if cam < frame.n_cameras else None
            if image is None or not np.any(views.visible[cam]):
                total += self.unseen_log_lik
                continue
            if kernels.enabled():
                self._add_compiled(total, frame, cam, views)
                continue
            score = self.scores(frame, cam, views)
            total += np.where(
                np.isfinite(score), self.params.sharpness * (score - 1.0), self.unseen_log_lik
            )
        return total

    def _gradient(self, frame: Frame, cam: int) -> GradientCache:
        """The camera's :class:`GradientCache` of this frame (shared by the layers of a step)."""
        image = frame.images[cam]
        return frame.cache.get(
            ("outline_gradient", cam, self.params.blur_sigma_px),
            lambda: GradientCache(image, self.params.blur_sigma_px),  # type: ignore[arg-type]
        )

    def _add_compiled(
        self, total: np.ndarray, frame: Frame, cam: int, views: ParticleViews
    ) -> None:
        """:meth:`scores` and the log likelihood of camera ``cam`` added to ``total`` ``(N,)``,
        by two compiled loops instead of some forty array operations (the same numbers)."""
        p = self.params
        down, uv0, ok, box = kernels.outline_prepare(
            self.rig.to_camera(views.states[:, POSITION], cam),
            self.rig.R[cam] @ self.down,
            views.radii[cam],
            views.centres[cam],
            views.visible[cam],
            p.width * max(p.aspect, 1.0),
        )
        if not box[0] < np.inf:  # no particle is scored in this camera
            total += self.unseen_log_lik
            return
        lo = np.floor(box[:2]).astype(int)
        hi = np.ceil(box[2:]).astype(int) + 2
        gx, gy, origin = self._gradient(frame, cam).covering(
            int(lo[1]), int(hi[1]), int(lo[0]), int(hi[0])
        )
        kernels.add_outline_log_lik(
            total,
            uv0,
            down,
            self.points,
            self.normals,
            gx,
            gy,
            origin,
            p.gradient_floor,
            p.min_valid * self.points.shape[0],
            p.sharpness,
            self.unseen_log_lik,
        )


def validate(params: OutlineCueParams) -> None:
    """Raise ConfigError (naming the key and value) for unusable parameters."""
    where = "tracker.cue_params.outline"
    if not isinstance(params.samples, int) or params.samples < 4:
        raise ConfigError(f"{where}.samples = {params.samples!r}: must be an integer >= 4")
    for key in ("width", "aspect"):
        value = getattr(params, key)
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{where}.{key} = {value!r}: must be > 0")
    for key in ("blur_sigma_px", "gradient_floor", "sharpness"):
        value = getattr(params, key)
        if not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"{where}.{key} = {value!r}: must be finite and >= 0")
    if not 0.0 < params.min_valid <= 1.0:
        raise ConfigError(f"{where}.min_valid = {params.min_valid!r}: must be in (0, 1]")


def build_outline_cue(params: OutlineCueParams, context: object = None) -> HeadOutlineCue:
    """Factory registered as cue ``outline``."""
    validate(params)
    rig = getattr(context, "rig", None)
    if rig is None:
        raise ConfigError("cue 'outline' needs a calibrated rig")
    return HeadOutlineCue(rig, params)
