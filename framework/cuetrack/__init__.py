"""cuetrack: 3D head tracking with calibrated cameras and a colour-based particle filter.

The public facade. For scripts and notebooks, the Python API (:mod:`cuetrack.api`):
:func:`open_sequence`, :func:`compose_tracker`, :meth:`ComposedTracker.track` and
:func:`evaluate`, with the command line's composition and checks (errors are
:class:`CuetrackError`: :class:`ConfigError`, :class:`DataError`). For plugins: what a plugin
needs is here or in the documented submodules (``cuetrack.interfaces``, ``cuetrack.geometry``,
``cuetrack.vision``).
"""

from importlib.metadata import PackageNotFoundError, version

from cuetrack.api import (
    ComposedTracker,
    TrackedFrame,
    TrackResult,
    compose_tracker,
    evaluate,
    open_sequence,
)
from cuetrack.errors import ConfigError, CuetrackError, DataError
from cuetrack.interfaces import (
    Cue,
    Estimate,
    Frame,
    FrameCache,
    Initialisation,
    Initialiser,
    Metric,
    MotionModel,
    ParticleViews,
    Resampler,
    Source,
    TargetInfo,
    Tracker,
)
from cuetrack.plugin_host.hookspecs import hookimpl

try:  # one place for the version: pyproject.toml, through the installed metadata
    __version__ = version("cuetrack")
except PackageNotFoundError:  # pragma: no cover - a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "ComposedTracker",
    "ConfigError",
    "Cue",
    "CuetrackError",
    "DataError",
    "Estimate",
    "Frame",
    "FrameCache",
    "Initialisation",
    "Initialiser",
    "Metric",
    "MotionModel",
    "ParticleViews",
    "Resampler",
    "Source",
    "TargetInfo",
    "TrackResult",
    "TrackedFrame",
    "Tracker",
    "__version__",
    "compose_tracker",
    "evaluate",
    "hookimpl",
    "open_sequence",
]
