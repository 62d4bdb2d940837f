"""Which sequence an eval job runs on: a folder, or a simulator scenario rendered on demand.

``sequence=PATH`` is a folder; ``sequence=sim:NAME`` (or ``sequence`` unset and
``scenario=NAME``) is a simulator scenario, rendered once into the simulator's cache by
:func:`cuetrack.sim.ensure_sequence` and reused by every later job with the same settings.
``sequence=family:NAME`` is scene ``scene_seed`` of the scene family ``NAME``
(:mod:`cuetrack.sim.families`), rendered into the same cache; its label is ``NAME@SEED``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from cuetrack.errors import ConfigError
from cuetrack.evaluation.config import SIM_PREFIX

#: Prefix of a ``sequence`` value that names a scene family (its seed is ``scene_seed``).
FAMILY_PREFIX = "family:"
#: ``scene.*`` settings a family scene takes (the seed draws the rest): image size only.
FAMILY_SCENE_KEYS = ("width", "height")


def absolute_path(value: str | os.PathLike[str]) -> Path:
    """A user-given path, relative to the directory the command was started in."""
    from hydra.utils import to_absolute_path

    return Path(to_absolute_path(str(value)))


@dataclass(frozen=True)
class SequenceSpec:
    """A job's sequence, before it is opened.

    Attributes
    ----------
    label : str
        Name in reports: the scenario's name, or the folder's name.
    folder : Path or None
        The sequence folder (None for a scenario not rendered yet).
    scenario : str, dict or None
        Simulator scenario (a name, a YAML path, or the scenario config itself); None for a
        folder; ``family:NAME`` for a family scene.
    scene_seed : int
    n_frames : int or None
    overrides : dict
        Simulator settings (``width``, ``camera``, ...).
    optional : bool
        A folder that may be absent (skip the job with a warning).
    family : str or None
        The scene family of a family scene (its seed is ``scene_seed``).
    """

    label: str
    folder: Path | None = None
    scenario: str | dict[str, Any] | None = None
    scene_seed: int = 0
    n_frames: int | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    optional: bool = False
    family: str | None = None

    @property
    def is_simulated(self) -> bool:
        return self.scenario is not None

    @property
    def split(self) -> str | None:
        """``dev`` or ``heldout`` for a family scene (None otherwise)."""
        if self.family is None:
            return None
        from cuetrack.sim.families import split_of

        return split_of(self.scene_seed)

    @property
    def missing(self) -> bool:
        """A folder that does not exist."""
        return self.folder is not None and not self.folder.exists()


def scene_overrides(scene: Any) -> dict[str, Any]:
    """The ``scene`` node as simulator overrides: unset (None) and empty entries dropped."""
    if scene is None:
        return {}
    data = (
        OmegaConf.to_container(scene, resolve=True)
        if isinstance(scene, DictConfig)
        else dict(scene)
    )
    return {k: v for k, v in data.items() if v is not None and v != {}}  # type: ignore[misc, union-attr]


def family_spec(cfg: Any, value: str) -> SequenceSpec:
    """The spec of ``sequence=family:NAME`` with ``scene_seed`` (checked: family, split, size).

    Raises
    ------
    ConfigError
        An unknown family, a scene seed in no split, or a ``scene.*`` setting the seed draws.
    """
    from cuetrack.sim.families import list_families, split_of
    from cuetrack.sim.schema import CameraConfig, NoiseConfig

    name = value[len(FAMILY_PREFIX) :]
    if name not in list_families():
        raise ConfigError(
            f"sequence='{value}': unknown scene family '{name}'; known: "
            f"{', '.join(list_families())}"
        )
    seed = int(cfg.scene_seed)
    try:
        split_of(seed)
    except ValueError as exc:
        raise ConfigError(f"scene_seed={seed}: {exc}") from None
    scene = scene_overrides(cfg.get("scene"))
    defaults = {
        "camera": OmegaConf.to_container(OmegaConf.structured(CameraConfig)),
        "noise": OmegaConf.to_container(OmegaConf.structured(NoiseConfig)),
    }
    drawn = sorted(
        k for k, v in scene.items() if k not in FAMILY_SCENE_KEYS and v != defaults.get(k)
    )
    if drawn:
        raise ConfigError(
            f"sequence='{value}': scene.{', scene.'.join(drawn)} cannot be set for a family "
            f"scene (the scene seed draws them; only scene.width and scene.height apply)"
        )
    return SequenceSpec(
        label=f"{name}@{seed}",
        scenario=value,
        scene_seed=seed,
        n_frames=None if cfg.n_frames is None else int(cfg.n_frames),
        overrides={k: scene[k] for k in FAMILY_SCENE_KEYS if k in scene},
        family=name,
    )


def sequence_spec(cfg: Any) -> SequenceSpec:
    """The :class:`SequenceSpec` of an eval config (``sequence``, ``scenario``, ``scene``...)."""
    value = cfg.sequence
    if value is not None and str(value).startswith(FAMILY_PREFIX):
        return family_spec(cfg, str(value))
    if value is None or str(value).startswith(SIM_PREFIX):
        scenario: str | dict[str, Any]
        if value is None:
            node = cfg.get("scenario")
            if node is None:
                raise ConfigError(
                    "no sequence: set sequence=PATH, sequence=sim:NAME or scenario=NAME"
                )
            scenario = (
                dict(OmegaConf.to_container(node, resolve=True))  # type: ignore[arg-type]
                if isinstance(node, DictConfig)
                else node
            )
            label = (
                str(scenario.get("name", "scenario"))
                if isinstance(scenario, dict)
                else str(scenario)
            )
        else:
            scenario = str(value)[len(SIM_PREFIX) :]
            if not scenario:
                raise ConfigError(f"sequence='{value}': name a scenario after '{SIM_PREFIX}'")
            label = Path(scenario).stem if scenario.endswith((".yaml", ".yml")) else scenario
        return SequenceSpec(
            label=label,
            scenario=scenario,
            scene_seed=int(cfg.scene_seed),
            n_frames=None if cfg.n_frames is None else int(cfg.n_frames),
            overrides=scene_overrides(cfg.get("scene")),
        )
    folder = absolute_path(str(value))
    optional = {absolute_path(str(p)) for p in (cfg.get("optional_sequences") or [])}
    return SequenceSpec(label=folder.name, folder=folder, optional=folder in optional)


def simulator_config(spec: SequenceSpec) -> Any:
    """Validate a simulated scene's settings without rendering (ConfigError if bad)."""
    from cuetrack.sim.config import compose_config

    if spec.family is not None:
        from cuetrack.sim.families import family_config

        return family_config(spec.family, spec.scene_seed, n_frames=spec.n_frames, **spec.overrides)
    scenario: Any = spec.scenario  # None only for a folder spec, which is never simulated
    return compose_config(scenario, seed=spec.scene_seed, n_frames=spec.n_frames, **spec.overrides)


def sequence_folder(spec: SequenceSpec) -> Path:
    """The folder of ``spec``, rendering a simulated scene first if it is not cached yet."""
    if not spec.is_simulated:
        assert spec.folder is not None
        return spec.folder
    from cuetrack.sim import ensure_sequence

    if spec.family is not None:
        from cuetrack.sim.sequence import ensure_config_sequence

        return ensure_config_sequence(simulator_config(spec))
    scenario: Any = spec.scenario  # None only for a folder spec, which is never simulated
    return Path(
        ensure_sequence(scenario, seed=spec.scene_seed, n_frames=spec.n_frames, **spec.overrides)
    )


def open_sequence(spec: SequenceSpec) -> Any:
    """The :class:`~cuetrack.io.sequence.SequenceFolder` of ``spec`` (rendered if needed)."""
    from cuetrack.io.sequence import SequenceFolder

    return SequenceFolder(sequence_folder(spec))
