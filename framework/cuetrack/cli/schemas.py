"""Every command's primary schema in Hydra's ConfigStore, each with the ``plugins`` node.

Each command's schema lives with its code (``cuetrack.calib.config``, ``cuetrack.sim.schema``,
``cuetrack.evaluation.config``, ``cuetrack.config.schemas``); the command line, the one layer
that knows them all, stores them together. Plugins load before any config is composed, so the
``plugins`` node (:class:`~cuetrack.config.schemas.PluginsConfig`) is the command runner's and is
added here to every command's schema that lacks it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field, make_dataclass

from hydra.core.config_store import ConfigStore

from cuetrack.config.schemas import PluginsConfig, store_track_schemas


def with_plugins(schema: type) -> type:
    """``schema`` with a ``plugins: PluginsConfig`` field (``schema`` itself if it has one)."""
    if any(f.name == "plugins" for f in dataclasses.fields(schema)):
        return schema
    return make_dataclass(
        schema.__name__,
        [("plugins", PluginsConfig, field(default_factory=PluginsConfig))],
        bases=(schema,),
    )


def store_command_schemas() -> None:
    """Store ``schema/<command>`` of track, eval, simulate and calibrate (idempotent)."""
    from cuetrack.calib.config import CalibrateConfig
    from cuetrack.evaluation.config import EvalConfig, store_eval_schema
    from cuetrack.sim.schema import SimulateCommandConfig
    from cuetrack.sim.schema import store_schemas as store_simulate_schemas

    cs = ConfigStore.instance()
    store_track_schemas()
    store_simulate_schemas()
    store_eval_schema(cs)
    for name, schema in (
        ("eval", EvalConfig),
        ("simulate", SimulateCommandConfig),
        ("calibrate", CalibrateConfig),
    ):
        cs.store(group="schema", name=name, node=with_plugins(schema))
