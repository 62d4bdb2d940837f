"""Helpers every image cue shares: combining cameras, sampling the projected head disk.

Unseen particles
----------------
A particle that camera ``c`` cannot see (behind it, centre outside its image, or the camera has
no image this frame) has no observation there, but the filter still needs a finite number:

* it must not be ``-inf``: a person half out of one view has to stay trackable from the others,
  and a camera that drops a frame must not zero every weight;
* it must not be higher than what an in-view particle on the background scores, or the cloud
  would be rewarded for drifting out of view (the cheapest way to avoid a bad match).

Each cue therefore passes its *worst attainable* log-likelihood (the skin cue: ``log(floor)``;
the body cue: ``log N(D = 1; 0, sigma^2)``, the value of a histogram disjoint from the target).
A particle out of view is then exactly as good as the poorest in-view hypothesis. When all
particles are unseen in a camera that camera adds the same constant to all of them, which does
not change the normalised weights: the other cameras decide.
"""

from __future__ import annotations

import numpy as np


def sum_over_cameras(
    per_camera_log_lik: np.ndarray, visible: np.ndarray, unseen_log_lik: float
) -> np.ndarray:
    """Sum per-camera log-likelihoods, substituting ``unseen_log_lik`` where a camera sees nothing.

    Parameters
    ----------
    per_camera_log_lik : (C, N) float64
        Log-likelihood of every particle in every camera; entries where ``visible`` is False are
        ignored, and non-finite entries (NaN, +-inf) count as unseen too.
    visible : (C, N) bool
        The camera observes the particle.
    unseen_log_lik : float
        Finite value used for unseen particles (see the module docstring for how to choose it).

    Returns
    -------
    (N,) float64
        Finite everywhere (never NaN).
    """
    if not np.isfinite(unseen_log_lik):
        raise ValueError(f"unseen_log_lik must be finite, got {unseen_log_lik}")
    values = np.asarray(per_camera_log_lik, dtype=np.float64)
    visible = np.asarray(visible, dtype=bool)
    if values.shape != visible.shape or values.ndim != 2:
        raise ValueError(
            f"expected (C, N) arrays of one shape, got {values.shape} and {visible.shape}"
        )
    use = visible & np.isfinite(values)
    return np.where(use, values, float(unseen_log_lik)).sum(axis=0)


def unit_disk_pattern(n_samples: int) -> np.ndarray:
    """``(K, 2) float64`` deterministic, evenly spread points in the unit disk (Vogel's spiral).

    ``K = n_samples``; the first point is the centre, so ``K = 1`` reduces to the paper's
    single-pixel measurement.
    """
    k = np.arange(int(n_samples), dtype=np.float64)
    radius = np.sqrt(k / max(int(n_samples), 1))  # k = 0 at the centre; equal area per point
    angle = k * np.pi * (3.0 - np.sqrt(5.0))  # golden angle
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)


def sample_pixels(
    centres: np.ndarray,
    radii: np.ndarray,
    pattern: np.ndarray,
    image_shape: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Flat pixel indices of a point pattern scaled to each particle's projected disk.

    Parameters
    ----------
    centres : (N, 2) float64
        Disk centres (u, v) in pixels (NaN: no disk).
    radii : (N,) float64
        Disk radii in pixels (NaN: no disk).
    pattern : (K, 2) float64
        Points in the unit disk (:func:`unit_disk_pattern`).
    image_shape : (height, width)

    Returns
    -------
    flat : (N, K) int64
        ``row * width + col``, clipped into the image (meaningful only where ``inside``).
    inside : (N, K) bool
    """
    height, width = int(image_shape[0]), int(image_shape[1])
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    ok = np.isfinite(centres).all(axis=1) & np.isfinite(radii)
    cu = np.where(ok, centres[:, 0], -1e9)
    cv = np.where(ok, centres[:, 1], -1e9)
    r = np.where(ok, np.maximum(radii, 0.0), 0.0)
    cols = np.floor(cu[:, None] + r[:, None] * pattern[None, :, 0] + 0.5)
    rows = np.floor(cv[:, None] + r[:, None] * pattern[None, :, 1] + 0.5)
    inside = (cols >= 0) & (cols < width) & (rows >= 0) & (rows < height)
    flat = np.clip(rows, 0, height - 1).astype(np.int64) * width + np.clip(
        cols, 0, width - 1
    ).astype(np.int64)
    return flat, inside
