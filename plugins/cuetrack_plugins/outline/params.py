"""Parameters of the outline cue (light: imported by plugin discovery)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class OutlineCueParams:
    """Parameters of the ``outline`` cue (``tracker.cue_params.outline.*``)."""

    samples: int = 32
    """Points on the projected head ellipse per particle and camera."""
    width: float = 0.95
    """Half-width of the head's outline in head radii."""
    aspect: float = 1.2
    """Half-height / half-width of the head's outline (a head is taller than wide; Birchfield
    1998 uses 1.2)."""
    blur_sigma_px: float = 1.0
    """Gaussian blur before the image gradient (pixels)."""
    gradient_floor: float = 4.0
    """Grey levels per pixel added to every sample's gradient magnitude in the score's
    denominator: where the image is flat the score is near 0, not the orientation of noise."""
    sharpness: float = 16.0
    """Log-likelihood slope per unit of score: log L = sharpness * (score - 1) per camera
    (measured 4-16 as a refining cue; docs/explanation/measured-defaults.md, section 9)."""
    min_valid: float = 0.5
    """Fraction of the outline's points that must fall inside the image for the camera to count."""
