"""Straightforward per-particle reference implementations of the skin and body cues.

The way the paper's method is usually coded: a Python loop over particles and cameras, one
small image of the particle's sampled pixels, ``cv2.calcHist`` for its Eq. 12 histogram and
``cv2.compareHist(..., HISTCMP_BHATTACHARYYA)`` for Eq. 17. It follows method.md Eqs. 12-18 with
the production cues' sampling (the same pixels per particle, the same bins, thresholds, floors and
unseen values), so the two must agree to rounding: ``tests/unit/plugins/test_reference_cues.py``
checks that to 1e-6, and ``benchmarks/bench_tracker.py`` prints the speed ratio.

Kept out of the package on purpose: it is the yardstick, not a code path anyone should run.
"""

from __future__ import annotations

import math

import cv2
import numpy as np


def _hsv_images(frame) -> list[np.ndarray | None]:
    return [None if im is None else cv2.cvtColor(im, cv2.COLOR_BGR2HSV) for im in frame.images]


def _combine(per_camera: list[list[float | None]], unseen: float) -> np.ndarray:
    """Sum over cameras; a camera that cannot see a particle adds ``unseen``."""
    n = len(per_camera[0]) if per_camera else 0
    out = np.zeros(n)
    for values in per_camera:
        for i, value in enumerate(values):
            out[i] += unseen if value is None or not math.isfinite(value) else value
    return out


def skin_log_likelihood(cue, views, frame) -> np.ndarray:
    """Eq. 15, disk mode: mean skin probability of the disk samples, per particle in Python.

    ``cue`` is a production :class:`~cuetrack_plugins.skin.cue.SkinColourCue` (its parameters and
    model are read, none of its code is run).
    """
    hsv_images = _hsv_images(frame)
    hist = cue.model.histogram  # (n_h, n_s), sums to 1
    n_h, n_s = hist.shape
    per_camera = []
    for cam in range(views.visible.shape[0]):
        hsv = hsv_images[cam] if cam < len(hsv_images) else None
        values: list[float | None] = []
        for i in range(views.n_particles):
            if hsv is None or not views.visible[cam, i]:
                values.append(None)
                continue
            u, v = views.centres[cam, i]
            radius = views.radii[cam, i] * cue.disk_scale
            if not (math.isfinite(u) and math.isfinite(v) and math.isfinite(radius)):
                values.append(None)
                continue
            radius = max(radius, 0.0)
            height, width = hsv.shape[:2]
            total, count = 0.0, 0
            for px, py in cue.pattern:
                col = math.floor(u + radius * px + 0.5)
                row = math.floor(v + radius * py + 0.5)
                if 0 <= col < width and 0 <= row < height:
                    h, s = int(hsv[row, col, 0]), int(hsv[row, col, 1])
                    total += float(np.float32(hist[h * n_h // 180, s * n_s // 256]))
                    count += 1
            p = total / max(count, 1)
            values.append(cue.weight * math.log(max(p, cue.floor)))
        per_camera.append(values)
    return _combine(per_camera, cue.unseen_log_lik)


def torso_histogram(hsv: np.ndarray, u: float, v: float, radius: float, cue) -> np.ndarray | None:
    """Eq. 12 counts ``(n_h * n_s + n_v,) float32`` of the torso grid below a head (Eq. 16).

    The square of side ``2 r'`` centred ``2 r'`` below the head centre, sampled on the
    production cue's ``S x S`` grid; ``cv2.calcHist`` on the sampled pixels, hue-saturation bins
    for the chromatic ones (``S > s_min * 255`` and ``V > v_min * 255``), value bins for the rest.
    None when no sample is inside the image.
    """
    s = cue.samples_per_side
    offsets = [(2.0 * k + 1.0) / s - 1.0 for k in range(s)]
    cu, cv, half = u, v + 2.0 * radius, radius
    height, width = hsv.shape[:2]
    pixels = []
    for oy in offsets:
        row = math.floor(cv + half * oy + 0.5)
        for ox in offsets:
            col = math.floor(cu + half * ox + 0.5)
            if 0 <= col < width and 0 <= row < height:
                pixels.append(hsv[row, col])
    if not pixels:
        return None
    patch = np.array(pixels, dtype=np.uint8).reshape(-1, 1, 3)
    chromatic = ((patch[..., 1] > cue.s_min * 255.0) & (patch[..., 2] > cue.v_min * 255.0)).astype(
        np.uint8
    )
    hs = cv2.calcHist([patch], [0, 1], chromatic, [cue.n_h, cue.n_s], [0, 180, 0, 256])
    grey = cv2.calcHist([patch], [2], 1 - chromatic, [cue.n_v], [0, 256])
    return np.concatenate([hs.ravel(), grey.ravel()]).astype(np.float32)


def body_log_likelihood(cue, views, frame) -> np.ndarray:
    """Eqs. 16-18 per particle: calcHist of the torso grid, compareHist against the target.

    ``cue`` is a production :class:`~cuetrack_plugins.body.cue.BodyHistogramCue` whose targets
    are set (its parameters and targets are read, none of its code is run).
    """
    hsv_images = _hsv_images(frame)
    per_camera = []
    for cam in range(views.visible.shape[0]):
        hsv = hsv_images[cam] if cam < len(hsv_images) else None
        target = cue.targets[cam] if cam < len(cue.targets) else None
        values: list[float | None] = []
        for i in range(views.n_particles):
            u, v = views.centres[cam, i]
            radius = views.radii[cam, i]
            if hsv is None or target is None or not views.visible[cam, i]:
                values.append(None)
                continue
            if not (
                math.isfinite(u) and math.isfinite(v) and math.isfinite(radius) and radius >= 0
            ):
                values.append(None)
                continue
            counts = torso_histogram(hsv, u, v, radius, cue)
            if counts is None:
                values.append(None)
                continue
            # compareHist normalises both histograms itself; raw counts are exact in float32.
            distance = cv2.compareHist(counts, target.astype(np.float32), cv2.HISTCMP_BHATTACHARYYA)
            values.append(
                -(distance**2) / (2.0 * cue.sigma2) - 0.5 * math.log(2.0 * math.pi * cue.sigma2)
            )
        per_camera.append(values)
    return _combine(per_camera, cue.unseen_log_lik)
