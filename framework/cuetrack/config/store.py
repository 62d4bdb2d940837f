"""Registered schemas -> Hydra's ConfigStore, so every component is configurable by name.

For each tracker ``T`` the store holds ``schema/tracker/T`` (YAML presets in ``conf/tracker``
extend it) and, when cuetrack ships no YAML for it, ``tracker/T`` itself, so a third-party
tracker is selectable with ``tracker=T`` without any YAML. Tracker schema fields named
``<kind>_params`` become a node with one entry per registered component of that kind, each
typed by its schema: ``tracker.cue_params.skin.disk=true`` is checked at compose time.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
from dataclasses import field, make_dataclass
from typing import Any

from hydra.core.config_store import ConfigStore

from cuetrack.plugin_host.registry import Registry

PARAM_FIELDS = {"cue_params": "cue", "motion_params": "motion", "initialiser_params": "initialiser"}


def _shipped_yaml(group: str, name: str) -> bool:
    conf = importlib.resources.files("cuetrack.conf")
    return conf.joinpath(group, f"{name}.yaml").is_file()


def params_dataclass(registry: Registry, kind: str) -> type:
    """A dataclass with one field per registered component of ``kind``, each its schema."""
    fields = [
        (spec.name, spec.schema, field(default_factory=spec.schema))
        for spec in registry.specs(kind)
    ]
    return make_dataclass(f"{kind.capitalize()}Params", fields)


def expanded_schema(registry: Registry, schema: type) -> type:
    """``schema`` with its ``<kind>_params`` fields typed by every registered component."""
    names = {f.name for f in dataclasses.fields(schema)}
    replaced: list[tuple[str, Any, Any]] = []
    for fname, kind in PARAM_FIELDS.items():
        if fname in names:
            typ = params_dataclass(registry, kind)
            replaced.append((fname, typ, field(default_factory=typ)))
    if not replaced:
        return schema
    return make_dataclass(schema.__name__, replaced, bases=(schema,))


def store_schemas(registry: Registry) -> None:
    """Store the track command's schemas and every registered tracker schema. Idempotent.

    The other commands' schemas: :func:`cuetrack.cli.schemas.store_command_schemas`.
    """
    from cuetrack.config.schemas import store_track_schemas

    store_track_schemas()
    cs = ConfigStore.instance()
    for spec in registry.specs("tracker"):
        schema = expanded_schema(registry, spec.schema)
        node = schema()
        if hasattr(node, "_name"):
            object.__setattr__(node, "_name", spec.name)
        cs.store(group="schema/tracker", name=spec.name, node=node)
        if not _shipped_yaml("tracker", spec.name):
            cs.store(group="tracker", name=spec.name, node=node)
