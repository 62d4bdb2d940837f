"""``cuetrack-simulate``: render a synthetic stereo scenario into a sequence folder.

    cuetrack-simulate scenario=walk out=/data/walk
    cuetrack-simulate scenario=occlusion seed=3 n_frames=60 width=320 height=240 out=small
    cuetrack-simulate scenario=lighting camera.baseline=0.3 noise.std=4 out=bright overwrite=true

Scenarios are ``conf/scenario/<name>.yaml`` (``cuetrack.sim.list_scenarios()``); add one there or
in a ``--config-dir`` folder of your own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cuetrack.cli.common import cli_entry
from cuetrack.sim.schema import store_schemas

# Hydra composes when the decorated main runs: the schema must be in the ConfigStore before.
store_schemas()


def simulate(cfg: Any) -> None:
    """Render ``cfg`` (the composed ``simulate`` config) and print where it went."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.utils import to_absolute_path

    from cuetrack.io.atomic import output_lock
    from cuetrack.sim.config import n_frames_of, to_simulate_config
    from cuetrack.sim.sequence import render_sequence

    config = to_simulate_config(cfg)
    if config.out is None:
        out = Path(HydraConfig.get().runtime.output_dir) / "sequence"
    else:
        out = Path(to_absolute_path(str(config.out)))
    with output_lock(out):  # a second run on the same out= refuses at once
        render_sequence(config, out, overwrite=config.overwrite)
    print(
        f"{config.scenario.name}: {n_frames_of(config)} frames, {config.width}x{config.height} "
        f"@ {config.fps:g} fps, seed {config.seed} -> {out}"
    )


@cli_entry
def main(argv: list[str] | None = None) -> None:
    """Entry point of ``cuetrack-simulate``."""
    from cuetrack.cli.common import run_hydra_command

    # Composes every job up front: an unknown scenario or key is one line and exit 2.
    run_hydra_command("simulate", simulate, argv)


if __name__ == "__main__":  # pragma: no cover
    main()
