"""Face detections in the proposal: a share of the particles is redrawn around a found face.

The motion model alone proposes where the head may be; when the head moves faster than it
expects (a reversal at 2 m/s filmed at 6 fps) the cloud falls behind and the cues follow
whatever they find nearby. ICONDENSATION (Isard & Blake, ECCV 1998) and the boosted particle
filter (Okuma et al., ECCV 2004) mix a detector into the proposal. Here, each tracking step
after the prediction:

1. the initialiser searches for the face near the cloud (its weighted mean and covariance, a
   few small windows); if it finds none, and the whole images were not searched in the last
   ``whole_every_s``, it searches them;
2. if a face is found, ``share`` of the particles, chosen at random, move to it: their
   positions are drawn from ``N(face, position_std^2 I)``, their velocities and radii kept;
3. they take the cloud's mean prior weight, so that the cues alone decide between them and the
   predicted particles (ICONDENSATION's *initialisation* component, without an importance
   correction: a face far from a cloud that has run off would otherwise get no weight).

A poster's face draws particles too, but the cues (skin at the face, the shirt below it, the
stereo match) score them, not the detector; if the cues prefer the poster the track was already
lost to it.
"""

from __future__ import annotations

import numpy as np

from cuetrack.filtering.settings import ProposalSettings
from cuetrack.filtering.weights import log_sum_exp
from cuetrack.interfaces import FoundHead, Frame, ProposingInitialiser
from cuetrack.state import POSITION, RADIUS


class DetectionProposal:
    """Mixes the initialiser's face into the predicted cloud (see the module's docstring).

    Parameters
    ----------
    settings : ProposalSettings
    initialiser : ProposingInitialiser
    rng : numpy.random.Generator
    """

    def __init__(
        self,
        settings: ProposalSettings,
        initialiser: ProposingInitialiser,
        rng: np.random.Generator,
    ) -> None:
        self.settings = settings
        self.initialiser = initialiser
        self.rng = rng
        self.reset()

    def reset(self) -> None:
        """Forget when the whole images were last searched."""
        self.last_whole = -np.inf

    def found_head(
        self, frame: Frame, states: np.ndarray, log_weights: np.ndarray
    ) -> FoundHead | None:
        """The face near the weighted cloud ``(N, 7)``, else (when due) anywhere, else None."""
        w = np.exp(log_weights - log_sum_exp(log_weights))
        positions = states[:, POSITION]
        mean = w @ positions
        centred = positions - mean
        cov = (centred * w[:, None]).T @ centred
        radius = float(w @ states[:, RADIUS])
        head = self.initialiser.detect_near(frame, mean, cov, radius)
        if head is None and frame.timestamp - self.last_whole >= self.settings.whole_every_s:
            self.last_whole = frame.timestamp
            head = self.initialiser.detect(frame)
        return head

    def mix(
        self, frame: Frame, states: np.ndarray, log_weights: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The predicted cloud with a share of its particles moved to the found face.

        Parameters
        ----------
        states : (N, 7) float64
            Predicted particles.
        log_weights : (N,) float64
            Their log weights.

        Returns
        -------
        states : (N, 7) float64
            A copy where particles moved (else ``states`` itself).
        log_weights : (N,) float64
            The moved particles at the mean weight.
        """
        n = len(states)
        count = int(round(self.settings.share * n))
        if count == 0:
            return states, log_weights
        head = self.found_head(frame, states, log_weights)
        if head is None:
            return states, log_weights
        chosen = self.rng.choice(n, size=count, replace=False)
        moved = states.copy()
        noise = self.rng.standard_normal((count, 3)) * self.settings.position_std
        moved[chosen, POSITION] = np.asarray(head.position)[None, :] + noise
        new_log_weights = log_weights.copy()
        new_log_weights[chosen] = log_sum_exp(log_weights) - np.log(n)
        return moved, new_log_weights
