"""Checking a whole ``cuetrack-eval`` sweep before any job runs.

Hydra's basic sweeper takes its jobs from ``hydra.sweeper.params`` in the config (an experiment
such as ``experiment=paper`` sets them) *and* the command line. :func:`sweep_jobs` expands both
the way the sweeper does; :func:`prepare_sweep` composes every job, checks it (registered
tracker, cues and metrics; sequence folders that exist and open; simulator settings), warns once
about absent optional sequences, renders every simulated scene that is not cached yet, and
builds every distinct tracker config once (on the rig of its first sequence), so a value the
tracker refuses (``tracker.n_particles=0``) fails before job 0 as it would in its job. A mistake
fails in seconds with one line instead of after hours, and parallel jobs never render the same
scene at the same time.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from cuetrack.errors import ConfigError, CuetrackError, hydra_error_line

log = logging.getLogger(__name__)


def _is_hydra(override: str) -> bool:
    key = override.lstrip("+~")
    return key.startswith("hydra.") or key.startswith("hydra/") or key == "hydra"


def command_line_overrides(argv: Sequence[str]) -> tuple[list[str], bool]:
    """The ``key=value`` overrides of a command line (Hydra's own flags dropped), and ``-m``."""
    from cuetrack.config.compose import user_overrides as _user_overrides

    overrides, multirun = _user_overrides(list(argv))
    return [o for o in overrides if not _is_hydra(o)], multirun


def sweep_jobs(config_name: str, argv: Sequence[str]) -> list[list[str]]:
    """Every job's overrides, as Hydra's basic sweeper will launch them.

    Parameters
    ----------
    config_name : str
        Primary config (``"eval"``).
    argv : sequence of str
        The command line (``-m``, overrides; Hydra's own ``hydra.*`` overrides are ignored).

    Raises
    ------
    CuetrackError
        An unparsable override or a config that does not compose (one line).
    """
    from hydra import compose
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from cuetrack.config.compose import command_line_hydra

    overrides, multirun = command_line_overrides(argv)
    parser = OverridesParser.create()
    try:
        parsed = parser.parse_overrides(overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        raise CuetrackError(f"command line: {hydra_error_line(exc)}") from None
    if not multirun:
        return [overrides]
    fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
    try:
        # The search path Hydra will use (--config-dir); it clears Hydra's global state around it.
        with command_line_hydra(list(argv)):
            cfg = compose(config_name=config_name, overrides=fixed, return_hydra_config=True)  # type: ignore[arg-type]
            params = cfg.hydra.sweeper.get("params", None)
            params = {} if params is None else OmegaConf.to_container(params, resolve=True)
    except (HydraException, OmegaConfBaseException) as exc:
        raise CuetrackError(f"config: {hydra_error_line(exc)}") from None
    # hydra.sweeper.params.KEY=VALUE on the command line replaces the config's entry
    from cuetrack.config.compose import user_overrides as _user_overrides

    prefix = "hydra.sweeper.params."
    for raw in _user_overrides(list(argv))[0]:
        key, _, value = raw.lstrip("+").partition("=")
        if key.startswith(prefix):
            params[key[len(prefix) :]] = value  # type: ignore[call-overload, index]
    from_config = [f"{key}={value}" for key, value in params.items()]  # type: ignore[str-bytes-safe, union-attr]
    try:
        every = parser.parse_overrides(from_config + overrides)
        batches = BasicSweeper.split_arguments(every, max_batch_size=None)
    except (HydraException, OmegaConfBaseException) as exc:
        raise CuetrackError(f"sweep: {hydra_error_line(exc)}") from None
    return [job for batch in batches for job in batch] or [[]]


@dataclass
class SweepPlan:
    """What :func:`prepare_sweep` found.

    Attributes
    ----------
    jobs : list of list of str
        Every job's overrides.
    folders : list of str
        Sequence folders used (each opened once to validate it).
    scenes : list of str
        Simulated scenes (label, settings) rendered or found in the cache.
    skipped : list of str
        Absent optional sequence folders (their jobs will be skipped).
    """

    jobs: list[list[str]] = field(default_factory=list)
    folders: list[str] = field(default_factory=list)
    scenes: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)


def check_job(cfg: Any, registry: Any) -> None:
    """Registry-level checks of one composed eval config (tracker, cues, metrics)."""
    from cuetrack.config.compose import check_config
    from cuetrack.evaluation.selection import check_metrics

    check_config(cfg)
    check_metrics(registry, list(cfg.metrics), cfg.get("metric_params"))
    if cfg.max_frames is not None and int(cfg.max_frames) < 1:
        raise ConfigError(f"max_frames={cfg.max_frames}: must be at least 1")
    if cfg.n_frames is not None and int(cfg.n_frames) < 1:
        raise ConfigError(f"n_frames={cfg.n_frames}: must be at least 1")


def prepare_sweep(
    config_name: str, argv: Sequence[str], render: bool = True, progress: bool = True
) -> SweepPlan:
    """Compose and check every job of the command line; render missing simulated scenes.

    Raises
    ------
    CuetrackError
        The first problem, as one line naming the job's overrides.
    """
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from cuetrack.config.compose import command_line_hydra, user_overrides
    from cuetrack.config.given_keys import check_given_keys
    from cuetrack.config.launchers import check_launcher
    from cuetrack.config.renamed import check_renamed_keys, renamed_hint
    from cuetrack.evaluation.job import skip_message
    from cuetrack.evaluation.sources import (
        SequenceSpec,
        open_sequence,
        sequence_spec,
        simulator_config,
    )
    from cuetrack.plugin_host.host import default_host

    check_launcher(argv)
    check_renamed_keys(user_overrides(list(argv))[0])
    registry = default_host().registry
    plan = SweepPlan(jobs=sweep_jobs(config_name, argv))
    specs: dict[Any, SequenceSpec] = {}
    # one job per distinct tracker config: its config, its sequence's key, its overrides
    trackers: dict[str, tuple[Any, str, str]] = {}
    composed: list[tuple[Any, list[str]]] = []
    with command_line_hydra(list(argv)):  # the search path Hydra will use (--config-dir)
        for job in plan.jobs:
            where = " ".join(job) or "(no overrides)"
            try:
                cfg = compose(config_name=config_name, overrides=job)
                check_job(cfg, registry)
                spec = sequence_spec(cfg)
                tracker_key = OmegaConf.to_yaml(cfg.tracker, resolve=True)
            except (HydraException, OmegaConfBaseException) as exc:
                line = hydra_error_line(exc)
                raise CuetrackError(f"config: {line}{renamed_hint(line)} [job: {where}]") from None
            except CuetrackError as exc:
                raise type(exc)(f"{exc} [job: {where}]") from None
            composed.append((cfg, list(job)))
            key = repr((spec.folder, spec.scenario, spec.scene_seed, spec.n_frames, spec.overrides))
            specs.setdefault(key, spec)
            trackers.setdefault(tracker_key, (cfg, key, where))
    check_given_keys(composed)  # before any scene is rendered

    for spec in specs.values():
        if spec.is_simulated:
            simulator_config(spec)  # a bad scenario name or setting: ConfigError now
        elif spec.missing:
            if not spec.optional:
                raise ConfigError(f"sequence folder '{spec.folder}' not found")
            message = skip_message(spec)
            print(f"cuetrack: warning: {message}", file=sys.stderr)
            plan.skipped.append(str(spec.folder))
        else:
            open_sequence(spec)  # validates calibration, images, timestamps, ground truth
            plan.folders.append(str(spec.folder))
    scenes = [s for s in specs.values() if s.is_simulated]
    if render and scenes:
        render_scenes(scenes, progress=progress)
        plan.scenes.extend(s.label for s in scenes)
    if render:
        check_trackers(trackers.values(), specs)
    return plan


def check_trackers(jobs: Any, specs: dict[Any, Any]) -> None:
    """Build each ``(cfg, sequence key, where)`` job's tracker on its sequence's rig.

    Raises
    ------
    CuetrackError
        The tracker refuses a value: its one line and the job's overrides.
    """
    from cuetrack.config.compose import build_tracker_for
    from cuetrack.evaluation.sources import open_sequence

    rigs: dict[Any, Any] = {}
    for cfg, key, where in jobs:
        spec = specs[key]
        if spec.missing:
            continue  # an absent optional sequence: its jobs are skipped
        if key not in rigs:
            rigs[key] = open_sequence(spec).rig
        try:
            build_tracker_for(cfg, rigs[key])
        except CuetrackError as exc:
            raise type(exc)(f"{exc} [job: {where}]") from None
        except (ValueError, TypeError) as exc:  # a plugin's own check of its settings
            raise ConfigError(f"tracker: {exc} [job: {where}]") from None


def _is_cached(spec: Any) -> bool:
    from cuetrack.evaluation.sources import simulator_config
    from cuetrack.sim.sequence import cache_key, default_cache_dir

    return (default_cache_dir() / cache_key(simulator_config(spec))).is_dir()


def _render(spec: Any) -> str:
    from cuetrack.evaluation.sources import sequence_folder

    return str(sequence_folder(spec))


def render_scenes(specs: Sequence[Any], progress: bool = True, workers: int | None = None) -> None:
    """Render every simulated scene of ``specs`` that is not cached yet, in parallel processes.

    Parameters
    ----------
    specs : sequence of SequenceSpec
        Simulated scenes.
    progress : bool
    workers : int, optional
        Processes (default: one per CPU, at most one per scene).
    """
    import os
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from multiprocessing import get_context

    from cuetrack.progress import progress_bar

    todo = [s for s in specs if not _is_cached(s)]
    if not todo:
        return
    workers = max(1, min(len(todo), workers or os.cpu_count() or 1))
    bar = progress_bar(
        total=len(todo), enabled=progress, desc="rendering simulated scenes", unit="scene"
    )
    try:
        if workers == 1:
            for spec in todo:
                _render(spec)
                bar.update()
            return
        # spawn: a fresh interpreter per worker (no fork of a process that may hold threads)
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_render, spec) for spec in todo]
            for future in as_completed(futures):
                future.result()  # a rendering error is raised here
                bar.update()
    finally:
        bar.close()
