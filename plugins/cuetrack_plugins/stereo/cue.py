"""Stereo-consistency cue: does the particle's head look the same in every camera?

The paper's colour cues ask each camera separately whether the particle lands on skin and above
the right shirt. Both barely constrain depth: sliding a particle along the left camera's viewing
ray keeps it on the face in the left image and moves it only by the disparity change in the right
one (about 18 px per metre at 2.5 m with a 20 cm baseline), which is still on skin. Only two views
together measure depth: at the true 3D position, the surface around the head is the same surface
in both images; at a wrong depth the two cameras look at different things.

For every particle a small grid of 3D points is laid on the head (and a second grid on the torso
below it): on a plane through the head centre facing the cameras, or, for cameras that look from
directions far apart, on the camera-facing half of the head's sphere, so that both cameras sample
the same points of the face (``surface``; on a plane, views 30 degrees apart compare points half
a head radius apart, and a wrong depth can correlate better). The grid is projected into each
camera and the grey values there are sampled from a blurred copy of the image (computed once per
frame). The score of a camera pair is the normalised cross-correlation (NCC) of the two sample vectors, and the
log likelihood is ``sharpness * (ncc - 1)`` summed over camera pairs, plus a Gaussian prior on the
head radius (which the colour cues do not constrain either).

Everything is vectorised over particles x samples; nothing loops over particles.
"""

from __future__ import annotations

import logging
from itertools import combinations

import cv2
import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, ParticleViews, TargetInfo
from cuetrack.state import POSITION, RADIUS
from cuetrack_plugins.stereo import kernels
from cuetrack_plugins.stereo.params import StereoCueParams

SURFACES = ("auto", "plane", "sphere")
log = logging.getLogger(__name__)


def largest_view_angle(rig: Rig) -> float:
    """The largest angle (degrees) between two cameras' optical axes."""
    axes = [rig.optical_axis(c) for c in range(rig.n_cameras)]
    cosines = [float(np.clip(a @ b, -1.0, 1.0)) for a, b in combinations(axes, 2)]
    return float(np.degrees(np.arccos(min(cosines)))) if cosines else 0.0


def resolve_surface(rig: Rig, surface: str, sphere_above_deg: float) -> str:
    """``plane`` or ``sphere``: ``auto`` is the sphere when the cameras look more than
    ``sphere_above_deg`` apart.

    A point a head radius in front of the centre's plane is seen by two cameras an angle
    ``a`` apart shifted against the plane by about ``r sin(a)``: 0.1 head radii at 5 degrees
    (the plane compares the same surface), half a head radius at 30 (it compares different
    points of the face, and another depth can correlate better).
    """
    if surface != "auto":
        return surface
    angle = largest_view_angle(rig)
    chosen = "sphere" if angle > sphere_above_deg else "plane"
    log.info("stereo cue: cameras up to %.1f degrees apart: %s surface", angle, chosen)
    return chosen


class StereoConsistencyCue:
    """Normalised cross-correlation of the particle's patches across cameras (see module doc)."""

    name = "stereo"

    def __init__(self, rig: Rig, params: StereoCueParams) -> None:
        if params.grid < 2:
            raise ConfigError(f"tracker.cue_params.stereo.grid must be >= 2, got {params.grid}")
        if params.sharpness < 0:
            raise ConfigError(
                f"tracker.cue_params.stereo.sharpness must be >= 0, got {params.sharpness}"
            )
        if not 0.0 < params.min_valid <= 1.0:
            raise ConfigError(
                f"tracker.cue_params.stereo.min_valid must be in (0, 1], got {params.min_valid}"
            )
        if not params.sphere_above_deg >= 0:
            raise ConfigError(
                f"tracker.cue_params.stereo.sphere_above_deg must be >= 0, got {params.sphere_above_deg}"
            )
        if params.surface not in SURFACES:
            raise ConfigError(
                f"tracker.cue_params.stereo.surface = {params.surface!r}: expected one of {', '.join(SURFACES)}"
            )
        self.params = params
        self.rig = rig
        self.surface = resolve_surface(rig, params.surface, params.sphere_above_deg)
        g = np.linspace(-1.0, 1.0, params.grid)
        gx, gy = np.meshgrid(g, g)
        gx, gy = gx.ravel(), gy.ravel()  # type: ignore[assignment]
        zeros = np.zeros_like(gx)
        if self.surface == "sphere":
            # The camera-facing half of the head's sphere: the grid points inside the head's
            # disk, each lifted towards the cameras to the sphere's surface (depth in head radii).
            rho2 = (gx**2 + gy**2) * params.head_extent**2
            keep = rho2 <= 1.0 + 1e-9
            head = np.stack(
                [
                    gx[keep] * params.head_extent,
                    gy[keep] * params.head_extent,
                    np.sqrt(np.maximum(1.0 - rho2[keep], 0.0)),
                ],
                axis=1,
            )
        else:
            head = np.stack([gx * params.head_extent, gy * params.head_extent, zeros], axis=1)
        offsets = [head]
        if params.torso:
            # Torso square of side 2r' centred 2r' below the head centre (Eq. 16), in head radii.
            offsets.append(np.stack([gx, gy + 2.0, zeros], axis=1))
        # list of (S, D) in head radii: image-plane x right, y down and (sphere) towards the
        # cameras; the plane has no depth offsets, so it keeps D = 2 (two axes per particle).
        self.dims = 3 if self.surface == "sphere" else 2
        self.patch_offsets = [o[:, : self.dims] for o in offsets]
        self.offsets = np.concatenate(self.patch_offsets, axis=0).astype(np.float32)
        bounds = np.cumsum([0] + [o.shape[0] for o in offsets])
        self.patch_slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self.pairs = list(combinations(range(rig.n_cameras), 2))
        self._frame_axes = self._patch_axes()

    def _patch_axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Right, down and towards-the-cameras unit vectors of a plane facing the cameras (reference frame)."""
        # The mean optical axis of all cameras, in reference coordinates.
        forward = np.mean([self.rig.optical_axis(c) for c in range(self.rig.n_cameras)], axis=0)
        forward /= np.linalg.norm(forward)
        down_ref = np.mean([self.rig.image_down(c) for c in range(self.rig.n_cameras)], axis=0)
        right = np.cross(down_ref, forward)
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return right, down, -forward

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        """Nothing to capture: the cue compares cameras with each other, frame by frame."""

    def patch_geometry(self, views: ParticleViews, cam: int) -> tuple[np.ndarray, np.ndarray]:
        """Every particle's patch frame in camera ``cam``: centres ``(N, 2)`` and axes ``(N, D, 2)``.

        The patches are small (a head), so the projection is linearised at each particle's
        projected centre: D extra projections of N points per camera instead of N x S (lens
        distortion hardly changes across a head). ``axes[:, 0]``, ``axes[:, 1]`` (and, for the
        sphere, ``axes[:, 2]``) are the pixel vectors of one head radius to the right, down (and
        towards the cameras); a sample at offset ``(ox, oy[, oz])`` (head radii) lies at
        ``centre + ox * axes[:, 0] + oy * axes[:, 1] [+ oz * axes[:, 2]]``. Both float32. The
        depth axis is what makes two cameras see a point in front of the centre at different
        places (its disparity).
        """
        states = views.states
        right, down, towards = self._frame_axes
        r = states[:, RADIUS, None]
        pos = states[:, POSITION]
        camera = self.rig.cameras[cam]
        uv0 = views.centres[cam]  # (N, 2)
        directions = (right, down, towards)[: self.dims]
        ends = np.concatenate([pos + r * d for d in directions])
        uv_ends, _ = camera.project(self.rig.to_camera(ends, cam))
        n = pos.shape[0]
        axes = np.stack([uv_ends[k * n : (k + 1) * n] - uv0 for k in range(self.dims)], axis=1)
        return np.ascontiguousarray(uv0, dtype=np.float32), axes.astype(np.float32)  # (N, D, 2)

    def sample_pixels(self, views: ParticleViews, cam: int) -> np.ndarray:
        """Pixel positions of every particle's patch samples in camera ``cam``: ``(N, S, 2) float32``."""
        u, v = kernels.patch_coordinates(*self.patch_geometry(views, cam), self.offsets)
        return np.stack([u, v], axis=2)

    def _view(self, frame: Frame, cam: int, views: ParticleViews) -> tuple | None:
        """What :func:`cuetrack_plugins.stereo.kernels.pair_ncc` needs of camera ``cam``; None without an image.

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
            view_a, view_b = cams[a], cams[b]
            if view_a is None or view_b is None:
                total += p.sharpness * (p.unseen_ncc - 1.0)
                continue
            stacked = kernels.pair_ncc(view_a, view_b, self.offsets, self.patch_slices, p.min_valid)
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
        raise ConfigError(
            "the stereo cue needs two or more cameras; drop it from tracker.cues for one camera"
        )
    return StereoConsistencyCue(context.rig, params)
