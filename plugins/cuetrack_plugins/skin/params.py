"""Parameters of the skin cue (light: imported by plugin discovery)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SkinCueParams:
    """Parameters of the ``skin`` cue (``tracker.cue_params.skin.*``), Eq. 15."""

    model: str = "default"
    """``default`` (the shipped UCI model) or the path of a ``.npz`` from ``cuetrack-train-skin``."""
    mode: str = "disk"
    """``disk``: mean skin probability over points of the projected head disk (an extension;
    less noisy); ``centre``: the one pixel at the projected head centre (the paper)."""
    disk_samples: int = 16
    """Points of the disk pattern in ``disk`` mode (a Vogel spiral; its first point is the centre)."""
    disk_scale: float = 0.6
    """Radius of the sampled disk as a fraction of the projected head radius: below 1 the samples
    stay on the face rather than hair and background at the head's outline."""
    face_drop: float = 0.0
    """Centre of the sampled disk below the projected head centre, in projected head radii: the
    face is the lower part of a head (hair above it). Measured, not the default: it removes the
    rendered heads' 2-3 cm height bias and moves the real recording's estimate from low on the
    face to the face box's centre, but 0.4 loses ``fast`` and 0.6 loses the head on the real
    recording's wide camera pair (docs/explanation/measured-defaults.md, section 7)."""
    floor: float = 1e-4
    """Probability floor, so that log never sees 0 (the sum-1 histogram's uniform density is
    1/960 = 0.001); also the value of particles a camera cannot see."""
    weight: float = 1.0
    """Exponent on the likelihood (multiplies the log-likelihood); 1.0 is the paper."""
