"""Composing a run below the command line: overrides, the search path, checks, the tracker.

The CLI (:mod:`cuetrack.cli.common`) and the evaluation (sweeps, jobs) both use these; neither
imports the other for them.

* The command line is composed once up front (every combination of a ``-m`` sweep), so a typo in
  a key or a registry name fails in a second with one line, before any job runs. It composes
  with the search path Hydra will use (``--config-path``, ``--config-dir``, ``--config-name``,
  ``hydra.searchpath``), and checks that ``hydra/<group>=<option>`` names an installed option.
* ``plugins.disable=[name,...]`` is read from the command line before anything is composed
  (plugins provide the schemas a config is composed over): :func:`disabled_plugins`.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.config.given_keys import check_given_keys
from cuetrack.config.renamed import check_renamed_keys, renamed_hint
from cuetrack.errors import CuetrackError, hydra_error_line
from cuetrack.interfaces import Tracker

CONFIG_MODULE = "cuetrack.conf"
PLUGINS_DISABLE_KEY = "plugins.disable"


def user_overrides(argv: list[str]) -> tuple[list[str], bool]:
    """The plain ``key=value`` overrides of a Hydra command line, and whether it is a multirun."""
    multirun = any(a in ("-m", "--multirun") for a in argv)
    overrides = []
    skip_next = False
    for arg in argv:
        if skip_next:
            skip_next = False
            continue
        if arg in ("-cp", "--config-path", "-cn", "--config-name", "-cd", "--config-dir"):
            skip_next = True
            continue
        if arg.startswith("-"):
            continue
        overrides.append(arg)
    return overrides, multirun


def disabled_plugins(argv: list[str]) -> list[str]:
    """The plugin names of a ``plugins.disable=[a,b]`` override on the command line ([] if none).

    Raises
    ------
    CuetrackError
        The override is malformed, swept (``-m plugins.disable=[a],[b]``: one process loads one
        set of plugins) or not a list of names.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    overrides, _ = user_overrides(argv)
    found: list[str] = []
    for raw in overrides:
        if raw.lstrip("+~").partition("=")[0] != PLUGINS_DISABLE_KEY:
            continue
        try:
            override = OverridesParser.create().parse_overrides([raw])[0]
        except HydraException as exc:
            raise CuetrackError(f"command line: {hydra_error_line(exc)}") from None
        if override.is_sweep_override():
            raise CuetrackError(
                f"{raw}: {PLUGINS_DISABLE_KEY} cannot be swept (plugins load once per command)"
            )
        value = override.value() if not override.is_delete() else []
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise CuetrackError(f"{raw}: {PLUGINS_DISABLE_KEY} must be a list of plugin names")
        found = [str(v) for v in value]
    return found


def _check_plugins_disable(cfg: Any, wanted: list[str]) -> None:
    """A config file must not set ``plugins.disable``: plugins load before it is composed."""
    plugins = cfg.get("plugins") if hasattr(cfg, "get") else None
    composed = list(plugins.get("disable") or []) if plugins is not None else []
    if composed != wanted:
        raise CuetrackError(
            f"{PLUGINS_DISABLE_KEY} = {composed}: set it on the command line "
            f"(or CUETRACK_DISABLE_PLUGINS), not in a config file: plugins load before the "
            "config is composed"
        )


def _combinations(overrides: list[str]) -> list[list[str]]:
    """Every job's overrides of a sweep (Hydra's own parser and basic sweeper)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    batches = BasicSweeper.split_arguments(parsed, max_batch_size=None)
    return [job for batch in batches for job in batch] or [[]]


def parse_hydra_args(argv: list[str]) -> argparse.Namespace | None:
    """``argv`` parsed by Hydra's own argument parser; None if Hydra would refuse it (it says why)."""
    from hydra._internal.utils import get_args_parser

    try:
        with contextlib.redirect_stderr(io.StringIO()):
            return get_args_parser().parse_args(argv)
    except SystemExit:
        return None


def _check_search_path_folders(overrides: list[str]) -> None:
    """Every local folder of ``hydra.searchpath=[...]`` exists (Hydra only warns, then ignores it)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    for override in overrides:
        try:
            entries = OverridesParser.create().parse_overrides([override])[0].value()
        except HydraException as exc:
            raise CuetrackError(f"command line: {hydra_error_line(exc)}") from None
        for entry in entries if isinstance(entries, list) else [entries]:
            entry = str(entry)
            if entry.startswith(("pkg://", "structured://")):
                continue
            folder = entry[len("file://") :] if entry.startswith("file://") else entry
            if not os.path.isdir(folder):
                raise CuetrackError(f"hydra.searchpath: {entry}: no such directory")


def _search_path(args: argparse.Namespace, task: Callable[..., Any] | None) -> Any:
    """The config search path Hydra will build for this command line (``-cp``, ``-cd``, plugins).

    The same steps as Hydra's ``_run_hydra``; ``hydra.searchpath`` overrides are applied by
    ``compose`` itself (their local folders are checked here, with ``--config-dir``'s).
    """
    from hydra._internal.utils import (
        create_automatic_config_search_path,
        detect_calling_file_or_module_from_task_function,
    )
    from hydra.core.config_search_path import SearchPathQuery

    calling_file, calling_module = (None, None)
    if task is not None:
        calling_file, calling_module = detect_calling_file_or_module_from_task_function(task)
    config_path = args.config_path if args.config_path is not None else f"pkg://{CONFIG_MODULE}"
    search_path = create_automatic_config_search_path(calling_file, calling_module, config_path)
    if args.config_dir is not None:
        config_dir = os.path.abspath(args.config_dir)
        if not os.path.isdir(config_dir):
            raise CuetrackError(f"--config-dir {args.config_dir}: no such directory")
        search_path.prepend(
            provider="command-line",
            path=f"file://{config_dir}",
            anchor=SearchPathQuery(provider="schema"),
        )
    _check_search_path_folders([o for o in args.overrides if o.startswith("hydra.searchpath=")])
    return search_path


def _check_hydra_groups(overrides: list[str]) -> None:
    """``hydra/<group>=<option>`` overrides name an installed option (a launcher, a sweeper...)."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    loader = GlobalHydra.instance().config_loader()
    for override in OverridesParser.create().parse_overrides(overrides):
        group = override.key_or_group
        if not group.startswith("hydra/") or override.is_delete():
            continue
        options = loader.get_group_options(group)
        wanted = (
            [str(v) for v in override.sweep_string_iterator()]
            if override.is_sweep_override()
            else [str(override.value())]
        )
        for option in wanted:
            if option not in options:
                kind = group.split("/")[-1]
                hint = (
                    " (is its Hydra plugin installed?)" if kind in ("launcher", "sweeper") else ""
                )
                raise CuetrackError(
                    f"{override.input_line}: no {kind} '{option}'{hint}; available: "
                    f"{', '.join(options) or 'none'}"
                )


#: Hydra flags that do not run a job (help, config printing, completion): nothing to check.
_NO_JOB_FLAGS = ("help", "hydra_help", "cfg", "info", "shell_completion", "experimental_rerun")


def validate_command_line(
    config_name: str, argv: list[str], task: Callable[..., Any] | None = None
) -> None:
    """Compose the config for every job of the command line; raise CuetrackError on the first bad one.

    The configs are composed with the search path Hydra will use: the shipped ``cuetrack.conf``,
    or ``--config-path``, plus ``--config-dir`` and ``hydra.searchpath=[...]``, with
    ``--config-name``. ``task`` is the task function (Hydra resolves a relative
    ``--config-path`` from its module).
    """
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    args = parse_hydra_args(argv)
    if args is None or any(getattr(args, flag, None) for flag in _NO_JOB_FLAGS):
        return  # Hydra reports a malformed command line, or runs no job
    config_name = args.config_name or config_name
    # Other hydra.* overrides (run dir, job settings) are Hydra's business; the search path is
    # needed to find the user's configs.
    hydra_overrides = [o for o in args.overrides if o.startswith("hydra/")]
    overrides = [
        o
        for o in args.overrides
        if not (o.startswith("hydra.") or o.startswith("hydra/"))
        or o.startswith("hydra.searchpath=")
    ]
    try:
        jobs = _combinations(overrides) if args.multirun else [overrides]
    except (HydraException, OmegaConfBaseException) as exc:
        raise CuetrackError(
            f"command line: {hydra_error_line(exc)}{quoting_hint(overrides)}"
        ) from None
    check_renamed_keys(overrides)
    with command_line_hydra(args, task):
        try:
            _check_hydra_groups(hydra_overrides)
        except (HydraException, OmegaConfBaseException) as exc:
            raise CuetrackError(f"command line: {hydra_error_line(exc)}") from None
        composed = []
        for job in jobs:
            cfg = _compose_job(config_name, job)
            _check_plugins_disable(cfg, disabled_plugins(job))
            composed.append((cfg, job))
        check_given_keys(composed)


def _compose_job(config_name: str, overrides: list[str]) -> Any:
    """``compose`` (Hydra initialised) plus the registry checks; one-line CuetrackError."""
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        cfg = compose(config_name=config_name, overrides=overrides)
        check_config(cfg)
    except (HydraException, OmegaConfBaseException) as exc:
        line = hydra_error_line(exc)
        hint = renamed_hint(line) or live_source_hint(line, overrides) or quoting_hint(overrides)
        raise CuetrackError(f"config: {line}{hint}") from None
    return cfg


def compose_config(config_name: str, overrides: Sequence[str] = ()) -> Any:
    """The config of command ``config_name`` (``track``, ``eval``...) composed from ``overrides``
    with the checks of its command line: renamed keys, types, registry names, unused keys.

    Plugins' schemas must be stored first (:func:`cuetrack.config.store.store_schemas`).

    Parameters
    ----------
    config_name : str
        The command's primary config (``conf/<config_name>.yaml``).
    overrides : sequence of str
        ``key=value`` overrides as on the command line (no ``-m`` sweep, no flags).

    Returns
    -------
    DictConfig

    Raises
    ------
    ConfigError
        One line naming the key or value at fault.
    """
    from cuetrack.errors import ConfigError

    job = [str(o) for o in overrides]
    flags = [o for o in job if o.startswith("-")]
    if flags:
        raise ConfigError(f"{flags[0]}: flags are for the command line; give key=value overrides")
    try:
        check_renamed_keys(job)
        with command_line_hydra(job):
            cfg = _compose_job(config_name, job)
        check_given_keys([(cfg, job)])
    except ConfigError:
        raise
    except CuetrackError as exc:
        raise ConfigError(str(exc)) from None
    return cfg


def live_source_hint(line: str, overrides: Sequence[str]) -> str:
    """A hint for a ``source.*`` key refused because the source is not ``cameras``."""
    if "source=cameras" in overrides or "source." not in line:
        return ""
    keys = [o.partition("=")[0].lstrip("+~") for o in overrides]
    live = [k for k in keys if k.startswith("source.")]
    if not live:
        return ""
    return (
        f"; {live[0]} is an option of live cameras (source=cameras), but the source is a "
        f"sequence (sequence=PATH or the built-in scene): add source=cameras or drop {live[0]}"
    )


@contextlib.contextmanager
def command_line_hydra(
    args: argparse.Namespace | list[str], task: Callable[..., Any] | None = None
) -> Iterator[argparse.Namespace]:
    """Hydra initialised for ``compose`` with the search path the command line gives Hydra.

    Use in place of ``initialize_config_module("cuetrack.conf")`` when checking a command line:
    ``--config-path``, ``--config-dir`` (and, through ``compose``, ``hydra.searchpath``) count.

    Parameters
    ----------
    args : argparse.Namespace or list of str
        The command line, or Hydra's parse of it (:func:`parse_hydra_args`).
    task : callable, optional
        The task function (Hydra resolves a relative ``--config-path`` from its module).

    Yields
    ------
    argparse.Namespace
        Hydra's parse of the command line.

    Raises
    ------
    CuetrackError
        A missing ``--config-dir`` or ``hydra.searchpath`` folder, a malformed command line, a
        search path Hydra refuses.
    """
    from hydra._internal.hydra import Hydra
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException

    if not isinstance(args, argparse.Namespace):
        parsed = parse_hydra_args(list(args))
        if parsed is None:
            raise CuetrackError(f"command line: cannot parse {' '.join(args)}")
        args = parsed
    GlobalHydra.instance().clear()
    try:
        try:
            Hydra.create_main_hydra2(
                task_name="cuetrack", config_search_path=_search_path(args, task)
            )
        except HydraException as exc:
            raise CuetrackError(f"command line: {hydra_error_line(exc)}") from None
        yield args
    finally:
        GlobalHydra.instance().clear()


def quoting_hint(overrides: list[str]) -> str:
    """A hint for a value Hydra's lexer refuses unquoted: a space or a non-ASCII character.

    Hydra reads ``key=value`` itself after the shell: such a value needs quotes that reach
    Hydra, i.e. double quotes inside single ones (``'sequence="/tmp/é x"'``).
    """
    for override in overrides:
        key, sep, value = override.partition("=")
        if not sep or value[:1] in ("'", '"'):
            continue
        if any(ch.isspace() or ord(ch) > 127 for ch in value):
            return (
                f"; a value with spaces or non-ASCII characters must be quoted for Hydra: "
                f"""'{key}="{value}"'"""
            )
    return ""


def check_config(cfg: Any) -> None:
    """Registry-level checks that Hydra cannot do: the named components exist; the seeds are
    ones numpy accepts."""
    from cuetrack.errors import ConfigError
    from cuetrack.plugin_host.host import default_host

    for key in ("seed", "scene_seed"):
        seed = cfg.get(key) if hasattr(cfg, "get") else None
        if isinstance(seed, int) and not isinstance(seed, bool) and seed < 0:
            raise ConfigError(f"{key}={seed}: must be a non-negative integer (0, 1, 2, ...)")

    registry = default_host().registry
    tracker = cfg.get("tracker") if hasattr(cfg, "get") else None
    if tracker is None:
        return
    name = tracker.get("_name")
    if name:
        registry.get("tracker", str(name))
    refine = tracker.get("refine", None)
    for cues in (tracker.get("cues", None), refine.get("cues", None) if refine else None):
        for cue in cues or []:
            registry.get("cue", str(cue))
    for kind in ("motion", "initialiser", "resampler"):
        value = tracker.get(kind, None)
        if isinstance(value, str):
            registry.get(kind, value)


def build_tracker_for(cfg: Any, rig: Any) -> Tracker:
    """The tracker of a composed command config (``cfg.tracker``, ``cfg.seed``) for ``rig``.

    Components come from the process's plugin host (:func:`cuetrack.plugin_host.default_host`).
    """
    from cuetrack.plugin_host.host import default_host

    context = BuildContext(registry=default_host().registry, rig=rig, seed=int(cfg.seed))
    return build_tracker(cfg.tracker, context)
