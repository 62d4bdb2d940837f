"""Parameters of the stereo cue (light: imported by plugin discovery)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class StereoCueParams:
    """Parameters of the ``stereo`` cue (``tracker.cue_params.stereo.*``)."""

    grid: int = 7
    """Samples per side of each patch (grid x grid points)."""
    head_extent: float = 1.0
    """Half-size of the head patch in head radii."""
    surface: str = "auto"
    """Where the head patch's samples lie: ``plane``, a square on the plane through the head
    centre facing the cameras; ``sphere``, the grid points inside the head's disk lifted onto
    the camera-facing half of the head's sphere (what the cameras see of a round head);
    ``auto``, the sphere when two cameras' optical axes are more than ``sphere_above_deg``
    apart, else the plane (measured: docs/explanation/measured-defaults.md, section 7)."""
    sphere_above_deg: float = 10.0
    """``auto``: the angle between optical axes above which the sphere is used."""
    torso: bool = True
    """Also compare a patch on the torso, two head radii below the head centre (Eq. 16's region)."""
    sharpness: float = 12.0
    """Log-likelihood slope per unit of NCC: log L = sharpness * (ncc - 1) per camera pair."""
    blur_sigma_px: float = 1.5
    """Gaussian blur of the sampled images (pixels): suppresses sensor noise and aliasing."""
    min_valid: float = 0.5
    """Fraction of a patch's samples that must land inside both images for the pair to count."""
    unseen_ncc: float = 0.0
    """NCC assigned to a camera pair that cannot compare the particle (outside an image)."""
    radius_mean: float = 0.1
    """Head radius prior mean (m); adult heads are 0.08-0.11 m."""
    radius_std: float = 0.02
    """Head radius prior standard deviation (m); 0 switches the prior off."""
