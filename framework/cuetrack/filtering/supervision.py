"""Track supervision: when a track starts, coasts, is verified, is lost and is re-acquired.

The SIR step (:mod:`cuetrack.filtering.sir`) weighs a cloud; these components decide what the
particle filter does with it, each on its own and testable alone (as Stone Soup separates
initiators and deleters from trackers):

:class:`Initiator`
    Detection and start: runs the initialiser, returns a fresh cloud with normalised log weights
    (or the unconfirmed candidates of a :class:`~cuetrack.interfaces.CandidateInitialiser`).
:class:`EvidenceMonitor`
    The running level and spread of a track's log evidence, ``log sum_i w_i p(z | x_i)``, and
    whether a step is *low* against it. :meth:`~EvidenceMonitor.judge` never changes state;
    :meth:`~EvidenceMonitor.update` is the separate call that does.
:class:`LowEvidenceCoast`
    What a low-evidence step does to the cloud: the likelihood counts with a small exponent and
    velocities decay, so the prediction holds near the last good position.
:class:`LowEvidenceLoss`, :class:`OutOfViewLoss`
    The track is lost after a stretch of low evidence, sooner when the cloud is out of view.
:class:`VerificationPolicy`
    When a doubtful (not low) step runs the initialiser, and when its detection replaces the track.
:class:`ReacquisitionPolicy`
    After a loss, the standard a candidate must reach to resume the lost track.

See docs/explanation/design-decisions.md (low evidence and loss) and measured-defaults.md.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cuetrack.filtering.settings import (
    EvidenceSettings,
    LossSettings,
    LowEvidenceSettings,
    ReacquireSettings,
    VerifySettings,
)
from cuetrack.filtering.weights import log_sum_exp
from cuetrack.interfaces import CandidateInitialiser, Frame, Initialisation, Initialiser
from cuetrack.state import VELOCITY


def normalised(init: Initialisation) -> Initialisation:
    """``init`` with its log weights ``(N,)`` normalised (log-sum-exp 0)."""
    return dataclasses.replace(init, log_weights=init.log_weights - log_sum_exp(init.log_weights))


class Initiator:
    """Detection and start: the initialiser's clouds, their log weights normalised."""

    def __init__(self, initialiser: Initialiser, n_particles: int, rng: np.random.Generator):
        self.initialiser = initialiser
        self.n_particles = n_particles
        self.rng = rng

    def detect(self, frame: Frame) -> Initialisation | None:
        """The cloud around the person the initialiser finds in ``frame``, or None."""
        init = self.initialiser.initialise(frame, self.n_particles, self.rng)
        return None if init is None else normalised(init)

    @property
    def offers_candidates(self) -> bool:
        return isinstance(self.initialiser, CandidateInitialiser)

    def candidates(self, frame: Frame, limit: int) -> list[Initialisation]:
        """Unconfirmed hypotheses, best first; none if the initialiser offers none."""
        if not isinstance(self.initialiser, CandidateInitialiser):
            return []
        found = self.initialiser.candidates(frame, self.n_particles, self.rng, limit=limit)
        return [normalised(init) for init in found]


class EvidenceMonitor:
    """A track's running log-evidence level and spread, and the judgement of each step.

    A step is low when its evidence is more than ``max(low_drop, low_sigmas * spread)`` below
    the level, or when no particle is in view. The spread of the evidence over good frames
    differs between scenes and rigs (a real 6 fps recording swings by 10 where a rendered scene
    swings by 2), so a fixed drop alone would either miss occlusions or flag ordinary frames.
    The first ``warmup_frames`` after a start only set the level and spread (their mean and
    variance): the detection frame has a concentrated cloud no later step matches. After that,
    good steps move the level as an exponential moving average with rate ``rate``.
    """

    def __init__(self, settings: EvidenceSettings) -> None:
        self.settings = settings
        self.restart()

    def restart(self) -> None:
        """A new track: no level yet."""
        self.level: float | None = None
        self.var = 0.0
        self.frames = 0  # steps judged since the track started

    def _warming_up(self) -> bool:
        """The next step only sets the level (it is never judged low by its evidence)."""
        return self.level is None or self.frames + 1 <= self.settings.warmup_frames

    @property
    def settled(self) -> bool:
        """The warm-up is over: the level describes the track."""
        return self.level is not None and self.frames > self.settings.warmup_frames

    def judge(self, log_evidence: float, any_visible: bool) -> bool:
        """Is this step low? (Does not change the monitor: see :meth:`update`.)"""
        if self._warming_up():
            return not any_visible
        assert self.level is not None
        s = self.settings
        threshold = max(s.low_drop, s.low_sigmas * float(np.sqrt(self.var)))
        return (not any_visible) or log_evidence < self.level - threshold

    def update(self, log_evidence: float, low: bool) -> None:
        """Count the step; a warm-up step or a step judged not ``low`` moves the level."""
        warming_up = self._warming_up()
        self.frames += 1
        level, var = self.level, self.var
        if level is None:
            self.level, self.var = log_evidence, 0.0
        elif warming_up:
            k = self.frames
            delta = log_evidence - level
            self.level = level + delta / k
            self.var = var + (delta * (log_evidence - self.level) - var) / k
        elif not low:
            rate = self.settings.rate
            delta = log_evidence - level
            self.level = level + rate * delta
            self.var = (1 - rate) * (var + rate * delta * delta)


class LowEvidenceCoast:
    """A low-evidence step: the person is occluded or looking away, and the cues may describe
    something else (an occluder, the back of the head). Follow them only as far as
    ``likelihood_weight`` says, and let the velocities decay."""

    def __init__(self, settings: LowEvidenceSettings) -> None:
        self.settings = settings

    def log_weights(self, prior_log_w: np.ndarray, log_lik: np.ndarray) -> np.ndarray:
        """``(N,)`` log weights of the step from the prior ones and the cues' log likelihoods."""
        return prior_log_w + self.settings.likelihood_weight * log_lik

    def decay_velocities(self, states: np.ndarray, dt: float) -> None:
        """Decay the velocities of ``states`` ``(N, 7)`` in place over ``dt`` seconds."""
        if self.settings.velocity_decay_s > 0:
            states[:, VELOCITY] *= np.exp(-dt / self.settings.velocity_decay_s)


class LowEvidenceLoss:
    """Lost after ``loss.time_s`` seconds of low evidence in a row."""

    def __init__(self, settings: LossSettings) -> None:
        self.settings = settings
        self.restart()

    def restart(self) -> None:
        self.low_since: float | None = None

    def update(self, t: float, low: bool) -> None:
        if not low:
            self.low_since = None
        elif self.low_since is None:
            self.low_since = t

    def is_lost(self, t: float) -> bool:
        return self.low_since is not None and t - self.low_since >= self.settings.time_s


class OutOfViewLoss:
    """Lost after ``loss.out_of_view_time_s`` of low evidence with the cloud out of view.

    A person who walked out of every view cannot be checked there: predicting them for the
    whole ``loss.time_s`` only delays the detection that finds them when they come back.
    """

    def __init__(self, settings: LossSettings) -> None:
        self.settings = settings
        self.restart()

    def restart(self) -> None:
        self.unseen_since: float | None = None

    @staticmethod
    def out_of_view(log_weights: np.ndarray, visible: np.ndarray) -> bool:
        """Most of the weight ``(N,)`` (log) is on particles no camera sees (``visible`` ``(C, N)``)."""
        in_view = float(np.exp(log_weights) @ np.any(visible, axis=0))
        return in_view < 0.5

    def update(self, t: float, low: bool, out_of_view: bool) -> None:
        if not (low and out_of_view):
            self.unseen_since = None
        elif self.unseen_since is None:
            self.unseen_since = t

    def is_lost(self, t: float) -> bool:
        since = self.unseen_since
        return since is not None and t - since >= self.settings.out_of_view_time_s


class VerificationPolicy:
    """A cloud can slide away (along a viewing ray, in a fast reversal) while every cue still
    scores it plausibly, and the evidence monitor, which compares the evidence with its own
    recent level, does not judge it low. A doubtful step (evidence ``verify.drop`` below its
    level) runs the initialiser, at most once per ``verify.every_s``; the detection replaces the
    cloud if the same cues, with the same targets, prefer it by ``verify.margin`` (so a
    distractor's face, another shirt, does not win)."""

    def __init__(self, settings: VerifySettings) -> None:
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        self.last_verified = -np.inf

    def due(self, t: float, log_evidence: float, monitor: EvidenceMonitor) -> bool:
        """Is this step doubtful, and was none verified recently? (Does not change state.)"""
        s = self.settings
        if s.drop < 0 or not monitor.settled:
            return False
        assert monitor.level is not None
        doubtful = log_evidence < monitor.level - s.drop
        return doubtful and t - self.last_verified >= s.every_s

    def record(self, t: float) -> None:
        """A verification ran at ``t``."""
        self.last_verified = t

    def prefers(self, detection_evidence: float, track_evidence: float) -> bool:
        """Does the detection's evidence beat the track's by the margin?"""
        return bool(detection_evidence > track_evidence + self.settings.margin)


class ReacquisitionPolicy:
    """After a loss, the cues keep their targets (the lost person's shirt), so a candidate is
    scored by how much it looks like that person; another person or a hand scores far lower.
    The best candidate resumes the track if its evidence is within ``reacquire.drop`` of the
    lost track's level. A re-acquired track is provisional (the first face found replaces it),
    and if it is lost again it keeps the standard of the track before."""

    def __init__(self, settings: ReacquireSettings) -> None:
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        self.lost_level: float | None = None  # the running evidence level of the last lost track
        self.reacquired_from = -np.inf  # the lost level the current track was re-acquired against

    @property
    def armed(self) -> bool:
        """Re-acquisition is on and a lost track set a standard."""
        return self.settings.enabled and self.lost_level is not None

    @property
    def provisional(self) -> bool:
        """The current track was re-acquired by appearance (no face confirmed it yet)."""
        return self.reacquired_from > -np.inf

    def choose(self, evidences: list[float]) -> int | None:
        """Index of the best candidate by evidence if it reaches the standard, else None."""
        best, best_evidence = None, -np.inf
        for i, evidence in enumerate(evidences):
            if evidence > best_evidence:
                best, best_evidence = i, evidence
        if best is None or self.lost_level is None:
            return None
        return best if best_evidence >= self.lost_level - self.settings.drop else None

    def started(self, reacquired: bool) -> None:
        """A track started: by re-acquisition (against the current standard) or by a detection."""
        self.reacquired_from = (
            self.lost_level if reacquired and self.lost_level is not None else -np.inf
        )

    def lost(self, evidence_level: float | None) -> None:
        """The current track, with running level ``evidence_level``, was lost: the new standard."""
        level = evidence_level if evidence_level is not None else -np.inf
        standard = max(level, self.reacquired_from)
        self.reacquired_from = -np.inf
        self.lost_level = standard if np.isfinite(standard) else None


__all__ = [
    "EvidenceMonitor",
    "Initiator",
    "LowEvidenceCoast",
    "LowEvidenceLoss",
    "OutOfViewLoss",
    "ReacquisitionPolicy",
    "VerificationPolicy",
    "normalised",
]
