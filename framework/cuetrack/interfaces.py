"""The Bayes-filter core's interfaces: every component kind cuetrack composes.

Models know nothing about the algorithm that uses them; trackers compose them explicitly.
Arrays are numpy; particle states are ``(N, 7) float64`` with the columns of :mod:`cuetrack.state`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from pathlib import Path

    from cuetrack.geometry.rig import Rig


class FrameCache:
    """Per-frame memo of derived images, shared by every cue and particle.

    A cue asks ``frame.cache.get(("hsv_bins", cam, 30, 32, 10), compute)``; the first caller
    computes, the rest reuse. The cache lives and dies with its :class:`Frame`.
    """

    def __init__(self) -> None:
        self._store: dict[Any, Any] = {}

    def get(self, key: Any, compute: Callable[[], Any]) -> Any:
        try:
            return self._store[key]
        except KeyError:
            value = compute()
            self._store[key] = value
            return value

    def __contains__(self, key: Any) -> bool:
        return key in self._store


@dataclass
class Frame:
    """One time step of a multi-camera source.

    Attributes
    ----------
    index : int
        Position of the frame in its source (0-based); the ``frame`` column of the files.
    timestamp : float
        Capture time in seconds.
    images : tuple of ((H, W, 3) uint8 BGR ndarray or None)
        One image per camera of the rig, in rig order; ``None`` where a camera delivered nothing
        (fault, dropped or unreadable frame): cues treat that camera as unobserved.
    cache : FrameCache
        Derived images (HSV, bin indices, skin maps) computed once per frame.
    """

    index: int
    timestamp: float
    images: tuple[np.ndarray | None, ...]
    cache: FrameCache = field(default_factory=FrameCache)

    @property
    def n_cameras(self) -> int:
        return len(self.images)


@dataclass
class ParticleViews:
    """Particles and their projections into every camera, computed once per step.

    Attributes
    ----------
    states : (N, 7) float64
        Particle states ``x y z vx vy vz r`` in reference-camera metres.
    centres : (C, N, 2) float64
        Projected head centre (u, v) in pixels per camera (distortion applied).
    radii : (C, N) float64
        Projected head radius in pixels per camera (``f * r / z``).
    visible : (C, N) bool
        The head centre is in front of the camera, inside its image, and the camera has an image.
    """

    states: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    visible: np.ndarray

    @property
    def n_particles(self) -> int:
        return int(self.states.shape[0])


@dataclass
class Estimate:
    """A tracker's output for one frame (one row of tracks.csv).

    ``position`` is NaN (3,) where the tracker has no estimate.
    ``state`` is one of ``"detecting"``, ``"tracking"``, ``"lost"`` (free text for other trackers).
    """

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    radius: float = float("nan")
    state: str = "tracking"
    n_eff: float = float("nan")
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def has_position(self) -> bool:
        return bool(np.all(np.isfinite(self.position)))

    @classmethod
    def none(cls, state: str = "detecting") -> Estimate:
        return cls(position=np.full(3, np.nan), state=state)


@runtime_checkable
class MotionModel(Protocol):
    """State propagation ``p(x_t | x_{t-1})`` (Eq. 8)."""

    def propagate(self, states: np.ndarray, dt: float, rng: np.random.Generator) -> np.ndarray:
        """Return new ``(N, 7)`` states ``dt`` seconds later; must not modify ``states``."""
        ...


@runtime_checkable
class Cue(Protocol):
    """An observation model: log p(z_t | x_t) for every particle, summed over cameras.

    A cue returns log values, never raw probabilities, and never NaN or ``+inf`` (``-inf`` rules
    a particle out): a particle that a camera cannot see gets a documented finite value there
    (see :func:`cuetrack.vision.cue_utils.sum_over_cameras`). The arrays of ``views`` are
    read-only; the particle filter checks every result (:mod:`cuetrack.filtering.cue_contract`).
    Cues that need a per-camera reference (a target histogram) receive it in :meth:`start`.
    """

    name: str

    def start(self, frame: Frame, views: ParticleViews, target: TargetInfo) -> None:
        """Called once when tracking (re)starts, with the frame the person was detected in."""
        ...

    def log_likelihood(self, views: ParticleViews, frame: Frame) -> np.ndarray:
        """Return ``(N,) float64`` log likelihoods."""
        ...


@runtime_checkable
class AdaptiveCue(Cue, Protocol):
    """A cue that updates its reference after each step (optional; e.g. Nummiaro's target update).

    The particle filter calls ``end_step`` on every cue that is an ``AdaptiveCue``
    (``isinstance(cue, AdaptiveCue)``) after each step that was not low in evidence, with the
    views of the single estimated state (``N = 1``) and the step's :class:`Estimate`.
    """

    def end_step(self, frame: Frame, estimate_views: ParticleViews, estimate: Estimate) -> None: ...


@dataclass
class TargetInfo:
    """What an initialiser found: the person's face in each camera at detection time.

    Attributes
    ----------
    position : (3,) float64
        Triangulated head centre, reference-camera metres.
    radius : float
        Head radius estimate in metres.
    face_boxes : list of ((4,) int ndarray ``x, y, w, h``) or None, one per camera
    """

    position: np.ndarray
    radius: float
    face_boxes: list[np.ndarray | None]


@dataclass
class Initialisation:
    """An initialiser's result: starting particles and what it saw."""

    states: np.ndarray  # (N, 7)
    log_weights: np.ndarray  # (N,)
    target: TargetInfo


@runtime_checkable
class Initialiser(Protocol):
    """Finds the person and draws the starting particle set (paper Sec. 6).

    Optional: ``candidates`` (see :class:`CandidateInitialiser`).
    """

    def initialise(
        self, frame: Frame, n_particles: int, rng: np.random.Generator
    ) -> Initialisation | None:
        """Return the starting particles, or None while nobody is found."""
        ...


class Resampler(Protocol):
    """Draws ancestor indices from normalised weights."""

    def __call__(self, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``weights``: (N,) float64 summing to 1. Returns (N,) int64 indices."""
        ...


@runtime_checkable
class Tracker(Protocol):
    """Every tracker, particle filter and baseline alike, so comparisons are symmetric."""

    def reset(self) -> None:
        """Forget everything; the next frame starts from detection."""
        ...

    def step(self, frame: Frame) -> Estimate:
        """Consume one frame, return this frame's estimate."""
        ...


@runtime_checkable
class Source(Protocol):
    """A multi-camera source of frames: a sequence on disk, a simulator, live cameras."""

    rig: Rig
    name: str

    def __iter__(self) -> Iterator[Frame]: ...


@runtime_checkable
class Metric(Protocol):
    """Accumulates estimates against ground truth; returns named numbers."""

    def update(self, frame_index: int, estimate: Estimate, truth: np.ndarray | None) -> None:
        """``truth``: (3,) or (4,) (x, y, z[, r]) in metres, or None where the head is absent."""
        ...

    def result(self) -> dict[str, float]: ...


# --- optional capabilities and the plugin-edge kinds (plugin host, registry, contract tests) ---


@runtime_checkable
class CandidateInitialiser(Initialiser, Protocol):
    """An initialiser that also offers unconfirmed hypotheses (optional).

    A tracker may score them with its cues to re-acquire a lost person when ``initialise``
    finds nothing (the particle filter's ``tracker.reacquire``).
    """

    def candidates(
        self, frame: Frame, n_particles: int, rng: np.random.Generator, limit: int = 4
    ) -> list[Initialisation]:
        """At most ``limit`` starting clouds, best first (possibly none)."""
        ...


class FoundHead(Protocol):
    """A head an initialiser found (a face match): where and how large."""

    position: np.ndarray
    """(3,) float64, reference metres."""
    radius: float
    """Metres."""


@runtime_checkable
class ProposingInitialiser(Initialiser, Protocol):
    """An initialiser that can find the head in a frame while a track runs (optional).

    The particle filter draws a share of its particles around what it finds
    (``tracker.proposal``): the search near the cloud every step, the whole images now and then.
    """

    def detect(self, frame: Frame) -> FoundHead | None:
        """The head found anywhere in ``frame`` (the costly search), or None."""
        ...

    def detect_near(
        self, frame: Frame, position: np.ndarray, cov: np.ndarray, radius: float
    ) -> FoundHead | None:
        """The head found near a predicted one (position ``(3,)``, its covariance ``(3, 3)``,
        radius in metres): a search of small windows, or None."""
        ...


@runtime_checkable
class HeadLocalisingCue(Cue, Protocol):
    """A cue that claims to single out the head: the true head outscores a head 0.5 m away.

    Declared with a class attribute ``localises_head = True``; the cue contract tests
    (tests/contract) then check the claim on rendered scenes. Colour cues that score any skin or
    shirt-coloured area alike do not declare it.
    """

    localises_head: bool


@runtime_checkable
class CalibrationLoader(Protocol):
    """Reads a camera rig from a calibration in one format (``calibration_loader`` components)."""

    def can_load(self, path: Path) -> bool:
        """Whether ``path`` (a file or a folder) holds a calibration this loader reads."""
        ...

    def load(self, path: Path, cameras: list[int] | None) -> Rig:
        """The rig; ``cameras`` selects and orders camera ids (the first is the reference)."""
        ...
