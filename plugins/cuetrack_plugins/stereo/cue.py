"""Stereo-consistency cue: does the particle's head look the same in every camera?

The paper's colour cues ask each camera separately whether the particle lands on skin and above
the right shirt. Both barely constrain depth: sliding a particle along the left camera's viewing
ray keeps it on the face in the left image and moves it only by the disparity change in the right
one (about 18 px per metre at 2.5 m with a 20 cm baseline), which is still on skin. Only two views
together measure depth: at the true 3D position, the surface around the head is the same surface
in both images; at a wrong depth the two cameras look at different things.

For every particle a small grid of 3D points is laid on a plane through the head centre, facing
the cameras (and a second grid on the torso below it). The grid is projected into each camera and
the grey values there are sampled from a blurred copy of the image (computed once per frame). The
score of a camera pair is the normalised cross-correlation (NCC) of the two sample vectors, and the
log likelihood is ``sharpness * (ncc - 1)`` summed over camera pairs, plus a Gaussian prior on the
head radius (which the colour cues do not constrain either).

Everything is vectorised over particles x samples; nothing loops over particles.
"""

from __future__ import annotations

from itertools import combinations

import cv2
import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, ParticleViews, TargetInfo
from cuetrack.state import POSITION, RADIUS
from cuetrack.vision import kernels
from cuetrack_plugins.stereo.params import StereoCueParams


class StereoConsistencyCue:
    """Normalised cross-correlation of the particle's patches across cameras (see module doc)."""

    name = "stereo"

    def __init__(self, rig: Rig, params: StereoCueParams) -> None:
        if params.grid < 2:
            raise ConfigError(f"tracker.cue_params.stereo.grid must be >= 2, got {params.grid}")
        if params.sharpness < 0:
            raise ConfigError(f"tracker.cue_params.stereo.sharpness must be >= 0, got {params.sharpness}")
        if not 0.0 < params.min_valid <= 1.0:
            raise ConfigError(f"tracker.cue_params.stereo.min_valid must be in (0, 1], got {params.min_valid}")
        self.rig = rig
        self.params = params
        g = np.linspace(-1.0, 1.0, params.grid)
        gx, gy = np.meshgrid(g, g)
        offsets = [np.stack([gx.ravel(), gy.ravel()], axis=1) * params.head_extent]
        if params.torso:
            # Torso square of side 2r' centred 2r' below the head centre (Eq. 16), in head radii.
            offsets.append(np.stack([gx.ravel(), gy.ravel() + 2.0], axis=1))
        self.patch_offsets = offsets  # list of (S, 2) in head radii, image-plane axes x right, y down
        self.offsets = np.concatenate(offsets, axis=0).astype(np.float32)
        bounds = np.cumsum([0] + [o.shape[0] for o in offsets])
        self.patch_slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self.pairs = list(combinations(range(rig.n_cameras), 2))
        self._frame_axes = self._patch_axes()

    def _patch_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Right and down unit vectors of a plane facing the cameras (reference frame)."""
        # The mean optical axis of all cameras, in reference coordinates.
        forward = np.mean([self.rig.R[c].T @ np.array([0.0, 0.0, 1.0]) for c in range(self.rig.n_cameras)], axis=0)
        forward /= np.linalg.norm(forward)
        down_ref = np.mean([self.rig.R[c].T @ np.array([0.0, 1.0, 0.0]) for c in range(self.rig.n_cameras)], axis=0)
        right = np.cross(down_ref, forward)
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return right, down

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        """Nothing to capture: the cue compares cameras with each other, frame by frame."""

    def patch_geometry(self, views: ParticleViews, cam: int) -> tuple[np.ndarray, np.ndarray]:
        """Every particle's patch frame in camera ``cam``: centres ``(N, 2)`` and axes ``(N, 2, 2)``.

        The patches are small (a head), so the projection is linearised at each particle's
        projected centre: two extra projections of N points per camera instead of N x S
        (lens distortion hardly changes across a head). ``axes[:, 0]`` and ``axes[:, 1]`` are
        the pixel vectors of one head radius along the patch's right and down directions; a
        sample at offset ``(ox, oy)`` (head radii) lies at ``centre + ox * axes[:, 0] + oy * axes[:, 1]``.
        Both float32.
        """
        states = views.states
        right, down = self._frame_axes
        r = states[:, RADIUS, None]
        pos = states[:, POSITION]
        camera = self.rig.cameras[cam]
        uv0 = views.centres[cam]  # (N, 2)
        both = np.concatenate([pos + r * right, pos + r * down])
        uv_rd, _ = camera.project(self.rig.to_camera(both, cam))
        n = pos.shape[0]
        axes = np.stack([uv_rd[:n] - uv0, uv_rd[n:] - uv0], axis=1).astype(np.float32)  # (N, 2, 2)
        return np.ascontiguousarray(uv0, dtype=np.float32), axes

    def sample_pixels(self, views: ParticleViews, cam: int) -> np.ndarray:
        """Pixel positions of every particle's patch samples in camera ``cam``: ``(N, S, 2) float32``."""
        u, v = kernels.patch_coordinates(*self.patch_geometry(views, cam), self.offsets)
        return np.stack([u, v], axis=2)

    def _view(self, frame: Frame, cam: int, views: ParticleViews) -> tuple | None:
        """What :func:`cuetrack.vision.kernels.pair_ncc` needs of camera ``cam``; None without an image.

        ``(uv0, axes, grey, origin, width, height)``: the patch frames and the blurred grey crop
        ``(h, w) float32`` whose top-left pixel is ``origin``. Only the part of the image that the
        samples cover is converted and blurred (the particle cloud is a small part of the
        image), so the cost does not grow with the image size. The crop has a margin of the
        blur's radius, so its values are those of the blurred full image.
        """
        image = frame.images[cam] if cam < frame.n_cameras else None
        if image is None:
            return None
        uv0, axes = self.patch_geometry(views, cam)
        h, w = image.shape[:2]
        box = kernels.patch_box(uv0, axes, self.offsets, w, h)
        if box is None:
            return uv0, axes, np.zeros((1, 1), np.float32), (0, 0), w, h
        sigma = self.params.blur_sigma_px
        pad = int(np.ceil(3 * sigma)) + 1
        y0, y1 = max(box[0] - pad, 0), min(box[1] + pad, h)
        x0, x1 = max(box[2] - pad, 0), min(box[3] + pad, w)
        return uv0, axes, blurred_grey(image[y0:y1, x0:x1], sigma), (y0, x0), w, h

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        n = views.n_particles
        states = views.states
        cams = [self._view(frame, c, views) for c in range(self.rig.n_cameras)]
        total = np.zeros(n)
        p = self.params
        for a, b in self.pairs:
            if cams[a] is None or cams[b] is None:
                total += p.sharpness * (p.unseen_ncc - 1.0)
                continue
            stacked = kernels.pair_ncc(cams[a], cams[b], self.offsets, self.patch_slices, p.min_valid)
            counted = np.isfinite(stacked)  # (patches, N), NaN where not comparable
            n_counted = counted.sum(axis=0)
            mean = np.where(counted, stacked, 0.0).sum(axis=0) / np.maximum(n_counted, 1)
            ncc = np.where(n_counted > 0, mean, p.unseen_ncc)
            total += p.sharpness * (ncc - 1.0)

        if p.radius_std > 0:
            total += -0.5 * ((states[:, RADIUS] - p.radius_mean) / p.radius_std) ** 2
        return total


def blurred_grey(crop: np.ndarray, sigma: float) -> np.ndarray:
    """``(h, w) float32`` grey values of a BGR (or grey) crop, Gaussian-blurred by ``sigma`` pixels."""
    grey = cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY) if crop.ndim == 3 else crop
    if sigma > 0:
        grey = cv2.GaussianBlur(grey, (0, 0), sigma)
    return np.ascontiguousarray(grey, dtype=np.float32)


def build_stereo_cue(params: StereoCueParams, context) -> StereoConsistencyCue:
    if context.rig is None:
        raise ConfigError("the stereo cue needs a camera rig")
    if context.rig.n_cameras < 2:
        raise ConfigError("the stereo cue needs two or more cameras; drop it from tracker.cues for one camera")
    return StereoConsistencyCue(context.rig, params)
