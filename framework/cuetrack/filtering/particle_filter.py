"""The ``particle_filter`` tracker: the SIR core under track supervision (detect, track, lose).

Phases (the paper's Sec. 6 two-phase system, plus loss):

``detecting``
    The initialiser looks for the person every frame; no estimate.
``tracking``
    Propagate (motion model), weight (sum of the cues' log likelihoods, Eqs. 11, 19), refine
    (the ``refine.cues`` in annealed layers, unless the step's evidence is low or its cloud is
    fresh), estimate (weighted mean, Eq. 25), resample when N_eff drops below the threshold (Eq. 6).
``lost``
    The frame on which a loss fired; the next frame is ``detecting`` again. While detecting
    after a loss, the initialiser's unconfirmed candidates (if it offers any) scored by the lost
    track's cues may also resume the track (``reacquire``), until a face confirms it.

The numerical steps are :class:`~cuetrack.filtering.sir.SIRCore`'s; the decisions are the
components of :mod:`cuetrack.filtering.supervision`. A *fresh* cloud is one the initialiser just
drew on this frame (a start, a restart, a re-acquisition): it is weighed and estimated, but not
verified, redetected or refined. See docs/explanation/design-decisions.md and measured-defaults.md.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from cuetrack.config.build import BuildContext
from cuetrack.errors import ConfigError
from cuetrack.filtering.cue_contract import no_writes_into_views
from cuetrack.filtering.proposal import DetectionProposal
from cuetrack.filtering.settings import ParticleFilterParams, ParticleFilterSettings
from cuetrack.filtering.sir import MIN_DT, SIRCore, project_particles
from cuetrack.filtering.supervision import (
    EvidenceMonitor,
    Initiator,
    LowEvidenceCoast,
    LowEvidenceLoss,
    OutOfViewLoss,
    ReacquisitionPolicy,
    VerificationPolicy,
)
from cuetrack.filtering.weights import log_sum_exp
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import (
    AdaptiveCue,
    Cue,
    Estimate,
    Frame,
    Initialisation,
    Initialiser,
    MotionModel,
    ProposingInitialiser,
    Resampler,
)
from cuetrack.state import POSITION, RADIUS, VELOCITY

log = logging.getLogger(__name__)


class ParticleFilterTracker:
    """SIR particle filter composed from a motion model, cues, an initialiser and a resampler.

    Parameters
    ----------
    rig, motion, cues, initialiser, resampler
        The components; ``cues`` weigh every step (at least one).
    rng : numpy.random.Generator
        The filter's one random stream (motion, initialiser, resampling, refinement).
    refine_cues : list of Cue
        Cues weighed after ``cues`` in annealed layers (``settings.refine``); empty: none.
    settings : ParticleFilterSettings, optional
        Its defaults when not given.
    """

    def __init__(
        self,
        rig: Rig,
        motion: MotionModel,
        cues: list[Cue],
        initialiser: Initialiser,
        resampler: Resampler,
        rng: np.random.Generator,
        refine_cues: list[Cue] | tuple[Cue, ...] = (),
        settings: ParticleFilterSettings | None = None,
    ) -> None:
        settings = settings if settings is not None else ParticleFilterSettings()
        settings.validate()
        if not cues:
            raise ConfigError("tracker.cues is empty: a particle filter needs at least one cue")
        self.settings = settings
        self.rig = rig
        self.n_particles = int(settings.n_particles)
        self.cues: list[Cue] = list(cues)
        self.refine_cues: list[Cue] = list(refine_cues)
        self.core = SIRCore(
            rig,
            motion,
            self.cues,
            resampler,
            rng,
            resample_threshold=float(settings.resample_below) * self.n_particles,
            refine_cues=self.refine_cues,
            refine=settings.refine,
        )
        self.initiator = Initiator(initialiser, self.n_particles, rng)
        self.monitor = EvidenceMonitor(settings.evidence)
        self.coast = LowEvidenceCoast(settings.low_evidence)
        self.low_evidence_loss = LowEvidenceLoss(settings.loss)
        self.out_of_view_loss = OutOfViewLoss(settings.loss)
        self.verification = VerificationPolicy(settings.verify)
        self.reacquisition = ReacquisitionPolicy(settings.reacquire)
        self.proposal: DetectionProposal | None = None
        if settings.proposal.share > 0:
            if not isinstance(initialiser, ProposingInitialiser):
                raise ConfigError(
                    "tracker.proposal.share > 0 needs an initialiser that finds the head while "
                    f"tracking (detect and detect_near; face_detection does), not "
                    f"{type(initialiser).__name__}"
                )
            self.proposal = DetectionProposal(settings.proposal, initialiser, rng)
        self.states: np.ndarray | None = None
        self.log_weights: np.ndarray | None = None
        self._last_time = 0.0
        self._adaptive_key: tuple[int, ...] | None = None  # the cues _adaptive was found among
        self._adaptive: list[AdaptiveCue] = []
        self.reset()

    def reset(self) -> None:
        """Forget the track and every policy's memory; the next frame starts from detection."""
        self._forget_track()
        self.reacquisition.reset()

    def _forget_track(self) -> None:
        """Drop the cloud and the track's memory (the re-acquisition standard stays)."""
        self.states = None
        self.log_weights = None
        self._last_time = 0.0
        self.monitor.restart()
        self.low_evidence_loss.restart()
        self.out_of_view_loss.restart()
        self.verification.reset()
        if self.proposal is not None:
            self.proposal.reset()

    @property
    def phase(self) -> str:
        return "detecting" if self.states is None else "tracking"

    def particle_cloud(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Read-only ``(states (N, 7), weights (N,))`` after the last step, weights summing to 1;
        None while detecting. For viewers and diagnostics: the arrays cannot be written."""
        if self.states is None or self.log_weights is None:
            return None
        states, weights = self.states.view(), np.exp(self.log_weights)
        states.flags.writeable = weights.flags.writeable = False
        return states, weights

    # -- steps ---------------------------------------------------------------------------------

    def step(self, frame: Frame) -> Estimate:
        """Consume one frame: detect (no track) or propagate and update the track."""
        if self.states is None:
            if not (self._start(frame) or self._reacquire(frame)):
                return Estimate.none("detecting")
            return self._update(frame, fresh_cloud=True)
        dt = max(frame.timestamp - self._last_time, MIN_DT)
        self._last_time = frame.timestamp
        self.states = self.core.propagate(self.states, dt)
        if self.proposal is not None:
            assert self.log_weights is not None
            self.states, self.log_weights = self.proposal.mix(frame, self.states, self.log_weights)
        return self._update(frame, dt=dt)

    def _begin_track(self, init: Initialisation, t: float, reacquired: bool = False) -> None:
        """A new cloud (log weights normalised): the evidence level and the loss timers start over."""
        self.states, self.log_weights = init.states, init.log_weights
        self._last_time = t
        self.monitor.restart()
        self.low_evidence_loss.restart()
        self.out_of_view_loss.restart()
        self.reacquisition.started(reacquired)

    def _start(self, frame: Frame) -> bool:
        """Run the initialiser; on success (re)start the particles and the cues' targets."""
        init = self.initiator.detect(frame)
        if init is None:
            return False
        views = self.core.project(init.states, frame)
        for cue in self.cues + self.refine_cues:
            with no_writes_into_views(cue):
                cue.start(frame, views, init.target)
        self._begin_track(init, frame.timestamp)
        log.info("frame %d: person detected at %s", frame.index, np.round(init.target.position, 3))
        return True

    def _evidence_of(self, init: Initialisation, frame: Frame) -> tuple[float, np.ndarray]:
        """A fresh cloud's log evidence by the main cues, and their log likelihoods ``(N,)``."""
        log_lik = self.core.log_likelihood(self.core.project(init.states, frame), frame)
        return log_sum_exp(init.log_weights + log_lik), log_lik

    def _reacquire(self, frame: Frame) -> bool:
        """After a loss, resume the track from the best unconfirmed candidate the cues recognise."""
        policy = self.reacquisition
        if not (policy.armed and self.initiator.offers_candidates):
            return False
        candidates = self.initiator.candidates(frame, policy.settings.candidates)
        evidences = []
        for init in candidates:
            evidence, _ = self._evidence_of(init, frame)
            log.debug(
                "frame %d: candidate at %s: evidence %.1f",
                frame.index,
                np.round(init.target.position, 3),
                evidence,
            )
            evidences.append(evidence)
        chosen = policy.choose(evidences)
        if chosen is None:
            return False
        lost_level = policy.lost_level
        self._begin_track(candidates[chosen], frame.timestamp, reacquired=True)
        log.info(
            "frame %d: person re-acquired by appearance at %s (evidence %.1f, lost level %.1f)",
            frame.index,
            np.round(candidates[chosen].target.position, 3),
            evidences[chosen],
            lost_level,
        )
        return True

    def _verify(self, frame: Frame, log_evidence: float) -> np.ndarray | None:
        """Move the cloud to the initialiser's detection if the cues prefer it (keeping their
        targets and the evidence level); returns its log likelihoods, or None if the track stays."""
        init = self.initiator.detect(frame)
        if init is None:
            return None
        evidence, log_lik = self._evidence_of(init, frame)
        if not self.verification.prefers(evidence, log_evidence):
            return None
        log.info(
            "frame %d: a detection scores better than the track; moved to %s",
            frame.index,
            np.round(init.target.position, 3),
        )
        self.states, self.log_weights = init.states, init.log_weights
        return log_lik

    def _update(self, frame: Frame, dt: float = 0.0, fresh_cloud: bool = False) -> Estimate:
        """Weigh, supervise, estimate and resample the current cloud.

        ``fresh_cloud``: the initialiser drew it on this frame (``dt`` is then unused). A step
        of an older cloud may restart the track on this frame (a provisional track confirmed by
        a face, or a redetection during low evidence); the fresh cloud is then updated instead.
        """
        estimate = self._supervised_update(frame, dt, fresh_cloud)
        if estimate is None:  # restarted: the new cloud is weighed on the same frame
            estimate = self._supervised_update(frame, 0.0, fresh_cloud=True)
            assert estimate is not None
        return estimate

    def _supervised_update(self, frame: Frame, dt: float, fresh_cloud: bool) -> Estimate | None:
        """One update of the cloud; None when the track restarted instead (never for a fresh cloud)."""
        assert self.states is not None and self.log_weights is not None
        t = frame.timestamp
        views = self.core.project(self.states, frame)
        log_lik = self.core.log_likelihood(views, frame)
        log_w = self.log_weights + log_lik
        log_evidence = log_sum_exp(log_w)
        if not np.isfinite(log_evidence):
            # Every particle is impossible (cues returned -inf everywhere): start over, emit nothing.
            log.warning("frame %d: all particle likelihoods are zero; re-initialising", frame.index)
            self.reset()
            return Estimate.none("lost")

        low = self.monitor.judge(log_evidence, bool(np.any(views.visible)))
        self.monitor.update(log_evidence, low)
        if not fresh_cloud and self.reacquisition.provisional and self._start(frame):
            # A track re-acquired by appearance is provisional: the first face found replaces it
            # (the appearance may have matched hands or another part of the person).
            return None
        if not (low or fresh_cloud) and self.verification.due(t, log_evidence, self.monitor):
            self.verification.record(t)
            moved = self._verify(frame, log_evidence)
            if moved is not None:
                log_lik = moved
                log_w = self.log_weights + log_lik
                log_evidence = log_sum_exp(log_w)
        if low:
            if self.settings.low_evidence.redetect and not fresh_cloud and self._start(frame):
                return None  # the person was found again (elsewhere): a fresh cloud beats a drifting one
            # Prior weights (before this step's cues) of the particles out of every view.
            out_of_view = OutOfViewLoss.out_of_view(self.log_weights, views.visible)
            self.low_evidence_loss.update(t, low=True)
            self.out_of_view_loss.update(t, low=True, out_of_view=out_of_view)
            if self.out_of_view_loss.is_lost(t) or self.low_evidence_loss.is_lost(t):
                log.info("frame %d: track lost", frame.index)
                self.reacquisition.lost(self.monitor.level)  # the standard for re-acquiring
                self._forget_track()
                return Estimate.none("lost")
            log_w = self.coast.log_weights(self.log_weights, log_lik)
            if not fresh_cloud:
                self.coast.decay_velocities(self.states, dt)
        else:
            self.low_evidence_loss.update(t, low=False)
            self.out_of_view_loss.update(t, low=False, out_of_view=False)
            if self.refine_cues and not fresh_cloud:
                self.states, log_w = self.core.refine(frame, self.states, log_w, dt)

        weights, n_eff, mean = self.core.estimate(self.states, log_w)
        self.log_weights = np.log(np.maximum(weights, 1e-300))
        estimate = Estimate(
            position=mean[POSITION].copy(),
            velocity=mean[VELOCITY].copy(),
            radius=float(mean[RADIUS]),
            state="tracking",
            n_eff=n_eff,
            extra={"log_evidence": log_evidence, "coasting": float(low)},
        )
        if not low:
            self._end_step(frame, mean, estimate)
        resampled = self.core.resample(self.states, weights, n_eff)
        if resampled is not None:
            self.states, self.log_weights = resampled
        return estimate

    def _adaptive_cues(self) -> list[AdaptiveCue]:
        """The main cues that adapt their targets, found once per list of cues (an isinstance
        check against a runtime-checkable protocol costs tens of microseconds per cue)."""
        key = tuple(map(id, self.cues))
        if self._adaptive_key != key:
            self._adaptive_key = key
            self._adaptive = [cue for cue in self.cues if isinstance(cue, AdaptiveCue)]
        return self._adaptive

    def _end_step(self, frame: Frame, mean: np.ndarray, estimate: Estimate) -> None:
        """Let the adaptive cues update their targets from the estimate (``N = 1`` views)."""
        adaptive = self._adaptive_cues()
        if adaptive:
            est_views = self.core.project(mean[None, :], frame)
            for cue in adaptive:
                with no_writes_into_views(cue):
                    cue.end_step(frame, est_views, estimate)


def _component_params(params_node: Any, name: str) -> Any:
    if params_node is None:
        return None
    if isinstance(params_node, dict):
        return params_node.get(name)
    return getattr(params_node, name, None)


def build_particle_filter(
    params: ParticleFilterParams, context: BuildContext
) -> ParticleFilterTracker:
    """Factory of the ``particle_filter`` tracker: builds each named component from the registry."""
    if context.rig is None:
        raise ConfigError("the particle_filter tracker needs a camera rig (a sequence or source)")
    if context.rig.n_cameras < 2:
        raise ConfigError(
            f"the particle_filter tracker needs two or more calibrated cameras, the rig has "
            f"{context.rig.n_cameras}: depth from one camera's head size is not supported"
        )
    registry = context.registry
    for name in [*params.cues, *params.refine.cues]:
        registry.get("cue", name)  # unknown names fail here, before any component is built
    cues, refine_cues = (
        [
            context.build(
                "cue",
                name,
                _component_params(params.cue_params, name),
                f"tracker.cue_params.{name}",
            )
            for name in names
        ]
        for names in (params.cues, params.refine.cues)
    )
    motion = context.build(
        "motion",
        params.motion,
        _component_params(params.motion_params, params.motion),
        f"tracker.motion_params.{params.motion}",
    )
    initialiser = context.build(
        "initialiser",
        params.initialiser,
        _component_params(params.initialiser_params, params.initialiser),
        f"tracker.initialiser_params.{params.initialiser}",
    )
    resampler = context.build("resampler", params.resampler, None, "tracker.resampler")
    return ParticleFilterTracker(
        rig=context.rig,
        motion=motion,
        cues=cues,
        initialiser=initialiser,
        resampler=resampler,
        rng=context.child("tracker").rng("particles"),
        refine_cues=refine_cues,
        settings=params.settings(),
    )


__all__ = [
    "ParticleFilterParams",
    "ParticleFilterSettings",
    "ParticleFilterTracker",
    "build_particle_filter",
    "project_particles",
]
