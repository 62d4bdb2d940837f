"""What every Hydra-based cuetrack command shares.

* Plugins are discovered (without those of ``plugins.disable=[...]`` and
  ``CUETRACK_DISABLE_PLUGINS``) and their schemas stored in Hydra's ConfigStore *before* Hydra
  composes, with every command's own schema (:mod:`cuetrack.cli.schemas`).
* The command line is composed once up front (:func:`cuetrack.config.compose.validate_command_line`:
  every job of a ``-m`` sweep), so a typo fails in a second with one line, before any job runs.
* A :class:`~cuetrack.errors.CuetrackError` (a user's mistake) becomes ``cuetrack: <message>`` on
  stderr and exit status 2; an interrupt exits 130 after the job has said where its output is;
  a closed stdout pipe (``--help | head -1``) ends the command quietly (:func:`cli_entry`).
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

from cuetrack.config.compose import (
    CONFIG_MODULE,
    check_config,
    command_line_hydra,
    disabled_plugins,
    parse_hydra_args,
    user_overrides,
    validate_command_line,
)
from cuetrack.config.launchers import check_launcher
from cuetrack.errors import CuetrackError

__all__ = [
    "CONFIG_MODULE",
    "check_config",
    "cli_entry",
    "command_line_hydra",
    "disabled_plugins",
    "fail",
    "parse_hydra_args",
    "prepare_plugins",
    "run_hydra_command",
    "user_overrides",
    "validate_command_line",
]

P = ParamSpec("P")
R = TypeVar("R")


def fail(message: str, code: int = 2) -> None:
    """Print a one-line error and exit."""
    print(f"cuetrack: {' '.join(str(message).split())}", file=sys.stderr)
    sys.exit(code)


def _exit_on_broken_pipe() -> None:
    """Exit quietly once the reader of stdout has gone (``cuetrack-track --help | head -1``).

    The Python docs' recipe (library/signal, "Note on SIGPIPE"): point stdout at devnull so the
    flush at interpreter exit does not fail again, and exit with status 1.
    """
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    sys.exit(1)


def cli_entry(main: Callable[P, R]) -> Callable[P, R]:
    """Decorate a command's ``main``: a closed stdout pipe ends it quietly (no traceback)."""

    @functools.wraps(main)
    def entry(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            result = main(*args, **kwargs)
            sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        except BrokenPipeError:
            _exit_on_broken_pipe()
        return result

    return entry


def prepare_plugins(disable: list[str] | tuple[str, ...] = ()) -> Any:
    """Discover plugins, store their schemas and every command's; returns the plugin host.

    ``disable``: plugin names not to load, besides those of ``CUETRACK_DISABLE_PLUGINS``.
    """
    from cuetrack.cli.schemas import store_command_schemas
    from cuetrack.config.store import store_schemas
    from cuetrack.plugin_host.host import default_host

    host = default_host(disable)
    store_schemas(host.registry)
    store_command_schemas()
    return host


def run_hydra_command(
    config_name: str, task: Callable[[Any], Any], argv: list[str] | None = None
) -> None:
    """Run ``task(cfg)`` as a Hydra app named after ``config_name``, with cuetrack's error rules."""
    import hydra

    from cuetrack.cli.help import handle_info_flags

    argv = sys.argv[1:] if argv is None else argv
    doc = sys.modules[task.__module__].__doc__ or ""
    if handle_info_flags(argv, f"cuetrack-{config_name}", doc, config_name):
        return
    try:
        check_launcher(argv)  # a Slurm launcher without Slurm: one line, not submitit's traceback
        disable = disabled_plugins(argv)
        if disable:
            from cuetrack.plugin_host.host import DISABLE_ENV, disabled_from_environment

            # Jobs in other processes (a launcher's workers) load the same plugins.
            names = dict.fromkeys([*disabled_from_environment(), *disable])
            os.environ[DISABLE_ENV] = ",".join(names)
        prepare_plugins(disable)
        validate_command_line(config_name, argv, task)
    except CuetrackError as exc:
        fail(str(exc))

    @functools.wraps(task)
    def guarded(cfg: Any) -> Any:
        try:
            return task(cfg)
        except CuetrackError as exc:
            fail(str(exc))
        except KeyboardInterrupt:
            print("cuetrack: interrupted", file=sys.stderr)
            sys.exit(130)
        except BrokenPipeError:  # Hydra would report it as a failed job, with a traceback
            _exit_on_broken_pipe()

    main = hydra.main(
        version_base="1.3", config_path=f"pkg://{CONFIG_MODULE}", config_name=config_name
    )(guarded)
    sys.argv = [sys.argv[0], *argv]
    main()
