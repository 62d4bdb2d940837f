"""``cuetrack-simulate``: render a synthetic stereo scenario into a sequence folder.

Writes the images of both cameras, calibration.yml, timestamps.csv and the exact ground truth
(groundtruth.csv, visibility.csv); ``scene_seed`` draws the scene's noise, jitter and textures.

Examples::

    cuetrack-simulate scenario=walk out=/data/walk
    cuetrack-simulate scenario=occlusion scene_seed=3 n_frames=60 width=320 height=240 out=small
    cuetrack-simulate scenario=lighting camera.baseline=0.3 noise.std=4 out=bright overwrite=true
    cuetrack-simulate family=walk scene_seed=10007 out=/data/walk_10007    # a scene family's scene

Scenarios are ``conf/scenario/<name>.yaml`` (``cuetrack.sim.list_scenarios()``); add one there or
in a ``--config-dir`` folder of your own. ``family=NAME`` renders scene ``seed`` of a scene
family instead (``cuetrack.sim.families``): the scene seed draws every setting, so only ``n_frames``,
``width``/``height`` (same field of view), ``out``, ``overwrite`` and ``progress`` may be given.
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

    given = _command_line_keys()
    cfg = with_scene_seed(cfg, given)
    if cfg.get("family") is not None:
        config = family_scene(cfg, given)
    else:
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


#: Keys a family scene takes from the command line (the seed draws everything else).
FAMILY_KEYS = (
    "family",
    "scene_seed",
    "seed",
    "n_frames",
    "width",
    "height",
    "out",
    "overwrite",
    "progress",
)

#: The deprecation line of ``seed=`` (the scene seed's older name in this command).
SEED_DEPRECATED = (
    "cuetrack: warning: seed= is deprecated in cuetrack-simulate; the scene's seed is "
    "scene_seed= in every command (seed= is the tracker's in cuetrack-track and cuetrack-eval)"
)


def with_scene_seed(cfg: Any, given: list[str]) -> Any:
    """``cfg`` with ``seed`` set to the scene seed (``scene_seed``, or the deprecated ``seed``)
    and without ``scene_seed`` and ``plugins`` (the simulator's own config has neither)."""
    import sys

    from cuetrack.sim.config import scene_node_of

    if "seed" in given:
        print(SEED_DEPRECATED, file=sys.stderr)
    return scene_node_of(cfg)


def _command_line_keys() -> list[str]:
    from hydra.core.hydra_config import HydraConfig

    keys = []
    for override in HydraConfig.get().overrides.task:
        key = override.split("=", 1)[0].lstrip("+~")
        keys.append(key)
    return keys


def family_scene(cfg: Any, given: list[str]) -> Any:
    """The family scene of ``cfg.family`` and ``cfg.seed`` with the few keys a user may set.

    Raises
    ------
    ConfigError
        An unknown family, a seed in no split, or a key the family draws itself.
    """
    from cuetrack.errors import ConfigError
    from cuetrack.sim.families import family_config

    extra = sorted({k for k in given if k.split(".")[0] not in FAMILY_KEYS})
    if extra:
        raise ConfigError(
            f"family={cfg.family}: {', '.join(extra)} cannot be set, the scene seed draws every "
            f"setting of a family scene (allowed: {', '.join(FAMILY_KEYS)})"
        )
    config = family_config(
        str(cfg.family),
        int(cfg.seed),  # the scene seed (with_scene_seed)
        n_frames=None if cfg.n_frames is None else int(cfg.n_frames),
        width=int(cfg.width) if "width" in given else None,
        height=int(cfg.height) if "height" in given else None,
    )
    config.out = None if cfg.out is None else str(cfg.out)
    config.overwrite = bool(cfg.overwrite)
    config.progress = bool(cfg.progress)
    from cuetrack.sim.config import validate

    validate(config)
    return config


@cli_entry
def main(argv: list[str] | None = None) -> None:
    """Entry point of ``cuetrack-simulate``."""
    from cuetrack.cli.common import run_hydra_command

    # Composes every job up front: an unknown scenario or key is one line and exit 2.
    run_hydra_command("simulate", simulate, argv)


if __name__ == "__main__":  # pragma: no cover
    main()
