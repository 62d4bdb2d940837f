"""Plugin discovery (pluggy + the ``cuetrack`` entry-point group) and the component registry."""

from cuetrack.plugin_host.hookspecs import hookimpl, hookspec
from cuetrack.plugin_host.host import PluginHost, default_host
from cuetrack.plugin_host.registry import ComponentSpec, NoParams, Registry

__all__ = [
    "ComponentSpec",
    "NoParams",
    "PluginHost",
    "Registry",
    "default_host",
    "hookimpl",
    "hookspec",
]
