"""The SIR step over cuetrack's interfaces: propagate, weigh, refine, estimate, resample.

Nothing here decides whether there is a track (that is :mod:`cuetrack.filtering.supervision`):
these are the particle filter's numerical steps on a cloud of ``(N, 7)`` states with ``(N,)``
log weights, composed from a motion model, cues and a resampler (paper Sec. 5, Eqs. 6-25).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cuetrack.filtering.cue_contract import read_only_views, summed_log_likelihood
from cuetrack.filtering.settings import RefineSettings
from cuetrack.filtering.weights import effective_sample_size, normalise_log_weights
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Cue, Frame, MotionModel, ParticleViews, Resampler
from cuetrack.state import POSITION, RADIUS, VELOCITY

# The smallest time step the motion model is given: duplicate timestamps must not freeze it.
MIN_DT = 1e-3


def project_particles(rig: Rig, states: np.ndarray, frame: Frame) -> ParticleViews:
    """Project ``(N, 7)`` states into every camera; cameras without an image see nothing.

    The views' arrays are read-only (the cue contract): a cue cannot move the particles.
    """
    centres, radii, visible = rig.project(states[:, POSITION], states[:, RADIUS])
    for c, image in enumerate(frame.images):
        if image is None:
            visible[c] = False
    return read_only_views(states, centres, radii, visible)


class PointEstimate(NamedTuple):
    """A weighed cloud summarised: normalised weights ``(N,)``, N_eff (Eq. 6) and the weighted
    mean state ``(7,)`` (Eq. 25)."""

    weights: np.ndarray
    n_eff: float
    mean: np.ndarray


class SIRCore:
    """The numerical steps of a SIR particle filter on explicit clouds (no track state)."""

    def __init__(
        self,
        rig: Rig,
        motion: MotionModel,
        cues: list[Cue],
        resampler: Resampler,
        rng: np.random.Generator,
        resample_threshold: float,
        refine_cues: list[Cue] | None = None,
        refine: RefineSettings | None = None,
    ) -> None:
        self.rig = rig
        self.motion = motion
        self.cues = cues
        self.resampler = resampler
        self.rng = rng
        self.resample_threshold = resample_threshold
        self.refine_cues = refine_cues if refine_cues is not None else []
        self.refine_settings = refine if refine is not None else RefineSettings()

    def propagate(self, states: np.ndarray, dt: float) -> np.ndarray:
        """``(N, 7)`` states ``dt`` seconds later (Eq. 8); ``states`` is not modified."""
        return self.motion.propagate(states, dt, self.rng)

    def project(self, states: np.ndarray, frame: Frame) -> ParticleViews:
        return project_particles(self.rig, states, frame)

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """``(N,) float64``: the sum of the main cues' log likelihoods (Eqs. 11, 19)."""
        return summed_log_likelihood(self.cues, views, frame)

    def estimate(self, states: np.ndarray, log_w: np.ndarray) -> PointEstimate:
        """Normalise ``log_w`` ``(N,)`` and take the weighted mean of ``states`` ``(N, 7)``."""
        weights, _ = normalise_log_weights(log_w)
        return PointEstimate(weights, float(effective_sample_size(log_w)), weights @ states)

    def resample(
        self, states: np.ndarray, weights: np.ndarray, n_eff: float
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """New equally weighted ``(states, log_weights)`` if N_eff is below the threshold, else None."""
        if not n_eff < self.resample_threshold:
            return None
        states = states[self.resampler(weights, self.rng)]
        return states, np.full(states.shape[0], -np.log(states.shape[0]))

    def refine(
        self, frame: Frame, states: np.ndarray, log_w: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Weigh the cloud by the refining cues in annealed layers: the refined cloud and its log weights.

        A likelihood much narrower than the predicted cloud gives almost all weight to one
        particle, and the cloud collapses on whichever happened to land nearest (in 3D: the
        outline must fit in every camera at once). The annealed particle filter (Deutscher,
        Blake and Reid, CVPR 2000) approaches it in layers instead: layer ``m`` of ``M``
        resamples by the current weights, jitters the head positions (less in each layer) and
        weighs by the refining cues raised to ``beta = m / M``, so the cloud contracts onto the
        fine cue's peak step by step. The first layer starts from the main cues' weights, so the
        refining cues only choose among what those accept (layered sampling, Perez, Vermaak and
        Blake 2004). The step's evidence, and so the loss criterion, stays the main cues'.

        Only the first layer resamples whole states. The later ones move the positions and radii
        and leave each slot's velocity in place: the refining cues measure where the head is, not
        how it moves, and resampling velocities by them again and again would let the velocities
        drift at random. What the refinement moves the cloud's mean by, ``velocity_gain`` of it
        per ``dt`` goes into every velocity (measured: docs/explanation/measured-defaults.md,
        section 9).

        Parameters
        ----------
        states : (N, 7) float64
            The cloud after the main cues (not modified).
        log_w : (N,) float64
            Its log weights after the main cues.
        dt : float
            The step's time (s), > 0 (a fresh cloud is not refined).

        Returns
        -------
        states : (N, 7) float64
            The refined cloud.
        log_w : (N,) float64
            Its log weights.
        """
        settings = self.refine_settings
        n = states.shape[0]
        weights, _ = normalise_log_weights(log_w)  # the main cues' first, then each layer's
        main_mean = weights @ states[:, POSITION]
        previous_beta = 0.0
        for layer in range(1, settings.layers + 1):
            beta = layer / settings.layers
            layer_states = states[self.resampler(weights, self.rng)]  # a copy (fancy indexing)
            if layer > 1:
                layer_states[:, VELOCITY] = states[:, VELOCITY]
            jitter = settings.jitter_m * (1.0 - previous_beta)
            layer_states[:, POSITION] += self.rng.normal(0.0, jitter, (n, 3))
            # |r|: a radius jittered through zero stays a radius (the motion model keeps its limits).
            layer_states[:, RADIUS] = np.abs(
                layer_states[:, RADIUS] + self.rng.normal(0.0, 0.25 * jitter, n)
            )
            states = layer_states
            views = self.project(states, frame)
            log_w = beta * summed_log_likelihood(self.refine_cues, views, frame) - np.log(n)
            weights, _ = normalise_log_weights(log_w)
            previous_beta = beta
        if settings.velocity_gain:
            shift = weights @ states[:, POSITION] - main_mean
            states[:, VELOCITY] += settings.velocity_gain * shift / dt
        return states, log_w


__all__ = ["MIN_DT", "PointEstimate", "SIRCore", "project_particles"]
