"""Every hook a cuetrack plugin can implement.

A plugin is a module (or instance) named by an entry point in the ``cuetrack`` group::

    [project.entry-points.cuetrack]
    my_cue = "my_package.plugin"

and implements any of the hooks below with :data:`cuetrack.hookimpl`. Each hook receives a
``register`` callable; call it once per component::

    register(name, "my_package.cue:MyCue", schema=MyParams, summary="one line")

The factory, given as a lazy ``"module:factory"`` reference (imported only when the component is
built, so discovery stays cheap) or as the callable itself, is called as ``factory(params,
context)`` with ``params`` (an instance of the ``schema`` dataclass, validated from config) and a
:class:`cuetrack.config.build.BuildContext` (the camera rig, seeded random streams, the
registry); a class whose constructor takes ``(params, context=None)`` is a factory. ``schema`` is a dataclass whose fields are
the component's config keys with their defaults; cuetrack stores it in Hydra's ConfigStore, so
the component is configurable from the command line without any YAML.

Hooks are called once, when the :class:`~cuetrack.plugin_host.host.PluginHost` loads; call order
between plugins is not defined and must not matter.
"""

from __future__ import annotations

import pluggy

from cuetrack.plugin_host.registry import (
    RegisterCalibrationLoader,
    RegisterCue,
    RegisterInitialiser,
    RegisterMetric,
    RegisterMotion,
    RegisterResampler,
    RegisterTracker,
)

PROJECT = "cuetrack"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def cuetrack_register_cues(register: RegisterCue) -> None:
    """Register observation models (:class:`cuetrack.interfaces.Cue`).

    The factory returns an object with ``start(frame, views, target)`` and
    ``log_likelihood(views, frame) -> (N,)``. Selected by name in ``tracker.cues``; parameters
    under ``tracker.cue_params.<name>``.

    Example::

        @hookimpl
        def cuetrack_register_cues(register):
            register("edge", "my_package.cue:EdgeCue", schema=EdgeParams, summary="gradient at the head outline")
    """


@hookspec
def cuetrack_register_motion_models(register: RegisterMotion) -> None:
    """Register motion models (:class:`cuetrack.interfaces.MotionModel`): ``propagate(states, dt, rng)``.

    Selected by ``tracker.motion``; parameters under ``tracker.motion_params.<name>``.
    """


@hookspec
def cuetrack_register_initialisers(register: RegisterInitialiser) -> None:
    """Register initialisers (:class:`cuetrack.interfaces.Initialiser`).

    Selected by ``tracker.initialiser``; parameters under ``tracker.initialiser_params.<name>``.
    """


@hookspec
def cuetrack_register_resamplers(register: RegisterResampler) -> None:
    """Register resamplers: ``resampler(weights (N,), rng) -> indices (N,)``.

    Selected by ``tracker.resampler``.
    """


@hookspec
def cuetrack_register_trackers(register: RegisterTracker) -> None:
    """Register trackers (:class:`cuetrack.interfaces.Tracker`): ``reset()``, ``step(frame) -> Estimate``.

    Selected by ``tracker=<name>`` on the command line; the schema is the ``tracker`` config node.
    Schema fields named ``cue_params``, ``motion_params``, ``initialiser_params`` are filled with
    the parameters of every registered component of that kind.
    """


@hookspec
def cuetrack_register_metrics(register: RegisterMetric) -> None:
    """Register evaluation metrics (:class:`cuetrack.interfaces.Metric`)."""


@hookspec
def cuetrack_register_calibration_loaders(register: RegisterCalibrationLoader) -> None:
    """Register calibration loaders.

    The factory is called as ``factory(params, context)`` and returns a loader object with
    ``can_load(path) -> bool`` and ``load(path, cameras: list[int] | None) -> Rig``. The first
    loader that can load a file wins.
    """


KINDS: dict[str, str] = {
    "cue": "cuetrack_register_cues",
    "motion": "cuetrack_register_motion_models",
    "initialiser": "cuetrack_register_initialisers",
    "resampler": "cuetrack_register_resamplers",
    "tracker": "cuetrack_register_trackers",
    "metric": "cuetrack_register_metrics",
    "calibration_loader": "cuetrack_register_calibration_loaders",
}
"""Component kind -> the hook that registers components of that kind."""
