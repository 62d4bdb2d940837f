"""The particle filter's settings, grouped by the part of the filter each configures.

Every ``tracker.*`` key of the ``particle_filter`` tracker is a field here; ``conf/tracker/
particle_filter.yaml`` holds only what differs from these defaults. ``validate`` names the key
of a bad value (``tracker.refine.layers must be an integer >= 1, got 0``).
See docs/explanation/design-decisions.md and measured-defaults.md for the measured defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from cuetrack.errors import ConfigError


@dataclass
class EvidenceSettings:
    """The evidence monitor (``tracker.evidence.*``): the running level of a track's log evidence
    and when a step is judged low against it (:class:`cuetrack.filtering.supervision.EvidenceMonitor`)."""

    rate: float = 0.05
    """Rate of the running level of the log evidence (exponential moving average per frame)."""
    warmup_frames: int = 5
    """Frames after a (re)start that set the evidence's running level; never judged low."""
    low_drop: float = 6.0
    """Least drop (natural log units) of the step's log evidence below its running level that is low."""
    low_sigmas: float = 4.0
    """A drop is low only if also more than this many running standard deviations of the evidence."""


@dataclass
class LowEvidenceSettings:
    """What a low-evidence step does (``tracker.low_evidence.*``)."""

    redetect: bool = True
    """Run the initialiser each low-evidence frame and restart where it finds the person."""
    likelihood_weight: float = 0.0
    """The likelihood counts with this exponent (1: fully; 0: predict only)."""
    velocity_decay_s: float = 0.5
    """Velocities decay with this time constant (s); 0: no decay."""


@dataclass
class LossSettings:
    """When a track is lost (``tracker.loss.*``)."""

    time_s: float = 1.5
    """How long the evidence may stay low (or the cloud out of view) before the track is lost."""
    out_of_view_time_s: float = 0.4
    """Lost sooner when, during low evidence, most of the cloud's weight is outside every image
    this long: a person who walked out of the views is not predicted for ``time_s``."""


@dataclass
class VerifySettings:
    """Verification of doubtful steps against a detection (``tracker.verify.*``)."""

    drop: float = 2.0
    """A step whose evidence is this far (natural log units) below its running level, but not low
    enough to be judged low, runs the initialiser: the cloud moves to what it finds if the cues
    (with their current targets) prefer that by ``margin``. Negative: never."""
    every_s: float = 0.5
    """At most one verification per this many seconds (detection is the costly step)."""
    margin: float = 2.0
    """How much higher (natural log units) the found cloud's evidence must be to replace the track."""


@dataclass
class ReacquireSettings:
    """Re-acquisition of a lost person by appearance (``tracker.reacquire.*``)."""

    enabled: bool = True
    """After a loss, while no face is found, score the initialiser's unconfirmed candidates (skin
    blobs matched across cameras) with the cues and their targets of the lost track; resume
    tracking from the best if its evidence is within ``drop`` of the lost track's running level
    (a person walking back in from the side shows no frontal face)."""
    drop: float = 3.0
    """How far (natural log units) below the lost track's evidence level a candidate may score."""
    candidates: int = 4
    """Most candidates scored per frame."""


@dataclass
class ProposalSettings:
    """Face detections in the proposal (``tracker.proposal.*``; :mod:`cuetrack.filtering.proposal`)."""

    share: float = 0.0
    """Share of the particles redrawn, each tracking step, around the face the initialiser finds
    near the cloud (or anywhere in the images, at most every ``whole_every_s``); 0: off."""
    position_std: float = 0.03
    """Spread (m) of the redrawn particles around the triangulated face: about its error (a mean
    3.1 cm on development family scenes, measured-defaults.md section 10)."""
    whole_every_s: float = 0.5
    """Search the whole images at most this often (s) when no face is found near the cloud."""


@dataclass
class RefineSettings:
    """The annealed refinement by the refining cues (``tracker.refine.*``; see
    :func:`cuetrack.filtering.sir.refine`)."""

    layers: int = 3
    """Annealing layers of the refining cues."""
    jitter_m: float = 0.03
    """Standard deviation (m) of the head position's jitter before the first refining layer; each
    later layer jitters less (``(1 - beta)`` of it, ``beta`` the previous layer's exponent), and
    the radius gets a quarter of the position's."""
    velocity_gain: float = 0.3
    """Share of the refinement's shift of the cloud's mean (per second of the step) added to every
    particle's velocity, as an alpha-beta filter's beta: the main cues select velocities that
    move the head towards where they prefer it, the refinement moves it back each step, and
    without this the velocities keep that pull (0.4 m/s on ``walk``); 0: velocities untouched."""


@dataclass
class ParticleFilterSettings:
    """The particle filter's own settings (every ``tracker.*`` key but the components)."""

    n_particles: int = 400
    """Particles (the paper: 400)."""
    resample_below: float = 0.25
    """Resample when N_eff (Eq. 6) falls below this fraction of n_particles (paper: 100 of 400)."""
    evidence: EvidenceSettings = field(default_factory=EvidenceSettings)
    low_evidence: LowEvidenceSettings = field(default_factory=LowEvidenceSettings)
    loss: LossSettings = field(default_factory=LossSettings)
    verify: VerifySettings = field(default_factory=VerifySettings)
    reacquire: ReacquireSettings = field(default_factory=ReacquireSettings)
    proposal: ProposalSettings = field(default_factory=ProposalSettings)
    refine: RefineSettings = field(default_factory=RefineSettings)

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the ``tracker.*`` key of the first bad value."""
        if not self.n_particles >= 1:
            raise ConfigError(f"tracker.n_particles must be >= 1, got {self.n_particles}")
        if not 0.0 <= self.resample_below <= 1.0:
            raise ConfigError(
                f"tracker.resample_below must be in [0, 1], got {self.resample_below}"
            )
        proposal = self.proposal
        if not 0.0 <= proposal.share <= 1.0:
            raise ConfigError(f"tracker.proposal.share must be in [0, 1], got {proposal.share}")
        if not proposal.position_std > 0:
            raise ConfigError(
                f"tracker.proposal.position_std must be > 0, got {proposal.position_std}"
            )
        if not proposal.whole_every_s >= 0:
            raise ConfigError(
                f"tracker.proposal.whole_every_s must be >= 0, got {proposal.whole_every_s}"
            )
        refine = self.refine
        if not (isinstance(refine.layers, int) and refine.layers >= 1):
            raise ConfigError(
                f"tracker.refine.layers must be an integer >= 1, got {refine.layers!r}"
            )
        if not refine.jitter_m >= 0:
            raise ConfigError(f"tracker.refine.jitter_m must be >= 0, got {refine.jitter_m}")
        if not 0.0 <= refine.velocity_gain <= 1.0:
            raise ConfigError(
                f"tracker.refine.velocity_gain must be in [0, 1], got {refine.velocity_gain}"
            )


@dataclass
class RefineParams(RefineSettings):
    """``tracker.refine.*``: the refining cues and their annealing."""

    cues: list[str] = field(default_factory=lambda: ["outline"])
    """Registered cues that weigh the cloud after ``tracker.cues``, in ``layers`` annealed layers:
    for a cue far sharper than the predicted cloud (the head's outline), which weighed with the
    others would leave almost all weight on one particle. Empty: one layer of ``cues`` (the paper)."""


@dataclass
class ParticleFilterParams(ParticleFilterSettings):
    """Config of the ``particle_filter`` tracker (``tracker.*``).

    Components are chosen by registry name; their parameters live under
    ``cue_params.<name>``, ``motion_params.<name>``, ``initialiser_params.<name>``. Every other
    field is a :class:`ParticleFilterSettings` field.
    """

    _name: str = "particle_filter"
    resampler: str = "systematic"
    """Registered resampler (`cuetrack-plugins --kind resampler`)."""
    motion: str = "constant_velocity"
    """Registered motion model; its parameters are `motion_params.<name>`."""
    initialiser: str = "face_detection"
    """Registered initialiser; its parameters are `initialiser_params.<name>`."""
    cues: list[str] = field(default_factory=lambda: ["skin", "body", "stereo"])
    """Registered cues; their log likelihoods add up (Eqs. 11, 19); parameters `cue_params.<name>`."""
    refine: RefineParams = field(default_factory=RefineParams)
    cue_params: Any = None
    motion_params: Any = None
    initialiser_params: Any = None

    def settings(self) -> ParticleFilterSettings:
        """The filter's own settings (the refining cues' names are the factory's business)."""
        r = self.refine
        return ParticleFilterSettings(
            n_particles=self.n_particles,
            resample_below=self.resample_below,
            evidence=self.evidence,
            low_evidence=self.low_evidence,
            loss=self.loss,
            verify=self.verify,
            reacquire=self.reacquire,
            proposal=self.proposal,
            refine=RefineSettings(
                layers=r.layers, jitter_m=r.jitter_m, velocity_gain=r.velocity_gain
            ),
        )


__all__ = [
    "EvidenceSettings",
    "LossSettings",
    "LowEvidenceSettings",
    "ParticleFilterParams",
    "ParticleFilterSettings",
    "ProposalSettings",
    "ReacquireSettings",
    "RefineParams",
    "RefineSettings",
    "VerifySettings",
]
