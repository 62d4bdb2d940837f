"""The edge cue: is there an image edge along the particle's projected head outline?

A head seen from a camera is a roughly circular blob whose outline (hair or face against the
background) is an intensity edge. For every particle and camera, ``K`` points are sampled on the
projected head circle ``centre + s r' (cos t_k, sin t_k)`` (``r'`` the projected radius, ``s``
``radius_scale``). At each point the grey image's gradient ``g`` (Sobel after a small Gaussian
blur) is compared with the circle's outward normal ``n``::

    score_k = |g . n| / sqrt(|g|^2 + g0^2)          in [0, 1)

The absolute value makes the cue indifferent to whether the head is darker or brighter than the
background; ``g0`` (``edge_scale``) saturates the magnitude, so a strong edge normal to the
circle scores almost 1, noise and edges across the circle score almost 0. Per camera the score is
the mean over the ``K`` points (points outside the image score 0) and the log-likelihood is
``gain * mean_score``, summed over cameras.

Unseen particles: a particle that a camera cannot see (``views.visible`` False: behind the
camera, centre outside the image, or no image this frame) or whose projected radius is not finite
gets score 0 in that camera, the worst value an in-view particle can get. So every value is finite
and drifting out of view is never rewarded (the convention of cuetrack's own cues); a camera
that sees no particle adds the same 0 to all of them and leaves the weights unchanged.

The gradient is computed once per frame and camera, and only where the particles' samples fall:
:class:`GradientField` (kept in ``frame.cache``) fills tiles of the gradient image on demand, each
from a crop padded by the filters' reach, so the values are exactly those of the whole-image
gradient whichever tiles were asked for first. The projected outline ignores lens distortion
across the head (it is a circle around the distorted centre): negligible at a head's size.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from cuetrack import ConfigError, Frame, ParticleViews, TargetInfo
from cuetrack_edge_cue.params import EdgeCueParams

TILE_PX = 32
"""Side of the tiles of the gradient image computed on demand."""
REMAP_MAX_ROWS = 16384


class GradientField:
    """The ``(H, W)`` gradient of one camera's blurred grey image, computed tile by tile on demand.

    Parameters
    ----------
    image : (H, W, 3) uint8 BGR or (H, W) uint8 grey
    blur_sigma_px : float
        Gaussian blur before Sobel; 0 for none.
    """

    def __init__(self, image: np.ndarray, blur_sigma_px: float) -> None:
        self.image = image
        self.height, self.width = int(image.shape[0]), int(image.shape[1])
        self.blur_sigma_px = float(blur_sigma_px)
        self.blur_radius = int(math.ceil(3.0 * self.blur_sigma_px)) if self.blur_sigma_px > 0 else 0
        # Reach of blur + 3x3 Sobel: a crop padded by this gives exact values in its interior.
        self.pad = self.blur_radius + 1
        # (gx, gy) interleaved: one gather fetches both components of a pixel's gradient.
        self.gradient = np.zeros((self.height, self.width, 2), np.float32)
        self.done = np.zeros((-(-self.height // TILE_PX), -(-self.width // TILE_PX)), bool)

    def ensure(self, x0: int, y0: int, x1: int, y1: int) -> None:
        """Make the gradient exact over pixel columns ``x0..x1`` and rows ``y0..y1`` (inclusive)."""
        x0, x1 = max(int(x0), 0), min(int(x1), self.width - 1)
        y0, y1 = max(int(y0), 0), min(int(y1), self.height - 1)
        if x1 < x0 or y1 < y0:
            return
        tx0, tx1, ty0, ty1 = x0 // TILE_PX, x1 // TILE_PX, y0 // TILE_PX, y1 // TILE_PX
        if self.done[ty0 : ty1 + 1, tx0 : tx1 + 1].all():
            return
        # One filter call over the tiles' bounding box (recomputing a done tile gives equal values).
        px0, px1 = tx0 * TILE_PX, min((tx1 + 1) * TILE_PX, self.width)
        py0, py1 = ty0 * TILE_PX, min((ty1 + 1) * TILE_PX, self.height)
        cx0, cx1 = max(px0 - self.pad, 0), min(px1 + self.pad, self.width)
        cy0, cy1 = max(py0 - self.pad, 0), min(py1 + self.pad, self.height)
        crop = np.ascontiguousarray(self.image[cy0:cy1, cx0:cx1])  # a copy: no parent-ROI borders
        grey = cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY) if crop.ndim == 3 else crop
        grey = grey.astype(np.float32)
        if self.blur_radius:
            k = 2 * self.blur_radius + 1
            grey = cv2.GaussianBlur(
                grey, (k, k), self.blur_sigma_px, borderType=cv2.BORDER_REFLECT_101
            )
        # scale 1/8: the 3x3 Sobel kernel's weights sum to 8, so the result is grey levels per pixel.
        gx = cv2.Sobel(
            grey, cv2.CV_32F, 1, 0, ksize=3, scale=0.125, borderType=cv2.BORDER_REFLECT_101
        )
        gy = cv2.Sobel(
            grey, cv2.CV_32F, 0, 1, ksize=3, scale=0.125, borderType=cv2.BORDER_REFLECT_101
        )
        inner = (slice(py0 - cy0, py1 - cy0), slice(px0 - cx0, px1 - cx0))
        self.gradient[py0:py1, px0:px1, 0] = gx[inner]
        self.gradient[py0:py1, px0:px1, 1] = gy[inner]
        self.done[ty0 : ty1 + 1, tx0 : tx1 + 1] = True

    def sample(self, u: np.ndarray, v: np.ndarray, inside: np.ndarray) -> np.ndarray:
        """Bilinearly interpolated gradient at pixel positions; 0 where not ``inside``.

        Parameters
        ----------
        u, v : (M, K) float64
            Columns and rows; where ``inside``, within ``[0, W-1]`` and ``[0, H-1]``.
        inside : (M, K) bool

        Returns
        -------
        (M, K, 2) float64
            ``(gx, gy)`` in grey levels per pixel.
        """
        out = np.zeros((*u.shape, 2))
        if not inside.any():
            return out
        # Only the samples' bounding box (and the neighbours bilinear reads) need to be exact.
        self.ensure(
            int(np.floor(u[inside].min())),
            int(np.floor(v[inside].min())),
            int(np.floor(u[inside].max())) + 1,
            int(np.floor(v[inside].max())) + 1,
        )
        # cv2.remap interpolates both channels in C (to 1/32 px); -2 lands in its zero border.
        map_u = np.where(inside, u, -2.0).astype(np.float32)
        map_v = np.where(inside, v, -2.0).astype(np.float32)
        for start in range(0, u.shape[0], REMAP_MAX_ROWS):  # remap's maps must be < 32767 rows
            rows = slice(start, start + REMAP_MAX_ROWS)
            out[rows] = cv2.remap(
                self.gradient,
                map_u[rows],
                map_v[rows],
                cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=0,
            )
        return out


def gradient_field(frame: Frame, cam: int, blur_sigma_px: float) -> GradientField | None:
    """Camera ``cam``'s :class:`GradientField` of this frame (shared through ``frame.cache``)."""
    image = frame.images[cam] if cam < frame.n_cameras else None
    if image is None:
        return None
    key = (
        "cuetrack_edge_cue.gradient",
        cam,
        float(blur_sigma_px),
    )  # namespaced: the cache is shared
    return frame.cache.get(key, lambda: GradientField(image, blur_sigma_px))


class EdgeOutlineCue:
    """Gradient-at-the-outline likelihood (see the module docstring).

    Parameters
    ----------
    params : EdgeCueParams
        Validated parameters (:func:`validate`).
    """

    name = "edge"
    localises_head = True
    """Opts in to cuetrack's contract test that the true head outscores one 0.5 m away."""

    def __init__(self, params: EdgeCueParams) -> None:
        self.params = params
        angles = 2.0 * np.pi * np.arange(params.samples) / params.samples
        self.normals = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (K, 2), image axes
        self.unseen_score = 0.0

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        """Nothing to capture: the cue compares the image with a circle, no reference needed."""

    def camera_scores(self, views: ParticleViews, frame: Frame, cam: int) -> np.ndarray:
        """``(N,) float64`` mean outline score in ``[0, 1)`` of every particle in camera ``cam``."""
        n = views.n_particles
        scores = np.full(n, self.unseen_score)
        field = gradient_field(frame, cam, self.params.blur_sigma_px)
        if field is None:
            return scores
        centres, radii = views.centres[cam], views.radii[cam]
        with np.errstate(invalid="ignore"):
            seen = (
                views.visible[cam]
                & np.isfinite(centres).all(axis=1)
                & np.isfinite(radii)
                & (radii > 0)
            )
        if not seen.any():
            return scores
        r = radii[seen, None] * self.params.radius_scale  # (M, 1)
        u = centres[seen, 0:1] + r * self.normals[None, :, 0]  # (M, K)
        v = centres[seen, 1:2] + r * self.normals[None, :, 1]
        inside = (u >= 0) & (u <= field.width - 1) & (v >= 0) & (v <= field.height - 1)
        gradient = field.sample(u, v, inside)  # (M, K, 2); 0 outside the image
        along_normal = np.abs(np.einsum("mkc,kc->mk", gradient, self.normals))
        magnitude2 = np.einsum("mkc,mkc->mk", gradient, gradient)
        per_sample = along_normal / np.sqrt(magnitude2 + self.params.edge_scale**2)
        scores[seen] = per_sample.mean(axis=1)  # samples outside the image count as 0
        return scores

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """``(N,) float64``: ``gain * mean outline score`` summed over cameras; finite everywhere."""
        total = np.zeros(views.n_particles)
        for cam in range(views.visible.shape[0]):  # cameras only; particles are vectorised
            total += self.camera_scores(views, frame, cam)
        return self.params.gain * total


def validate(params: EdgeCueParams, where: str = "edge") -> None:
    """Raise :class:`cuetrack.ConfigError` naming the key and value of an unusable parameter."""
    if not (math.isfinite(params.gain) and params.gain >= 0.0):
        raise ConfigError(f"{where}.gain = {params.gain!r}: must be finite and >= 0")
    if params.samples < 3:
        raise ConfigError(f"{where}.samples = {params.samples!r}: must be >= 3")
    if not (math.isfinite(params.radius_scale) and 0.0 < params.radius_scale <= 3.0):
        raise ConfigError(f"{where}.radius_scale = {params.radius_scale!r}: must be in (0, 3]")
    if not (math.isfinite(params.edge_scale) and params.edge_scale > 0.0):
        raise ConfigError(f"{where}.edge_scale = {params.edge_scale!r}: must be > 0")
    if not (math.isfinite(params.blur_sigma_px) and 0.0 <= params.blur_sigma_px <= 10.0):
        raise ConfigError(f"{where}.blur_sigma_px = {params.blur_sigma_px!r}: must be in [0, 10]")


def build_edge_cue(params: EdgeCueParams, context: object = None) -> EdgeOutlineCue:
    """Factory registered as cue ``edge``: ``factory(params, context)``."""
    validate(params, getattr(context, "path", "") or "edge")
    return EdgeOutlineCue(params)
