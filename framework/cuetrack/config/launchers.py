"""Hydra launchers that cannot run on this machine: one line before any job, not a traceback.

A launcher that is not installed at all is caught with every ``hydra/<group>=<option>`` override
(:func:`cuetrack.config.compose.validate_command_line`: "is its Hydra plugin installed?"). One
that is installed but needs what the machine lacks fails only once Hydra launches the jobs, deep
inside the plugin: ``hydra/launcher=submitit_slurm`` without Slurm is submitit's traceback about
a missing ``sbatch``. :func:`check_launcher` looks for those commands first; every Hydra-based
command calls it (:func:`cuetrack.cli.common.run_hydra_command`), ``cuetrack-eval`` before it
checks and renders its sweep.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence

from cuetrack.errors import ConfigError

#: Launchers that submit to Slurm, and the Slurm commands they run.
SLURM_LAUNCHERS = {"submitit_slurm": ("sbatch", "srun")}


def check_launcher(argv: Sequence[str]) -> None:
    """ConfigError naming the launcher and the missing commands, for a Slurm launcher on a
    machine without Slurm (``hydra/launcher=submitit_slurm`` on the command line)."""
    for arg in argv:
        key, _, value = arg.lstrip("+").partition("=")
        if key == "hydra/launcher" and value in SLURM_LAUNCHERS:
            missing = [c for c in SLURM_LAUNCHERS[value] if shutil.which(c) is None]
            if missing:
                raise ConfigError(
                    f"hydra/launcher={value}: Slurm's {' and '.join(missing)} not found on PATH "
                    f"(run it on a Slurm login node; hydra/launcher=submitit_local runs the same "
                    f"jobs on this machine)"
                )
