"""A generic SIR particle filter over cuetrack's interfaces, with detection, tracking and loss.

Phases (the paper's Sec. 6 two-phase system, plus loss):

``detecting``
    The initialiser looks for the person every frame; no estimate.
``tracking``
    Propagate (motion model), weight (sum of the cues' log likelihoods, Eqs. 11, 19), refine
    (the ``refine_cues`` in annealed layers, unless the step's evidence is low or it (re)starts
    the track), estimate
    (weighted mean, Eq. 25), resample when N_eff drops below the threshold (Eq. 6).
``lost``
    The frame on which the loss criterion fired; the next frame is ``detecting`` again. While
    detecting after a loss, the initialiser's unconfirmed candidates (if it offers any) scored by
    the lost track's cues may also resume the track (``reacquire``), until a face confirms it.

Low evidence and loss: the log evidence of a step, ``log sum_i w_i p(z | x_i)``, is compared
with its running level and spread while the track was good. A step far below it (or with no
particle in view) is a low-evidence step: the initialiser runs and restarts the track where it
finds the person; otherwise the filter predicts (the likelihood counts with exponent
``low_evidence_weight``, velocities decay). After ``loss_time_s`` seconds of low evidence the
track is lost, or after ``out_of_view_time_s`` when most of the cloud's weight is also outside
every image (the person walked out of the views: a prediction there cannot be checked). A
doubtful step (evidence ``verify_drop`` below its level) may move the cloud to a better detection.
See docs/explanation/design-decisions.md and measured-defaults.md.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from cuetrack.config.build import BuildContext
from cuetrack.errors import ConfigError
from cuetrack.filtering.weights import effective_sample_size, log_sum_exp, normalise_log_weights
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import (
    Cue,
    Estimate,
    Frame,
    Initialiser,
    MotionModel,
    ParticleViews,
    Resampler,
)
from cuetrack.state import POSITION, RADIUS, VELOCITY

log = logging.getLogger(__name__)

# The smallest time step the motion model is given: duplicate timestamps must not freeze it.
MIN_DT = 1e-3


@dataclass
class ParticleFilterSettings:
    """The particle filter's own settings (every ``tracker.*`` key but the components)."""

    n_particles: int = 400
    resample_below: float = 0.25
    """Resample when N_eff (Eq. 6) falls below this fraction of n_particles (paper: 100 of 400)."""
    loss_drop: float = 6.0
    """Least drop (natural log units) of the step's log evidence below its running level that is low."""
    loss_sigmas: float = 4.0
    """A drop is low only if also more than this many running standard deviations of the evidence."""
    loss_time_s: float = 1.5
    """How long the evidence may stay low (or the cloud out of view) before the track is lost."""
    out_of_view_time_s: float = 0.4
    """Lost sooner when, during low evidence, most of the cloud's weight is outside every image
    this long: a person who walked out of the views is not predicted for ``loss_time_s``."""
    evidence_rate: float = 0.05
    """Rate of the running level of the log evidence (exponential moving average per frame)."""
    redetect: bool = True
    """While the evidence is low, run the initialiser each frame and restart where it finds the person."""
    velocity_decay_s: float = 0.5
    """While the evidence is low, velocities decay with this time constant (s); 0: no decay."""
    low_evidence_weight: float = 0.0
    """While the evidence is low, the likelihood counts with this exponent (1: fully; 0: predict only)."""
    warmup_frames: int = 5
    """Frames after a (re)start that set the evidence's running level; never judged low."""
    verify_drop: float = 2.0
    """A step whose evidence is this far (natural log units) below its running level, but not low
    enough to be judged low, runs the initialiser: the cloud moves to what it finds if the cues
    (with their current targets) prefer that by ``verify_margin``. Negative: never."""
    verify_every_s: float = 0.5
    """At most one such verification per this many seconds (detection is the costly step)."""
    verify_margin: float = 2.0
    """How much higher (natural log units) the found cloud's evidence must be to replace the track."""
    reacquire: bool = True
    """After a loss, while no face is found, score the initialiser's unconfirmed candidates (skin
    blobs matched across cameras) with the cues and their targets of the lost track; resume
    tracking from the best if its evidence is within ``reacquire_drop`` of the lost track's
    running level (a person walking back in from the side shows no frontal face)."""
    reacquire_drop: float = 3.0
    """How far (natural log units) below the lost track's evidence level a candidate may score."""
    reacquire_candidates: int = 4
    """Most candidates scored per frame."""
    refine_layers: int = 3
    """Annealing layers of the ``refine_cues`` (see :meth:`ParticleFilterTracker._refine`)."""
    refine_jitter_m: float = 0.03
    """Standard deviation (m) of the head position's jitter before the first refining layer; each
    later layer jitters less (``(1 - beta)`` of it, ``beta`` the previous layer's exponent), and
    the radius gets a quarter of the position's."""
    refine_velocity_gain: float = 0.3
    """Share of the refinement's shift of the cloud's mean (per second of the step) added to every
    particle's velocity, as an alpha-beta filter's beta: the main cues select velocities that
    move the head towards where they prefer it, the refinement moves it back each step, and
    without this the velocities keep that pull (0.4 m/s on ``walk``); 0: velocities untouched."""


@dataclass
class ParticleFilterParams(ParticleFilterSettings):
    """Config of the ``particle_filter`` tracker (``tracker.*``).

    Components are chosen by registry name; their parameters live under
    ``cue_params.<name>``, ``motion_params.<name>``, ``initialiser_params.<name>``. Every other
    field is a :class:`ParticleFilterSettings` field.
    """

    _name: str = "particle_filter"
    resampler: str = "systematic"
    motion: str = "constant_velocity"
    initialiser: str = "face_detection"
    cues: list[str] = field(default_factory=lambda: ["skin", "body", "stereo"])
    refine_cues: list[str] = field(default_factory=lambda: ["outline"])
    """Cues that weigh the cloud after ``cues``, in ``refine_layers`` annealed layers: for a cue
    far sharper than the predicted cloud (the head's outline), which weighed with the others
    would leave almost all weight on one particle. Empty: one layer of ``cues`` (the paper)."""
    cue_params: Any = None
    motion_params: Any = None
    initialiser_params: Any = None


def _component_params(params_node: Any, name: str) -> Any:
    if params_node is None:
        return None
    if isinstance(params_node, dict):
        return params_node.get(name)
    return getattr(params_node, name, None)


def project_particles(rig: Rig, states: np.ndarray, frame: Frame) -> ParticleViews:
    """Project ``(N, 7)`` states into every camera; cameras without an image see nothing."""
    centres, radii, visible = rig.project(states[:, POSITION], states[:, RADIUS])
    for c, image in enumerate(frame.images):
        if image is None:
            visible[c] = False
    return ParticleViews(states=states, centres=centres, radii=radii, visible=visible)


class ParticleFilterTracker:
    """SIR particle filter composed from a motion model, cues, an initialiser and a resampler."""

    def __init__(
        self,
        rig: Rig,
        motion: MotionModel,
        cues: list[Cue],
        initialiser: Initialiser,
        resampler: Resampler,
        rng: np.random.Generator,
        refine_cues: list[Cue] | tuple[Cue, ...] = (),
        **settings: Any,
    ) -> None:
        """``settings``: fields of :class:`ParticleFilterSettings` (its defaults for the rest),
        kept as attributes of the same names."""
        try:
            given = ParticleFilterSettings(**settings)
        except TypeError as exc:
            raise ConfigError(f"particle filter: {exc}") from None
        if given.n_particles < 1:
            raise ConfigError(f"tracker.n_particles must be >= 1, got {given.n_particles}")
        if not cues:
            raise ConfigError("tracker.cues is empty: a particle filter needs at least one cue")
        if not 0.0 <= given.resample_below <= 1.0:
            raise ConfigError(
                f"tracker.resample_below must be in [0, 1], got {given.resample_below}"
            )
        if not (isinstance(given.refine_layers, int) and given.refine_layers >= 1):
            raise ConfigError(
                f"tracker.refine_layers must be an integer >= 1, got {given.refine_layers!r}"
            )
        if not given.refine_jitter_m >= 0:
            raise ConfigError(f"tracker.refine_jitter_m must be >= 0, got {given.refine_jitter_m}")
        if not 0.0 <= given.refine_velocity_gain <= 1.0:
            raise ConfigError(
                f"tracker.refine_velocity_gain must be in [0, 1], got {given.refine_velocity_gain}"
            )
        self.rig = rig
        self.motion = motion
        self.cues = list(cues)
        self.refine_cues = list(refine_cues)
        self.initialiser = initialiser
        self.resampler = resampler
        self.rng = rng
        for f in fields(ParticleFilterSettings):
            setattr(self, f.name, getattr(given, f.name))
        self.n_particles = int(given.n_particles)
        self.resample_threshold = float(given.resample_below) * self.n_particles
        self.reset()

    def reset(self) -> None:
        self.states: np.ndarray | None = None
        self.log_weights: np.ndarray | None = None
        self._last_time = 0.0
        self._evidence_level: float | None = None
        self._evidence_var = 0.0
        self._bad_since: float | None = None
        self._unseen_since: float | None = None
        self._last_verify = -np.inf
        self._frames_since_start = 0
        # The running evidence level of the last lost track: its cues' targets still describe
        # the person, so a candidate scoring near this level is the person again.
        self._lost_level: float | None = None
        self._reacquired_from = -np.inf  # the lost level this track was re-acquired against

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
        if self.states is None:
            return self._detect(frame)
        return self._track(frame)

    def _detect(self, frame: Frame) -> Estimate:
        if not (self._start(frame) or self._reacquire(frame)):
            return Estimate.none("detecting")
        assert self.states is not None
        views = project_particles(self.rig, self.states, frame)
        return self._weigh_and_estimate(frame, views, dt=0.0)

    def _start(self, frame: Frame) -> bool:
        """Run the initialiser; on success (re)start the particles and the cues' targets."""
        init = self.initialiser.initialise(frame, self.n_particles, self.rng)
        if init is None:
            return False
        views = project_particles(self.rig, init.states, frame)
        for cue in self.cues + self.refine_cues:
            cue.start(frame, views, init.target)
        self._begin_track(
            init.states, init.log_weights - log_sum_exp(init.log_weights), frame.timestamp
        )
        log.info("frame %d: person detected at %s", frame.index, np.round(init.target.position, 3))
        return True

    def _begin_track(
        self,
        states: np.ndarray,
        log_weights: np.ndarray,
        t: float,
        reacquired_from: float = -np.inf,
    ) -> None:
        """A new cloud ``(N, 7)`` with normalised log weights ``(N,)``: the evidence level starts over."""
        self.states, self.log_weights = states, log_weights
        self._last_time = t
        self._evidence_level = None
        self._bad_since = None
        self._unseen_since = None
        self._frames_since_start = 0
        self._reacquired_from = reacquired_from

    def _reacquire(self, frame: Frame) -> bool:
        """Resume a lost track from the best unconfirmed candidate the cues recognise (or not).

        Used only after a loss: the cues keep their targets (the lost person's shirt), so a
        candidate is scored by how much it looks like that person; another person or a hand
        scores far lower. The candidate must reach the lost track's evidence level minus
        ``reacquire_drop``.
        """
        candidates = getattr(self.initialiser, "candidates", None)
        if not self.reacquire or self._lost_level is None or candidates is None:
            return False
        best, best_evidence = None, -np.inf
        for init in candidates(frame, self.n_particles, self.rng, limit=self.reacquire_candidates):
            views = project_particles(self.rig, init.states, frame)
            log_w = init.log_weights - log_sum_exp(init.log_weights)
            evidence = log_sum_exp(log_w + self._log_likelihood(views, frame))
            log.debug(
                "frame %d: candidate at %s: evidence %.1f",
                frame.index,
                np.round(init.target.position, 3),
                evidence,
            )
            if evidence > best_evidence:
                best, best_evidence = (init, log_w), evidence
        if best is None or not best_evidence >= self._lost_level - self.reacquire_drop:
            return False
        init, log_w = best
        self._begin_track(init.states, log_w, frame.timestamp, reacquired_from=self._lost_level)
        log.info(
            "frame %d: person re-acquired by appearance at %s (evidence %.1f, lost level %.1f)",
            frame.index,
            np.round(init.target.position, 3),
            best_evidence,
            self._lost_level,
        )
        return True

    def _track(self, frame: Frame) -> Estimate:
        assert self.states is not None
        dt = max(frame.timestamp - self._last_time, MIN_DT)
        self._last_time = frame.timestamp
        self.states = self.motion.propagate(self.states, dt, self.rng)
        views = project_particles(self.rig, self.states, frame)
        return self._weigh_and_estimate(frame, views, dt)

    def _weigh_and_estimate(self, frame: Frame, views: ParticleViews, dt: float) -> Estimate:
        assert self.states is not None and self.log_weights is not None
        log_lik = self._log_likelihood(views, frame)
        log_w = self.log_weights + log_lik
        log_evidence = log_sum_exp(log_w)
        if not np.isfinite(log_evidence):
            # Every particle is impossible (NaN-free cues make this rare): start over, emit nothing.
            log.warning("frame %d: all particle likelihoods are zero; re-initialising", frame.index)
            self.reset()
            return Estimate.none("lost")

        bad = self._is_bad(log_evidence, bool(np.any(views.visible)))
        if self._reacquired_from > -np.inf and dt > 0 and self._start(frame):
            # A track re-acquired by appearance is provisional: the first face found replaces it
            # (the appearance may have matched hands or another part of the person).
            views = project_particles(self.rig, self.states, frame)
            return self._weigh_and_estimate(frame, views, dt=0.0)
        if not bad and dt > 0 and self._verify_due(frame.timestamp, log_evidence):
            moved = self._verify(frame, log_evidence)
            if moved is not None:
                views, log_lik = moved
                log_w = self.log_weights + log_lik
                log_evidence = log_sum_exp(log_w)
        if bad:
            if self.redetect and dt > 0 and self._start(frame):
                # The person was found again (elsewhere): a fresh cloud beats a drifting one.
                views = project_particles(self.rig, self.states, frame)
                return self._weigh_and_estimate(frame, views, dt=0.0)
            # Weight of the particles some camera can see (prior weights: before this step's cues).
            in_view = float(np.exp(self.log_weights) @ np.any(views.visible, axis=0))
            if self._is_lost(frame.timestamp, out_of_view=in_view < 0.5):
                log.info("frame %d: track lost", frame.index)
                # A re-acquired track that is lost again keeps the standard of the one before.
                level = self._evidence_level if self._evidence_level is not None else -np.inf
                lost_level = max(level, self._reacquired_from)
                self.reset()
                self._lost_level = lost_level if np.isfinite(lost_level) else None
                return Estimate.none("lost")
            # Occluded or looking away: the cues may describe something else now (an occluder,
            # the back of the head). Follow them only as far as ``low_evidence_weight`` says,
            # and let the velocity decay so the prediction holds near the last good position.
            log_w = self.log_weights + self.low_evidence_weight * log_lik
            if self.velocity_decay_s > 0:
                self.states[:, VELOCITY] *= np.exp(-dt / self.velocity_decay_s)
        else:
            self._bad_since = None
            self._unseen_since = None
            if self.refine_cues and dt > 0:
                # Not on low-evidence steps (the head's outline is hidden or not what is seen),
                # nor on the frame of a (re)start, whose cloud is the initialiser's guess.
                log_w = self._refine(frame, log_w, dt)

        weights, _ = normalise_log_weights(log_w)
        n_eff = effective_sample_size(log_w)
        mean = weights @ self.states
        self.log_weights = np.log(np.maximum(weights, 1e-300))
        estimate = Estimate(
            position=mean[POSITION].copy(),
            velocity=mean[VELOCITY].copy(),
            radius=float(mean[RADIUS]),
            state="tracking",
            n_eff=float(n_eff),
            extra={"log_evidence": log_evidence, "coasting": float(bad)},
        )
        if not bad:
            self._end_step(frame, mean, estimate)
        if n_eff < self.resample_threshold:
            idx = self.resampler(weights, self.rng)
            self.states = self.states[idx]
            self.log_weights = np.full(self.states.shape[0], -np.log(self.states.shape[0]))
        return estimate

    def _refine(self, frame: Frame, log_w: np.ndarray, dt: float) -> np.ndarray:
        """Weigh the cloud by the refining cues in annealed layers; returns its new log weights.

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
        drift at random. What the refinement moves the cloud's mean by, ``refine_velocity_gain``
        of it per ``dt`` goes into every velocity (see that setting; measured:
        docs/explanation/measured-defaults.md, section 9).

        Parameters
        ----------
        log_w : (N,) float64
            Log weights of ``self.states`` after the main cues.
        dt : float
            The step's time (s), > 0 (a (re)start's frame is not refined).

        Returns
        -------
        (N,) float64
            Log weights of the refined cloud, which replaces ``self.states``.
        """
        n = self.states.shape[0]
        weights, _ = normalise_log_weights(log_w)  # the main cues' first, then each layer's
        main_mean = weights @ self.states[:, POSITION]
        previous_beta = 0.0
        for layer in range(1, self.refine_layers + 1):
            beta = layer / self.refine_layers
            states = self.states[self.resampler(weights, self.rng)]  # a copy (fancy indexing)
            if layer > 1:
                states[:, VELOCITY] = self.states[:, VELOCITY]
            jitter = self.refine_jitter_m * (1.0 - previous_beta)
            states[:, POSITION] += self.rng.normal(0.0, jitter, (n, 3))
            # |r|: a radius jittered through zero stays a radius (the motion model keeps its limits).
            states[:, RADIUS] = np.abs(states[:, RADIUS] + self.rng.normal(0.0, 0.25 * jitter, n))
            self.states = states
            views = project_particles(self.rig, states, frame)
            log_lik = np.zeros(n)
            for cue in self.refine_cues:
                log_lik += cue.log_likelihood(views, frame)
            log_w = beta * log_lik - np.log(n)
            weights, _ = normalise_log_weights(log_w)
            previous_beta = beta
        if self.refine_velocity_gain:
            shift = weights @ self.states[:, POSITION] - main_mean
            self.states[:, VELOCITY] += self.refine_velocity_gain * shift / dt
        return log_w

    def _log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """``(N,) float64``: the sum of the cues' log likelihoods (Eqs. 11, 19)."""
        log_lik = np.zeros(views.states.shape[0])
        for cue in self.cues:
            log_lik += cue.log_likelihood(views, frame)
        return log_lik

    def _verify_due(self, t: float, log_evidence: float) -> bool:
        """A doubtful step (evidence below its level by ``verify_drop``), not verified recently."""
        level = self._evidence_level
        if self.verify_drop < 0 or level is None or self._frames_since_start <= self.warmup_frames:
            return False
        if log_evidence >= level - self.verify_drop or t - self._last_verify < self.verify_every_s:
            return False
        self._last_verify = t
        return True

    def _verify(self, frame: Frame, log_evidence: float) -> tuple[ParticleViews, np.ndarray] | None:
        """Is the person the initialiser finds a better hypothesis than the track? Move there if so.

        A cloud can slide away (along a viewing ray, in a fast reversal) while every cue still
        scores it plausibly, and the loss criterion, which compares the evidence with its own
        recent level, does not fire. A detection found elsewhere is scored by the same cues with the
        same targets, so a distractor's face (another shirt) does not win; the cues' targets are
        kept. Returns the new cloud's views and log likelihoods, or None when the track stays.
        """
        init = self.initialiser.initialise(frame, self.n_particles, self.rng)
        if init is None:
            return None
        views = project_particles(self.rig, init.states, frame)
        log_lik = self._log_likelihood(views, frame)
        init_log_w = init.log_weights - log_sum_exp(init.log_weights)
        if not log_sum_exp(init_log_w + log_lik) > log_evidence + self.verify_margin:
            return None
        log.info(
            "frame %d: a detection scores better than the track; moved to %s",
            frame.index,
            np.round(init.target.position, 3),
        )
        self.states = init.states
        self.log_weights = init_log_w
        return views, log_lik

    def _end_step(self, frame: Frame, mean: np.ndarray, estimate: Estimate) -> None:
        adaptive = [cue for cue in self.cues if hasattr(cue, "end_step")]
        if adaptive:
            est_views = project_particles(self.rig, mean[None, :], frame)
            for cue in adaptive:
                cue.end_step(frame, est_views, estimate)

    def _is_bad(self, log_evidence: float, any_visible: bool) -> bool:
        """This step's evidence is far below its running level, or no particle is in view.

        "Far" is ``max(loss_drop, loss_sigmas * spread)``: the spread of the evidence over good
        frames differs between scenes and rigs (a real 6 fps recording swings by 10 where a
        rendered scene swings by 2), so a fixed drop alone would either miss occlusions or
        flag ordinary frames. The first ``warmup_frames`` after a start only set the level and
        spread: the detection frame has a concentrated cloud no later step matches.
        """
        self._frames_since_start += 1
        level, var = self._evidence_level, self._evidence_var
        if self._frames_since_start <= self.warmup_frames or level is None:
            k = self._frames_since_start
            if level is None:
                self._evidence_level, self._evidence_var = log_evidence, 0.0
            else:
                delta = log_evidence - level
                self._evidence_level = level + delta / k
                self._evidence_var = var + (delta * (log_evidence - self._evidence_level) - var) / k
            return not any_visible
        threshold = max(self.loss_drop, self.loss_sigmas * float(np.sqrt(var)))
        bad = (not any_visible) or log_evidence < level - threshold
        if not bad:
            delta = log_evidence - level
            self._evidence_level = level + self.evidence_rate * delta
            self._evidence_var = (1 - self.evidence_rate) * (
                var + self.evidence_rate * delta * delta
            )
        return bad

    def _is_lost(self, t: float, out_of_view: bool = False) -> bool:
        """Bad for ``loss_time_s`` seconds in a row, or bad and out of view for ``out_of_view_time_s``."""
        if self._bad_since is None:
            self._bad_since = t
        if not out_of_view:
            self._unseen_since = None
        elif self._unseen_since is None:
            self._unseen_since = t
        if self._unseen_since is not None and t - self._unseen_since >= self.out_of_view_time_s:
            return True
        return t - self._bad_since >= self.loss_time_s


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
    for name in [*params.cues, *params.refine_cues]:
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
        for names in (params.cues, params.refine_cues)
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
        **{f.name: getattr(params, f.name) for f in fields(ParticleFilterSettings)},
    )


__all__ = [
    "ParticleFilterParams",
    "ParticleFilterSettings",
    "ParticleFilterTracker",
    "build_particle_filter",
]
