"""Options a user gave that the composed config would ignore, or that contradict each other.

Hydra checks that a key exists and has the right type; it cannot know that a key is ignored by
the rest of the config: ``sequence=`` and ``scenario=`` together (the sequence wins), parameters
of a cue the tracker does not use, the scene's seed with a sequence folder. Each is a one-line
:class:`~cuetrack.errors.ConfigError` naming the key.

In a sweep (``-m``) a key is refused only if no job uses it: ``-m 'tracker.cues=[skin],[skin,edge]'
tracker.cue_params.edge.x=1`` is fine, since the second job uses it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cuetrack.errors import ConfigError

#: Prefixes of ``sequence`` values that name a simulated scene (the scene settings apply).
SIMULATED_PREFIXES = ("sim:", "family:")

#: ``tracker.<kind>_params.<name>`` and the tracker key that selects ``<name>``.
_PARAM_GROUPS = {"motion_params": "motion", "initialiser_params": "initialiser"}


def override_key(override: str) -> str:
    """The key of a ``key=value`` override (``+``/``++``/``~`` prefixes dropped)."""
    return override.lstrip("+~").partition("=")[0].strip()


def _given(overrides: Sequence[str]) -> dict[str, str]:
    """``key -> override`` of the user's overrides, without Hydra's own (``hydra.*``)."""
    out: dict[str, str] = {}
    for override in overrides:
        key = override_key(override)
        if key and not key.startswith(("hydra.", "hydra/")):
            out.setdefault(key, override)
    return out


def _node(cfg: Any, key: str) -> Any:
    return cfg.get(key) if hasattr(cfg, "get") else None


def _names(value: Any) -> list[str]:
    return [str(v) for v in value] if value is not None and not isinstance(value, str) else []


def unused_keys(cfg: Any, overrides: Sequence[str]) -> dict[str, str]:
    """``key -> one-line reason`` for every given key that ``cfg`` (the composed config) ignores.

    Parameters
    ----------
    cfg : DictConfig
        The composed config of one job (a track, eval or simulate config).
    overrides : sequence of str
        That job's ``key=value`` overrides.
    """
    given = _given(overrides)
    reasons: dict[str, str] = {}
    sequence = _node(cfg, "sequence")
    if sequence is not None and "sequence" in given:
        simulated = str(sequence).startswith(SIMULATED_PREFIXES)
        for key in given:
            if key == "scenario" or key.startswith("scenario."):
                reasons[key] = (
                    f"{given[key]} and {given['sequence']} both given: the sequence replaces "
                    f"the scenario; drop one (sequence=sim:NAME names a scenario)"
                )
        if not simulated and "scene_seed" in given:
            reasons["scene_seed"] = (
                f"{given['scene_seed']}: sequence={sequence} is a folder, not a simulated scene; "
                f"scene_seed applies to scenarios only (seed= seeds the tracker)"
            )
    source = _node(cfg, "source")
    if hasattr(source, "get") and source.get("kind") == "cameras":
        for key in given:
            if key in ("sequence", "scene_seed", "n_frames") or key.split(".")[0] == "scenario":
                reasons[key] = (
                    f"{given[key]}: source=cameras tracks live cameras (source.devices); "
                    f"{key} is for a sequence folder or the built-in scene; drop one"
                )
    if "seed" in given and "scene_seed" in given and "tracker" not in cfg:
        # cuetrack-simulate: seed is the scene seed's deprecated name there
        reasons["seed"] = (
            f"{given['seed']} and {given['scene_seed']} both given: seed is the older name of "
            f"scene_seed in this command; give scene_seed only"
        )
    tracker = _node(cfg, "tracker")
    if tracker is not None and hasattr(tracker, "get"):
        reasons.update(_unused_component_params(tracker, given))
    return reasons


def _unused_component_params(tracker: Any, given: dict[str, str]) -> dict[str, str]:
    """Parameters of components (cues, motion, initialiser) the tracker does not select."""
    reasons: dict[str, str] = {}
    refine = tracker.get("refine", None)
    cues = _names(tracker.get("cues", None))
    refine_cues = _names(refine.get("cues", None)) if hasattr(refine, "get") else []
    for key in given:
        parts = key.split(".")
        if len(parts) < 3 or parts[0] != "tracker":
            continue
        group, name = parts[1], parts[2]
        if group == "cue_params" and "cues" in tracker and name not in cues + refine_cues:
            chosen = ", ".join(cues + refine_cues) or "none"
            reasons[key] = (
                f"{key}: cue '{name}' is not used by the tracker (tracker.cues and "
                f"tracker.refine.cues: {chosen}); add it to tracker.cues or drop the key"
            )
        elif group in _PARAM_GROUPS and _PARAM_GROUPS[group] in tracker:
            selector = _PARAM_GROUPS[group]
            chosen_name = str(tracker.get(selector))
            if name != chosen_name:
                reasons[key] = (
                    f"{key}: {selector} '{name}' is not used by the tracker "
                    f"(tracker.{selector}={chosen_name}); set tracker.{selector}={name} or drop the key"
                )
    return reasons


def check_given_keys(jobs: Sequence[tuple[Any, Sequence[str]]]) -> None:
    """Raise :class:`ConfigError` for a given key that no job of the command line uses.

    Parameters
    ----------
    jobs : sequence of (DictConfig, sequence of str)
        Each job's composed config and its overrides (one pair without ``-m``).
    """
    if not jobs:
        return
    per_job = [unused_keys(cfg, overrides) for cfg, overrides in jobs]
    given_in = [set(_given(overrides)) for _, overrides in jobs]
    for unused in per_job:
        for key, reason in unused.items():
            # refused only where every job that is given the key ignores it
            if all(key in u for u, g in zip(per_job, given_in) if key in g):
                raise ConfigError(reason)
