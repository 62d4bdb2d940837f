"""Building components from config: registry name + validated parameters -> object."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from cuetrack.errors import ConfigError
from cuetrack.plugin_host.registry import Registry
from cuetrack.randomness import rng_for

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from cuetrack.geometry.rig import Rig


def to_params(schema: type, node: Any, where: str) -> Any:
    """Validate ``node`` (a DictConfig, a dict, a schema instance or None) against ``schema``.

    Returns a ``schema`` instance. Unknown keys and wrong types are a :class:`ConfigError`
    naming ``where`` (the config path).
    """
    if isinstance(node, schema):
        return node
    try:
        base = OmegaConf.structured(schema)
        if node is not None:
            if isinstance(node, DictConfig):
                node = OmegaConf.to_container(node, resolve=True)
            base = OmegaConf.merge(base, {k: v for k, v in dict(node).items() if k != "_name"})
        obj = OmegaConf.to_object(base)
    except OmegaConfBaseException as exc:
        msg = str(exc).splitlines()[0]
        raise ConfigError(f"config '{where}': {msg}") from None
    return obj


@dataclass
class BuildContext:
    """What factories receive besides their parameters.

    Attributes
    ----------
    registry : Registry
        Every registered component (for composite components that build others).
    rig : Rig or None
        The camera rig of the source being tracked.
    seed : int
        The run seed; use :meth:`rng` for a component's own stream.
    path : str
        Config path of the component being built (``"tracker.motion"``), names its random stream.
    """

    registry: Registry
    rig: Rig | None = None
    seed: int = 0
    path: str = ""
    extras: dict[str, Any] = field(default_factory=dict)

    def rng(self, suffix: str = "") -> np.random.Generator:
        """This component's own random stream (independent of other components)."""
        return rng_for(self.seed, f"{self.path}{'.' + suffix if suffix else ''}")

    def child(self, path: str) -> BuildContext:
        return dataclasses.replace(self, path=path)

    def build(self, kind: str, name: str, params: Any = None, path: str | None = None) -> Any:
        """Build registered component ``kind/name`` from ``params`` (validated against its schema)."""
        spec = self.registry.get(kind, name)
        where = path or f"{self.path}.{name}".strip(".")
        return spec.factory(to_params(spec.schema, params, where), self.child(where))


def build_tracker(node: Any, context: BuildContext) -> Any:
    """Build the tracker described by the ``tracker`` config node (it carries ``_name``)."""
    tracker: Any = node  # a tracker schema instance (first field _name) or a config node
    name = tracker._name if dataclasses.is_dataclass(node) else tracker["_name"]
    return context.build("tracker", str(name), node, path="tracker")
