"""The plugin host: loads ``cuetrack`` entry points into a pluggy manager and a registry.

Nothing loads at import time; a command creates one host and asks it for the registry.

A plugin that fails to import, or whose register hook raises, is left out with a one-line
warning naming it (``plugin 'x' (pkg.mod) failed to import, left out: ...``); every other plugin
and command still runs, and ``cuetrack-plugins`` lists it as failed. Plugins are disabled by
entry-point name with the environment variable ``CUETRACK_DISABLE_PLUGINS=name1,name2`` or, on
every Hydra command, ``plugins.disable=[name1,name2]``; the core plugin cannot be disabled.
"""

from __future__ import annotations

import importlib.metadata as md
import inspect
import logging
import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import pluggy

from cuetrack.errors import ConfigError
from cuetrack.plugin_host import hookspecs
from cuetrack.plugin_host.registry import ComponentSpec, NoParams, Registry, check_registration

log = logging.getLogger("cuetrack.plugins")

CORE_PLUGIN = "core"
"""Entry-point name of cuetrack's own components (the particle filter, resamplers, metrics)."""
DISABLE_ENV = "CUETRACK_DISABLE_PLUGINS"
"""Environment variable: comma-separated entry-point names of plugins not to load."""


@dataclass(frozen=True)
class PluginInfo:
    """A loaded plugin: its entry-point name, distribution, module file and entry-point value."""

    name: str
    distribution: str
    module: str
    value: str = ""


@dataclass(frozen=True)
class FailedPlugin:
    """A plugin left out: it failed to import, to register with pluggy, or its register hook raised.

    Attributes
    ----------
    name : str
        Entry-point name.
    value : str
        What the entry point names (``package.module``), or the module file.
    stage : str
        ``import``, ``hooks`` (pluggy refused its hook implementations) or ``register``.
    error : str
        ``ExceptionType: message`` on one line.
    """

    name: str
    value: str
    stage: str
    error: str

    def line(self) -> str:
        """One line naming the plugin and what went wrong."""
        what = {"import": "failed to import", "hooks": "has unusable hooks"}.get(
            self.stage, "failed to register its components"
        )
        return f"plugin '{self.name}' ({self.value}) {what}, left out: {self.error}"


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def disabled_from_environment(environ: Any = None) -> list[str]:
    """Plugin names in ``CUETRACK_DISABLE_PLUGINS`` (comma-separated; blanks ignored)."""
    value = (os.environ if environ is None else environ).get(DISABLE_ENV, "")
    return [name.strip() for name in value.split(",") if name.strip()]


def check_disable(names: Iterable[str], where: str = DISABLE_ENV) -> list[str]:
    """``names`` as a list; ConfigError if the core plugin is among them."""
    names = [str(n) for n in names]
    if CORE_PLUGIN in names:
        raise ConfigError(
            f"{where}: the core plugin '{CORE_PLUGIN}' cannot be disabled (it provides the "
            "particle filter, the resamplers and the metrics)"
        )
    return names


class PluginHost:
    """Discovers plugins and collects their components.

    Parameters
    ----------
    block : iterable of str
        Entry-point names not to load (disabled plugins).
    allow : iterable of str, optional
        If given, load only these entry-point names.
    extra : iterable of (name, plugin)
        Plugins given directly (modules or objects with hookimpls), for embedding and tests.
    load_entry_points : bool
        Discover installed plugins (default); False gives a host with only ``extra``.

    Attributes
    ----------
    plugins : list of PluginInfo
        The plugins whose components are in :attr:`registry`.
    failed : list of FailedPlugin
        Plugins left out because they failed (each also logged as one warning line).
    disabled : list of str
        Entry-point names that were installed but not loaded because of ``block``.
    """

    def __init__(
        self,
        block: Iterable[str] = (),
        allow: Iterable[str] | None = None,
        extra: Iterable[tuple[str, Any]] = (),
        load_entry_points: bool = True,
    ) -> None:
        self.manager = pluggy.PluginManager(hookspecs.PROJECT)
        self.manager.add_hookspecs(hookspecs)
        self.plugins: list[PluginInfo] = []
        self.failed: list[FailedPlugin] = []
        self.disabled: list[str] = []
        self._block = set(block)
        self._allow = set(allow) if allow is not None else None
        if load_entry_points:
            self._load_entry_points()
        for name, plugin in extra:
            self._register(name, plugin, distribution="", value=name)
        self.manager.check_pending()  # a misspelled hookimpl is an error, not silence
        self.registry = self._collect()

    def _fail(self, name: str, value: str, stage: str, exc: BaseException) -> None:
        failure = FailedPlugin(name, value, stage, _one_line(exc))
        self.failed.append(failure)
        log.warning("cuetrack: warning: %s", failure.line())

    def _load_entry_points(self) -> None:
        # entry_points(group=...) de-duplicates stale egg-info copies; distributions() does not.
        for ep in sorted(md.entry_points(group=hookspecs.PROJECT), key=lambda e: e.name):
            if self._allow is not None and ep.name not in self._allow:
                continue
            if ep.name in self._block:
                self.disabled.append(ep.name)
                continue
            try:
                plugin = ep.load()
            except Exception as exc:  # a broken third-party plugin is named and left out
                self._fail(ep.name, ep.value, "import", exc)
                continue
            dist = ep.dist.name if ep.dist is not None else ""
            self._register(ep.name, plugin, distribution=dist, value=ep.value)

    def _register(self, name: str, plugin: Any, distribution: str, value: str) -> None:
        if inspect.isclass(plugin):
            raise ConfigError(f"plugin '{name}' must be a module or an instance, not a class")
        try:
            self.manager.register(plugin, name=name)
        except pluggy.PluginValidationError as exc:
            self._fail(name, value, "hooks", exc)
            return
        module = getattr(plugin, "__file__", None) or type(plugin).__module__
        self.plugins.append(PluginInfo(name, distribution, str(module), value))

    def _collect(self) -> Registry:
        registry = Registry()
        infos = {info.name: info for info in self.plugins}
        broken: set[str] = set()
        # Each hookimpl is called on its own so every registration knows its provider, and a
        # hook that raises takes out its own plugin only (with what it registered so far).
        registered: dict[str, list[ComponentSpec]] = {}
        for kind, hook_name in hookspecs.KINDS.items():
            hook = getattr(self.manager.hook, hook_name)
            for impl in sorted(hook.get_hookimpls(), key=lambda i: i.plugin_name):
                info = infos[impl.plugin_name]
                if info.name in broken:
                    continue
                specs: list[ComponentSpec] = []

                def register(
                    name: str,
                    factory: Any,
                    schema: type | None = None,
                    summary: str = "",
                    _kind: str = kind,
                    _info: PluginInfo = info,
                    _specs: list[ComponentSpec] = specs,
                ) -> None:
                    check_registration(_kind, name, factory, schema, _info.name)
                    _specs.append(
                        ComponentSpec(
                            kind=_kind,
                            name=name,
                            target=factory,
                            schema=schema or NoParams,
                            summary=summary,
                            provider=_info.name,
                            distribution=_info.distribution,
                            module=_info.module,
                        )
                    )

                try:
                    impl.function(register=register)
                except Exception as exc:
                    broken.add(info.name)
                    self._fail(info.name, info.value or info.module, "register", exc)
                    continue
                registered.setdefault(info.name, []).extend(specs)
        self.plugins = [info for info in self.plugins if info.name not in broken]
        for plugin_name in sorted(registered):
            if plugin_name in broken:
                continue
            for spec in registered[plugin_name]:
                registry.add(spec)  # a name two plugins claim is an error naming both
        return registry


_DEFAULT: PluginHost | None = None


def default_host(disable: Iterable[str] = ()) -> PluginHost:
    """The process's host of installed plugins, created on first use.

    Parameters
    ----------
    disable : iterable of str
        Plugins not to load, besides those of ``CUETRACK_DISABLE_PLUGINS``; giving a different
        set than the existing host's creates a new host.

    Raises
    ------
    ConfigError
        The core plugin is to be disabled.
    """
    global _DEFAULT
    wanted = set(check_disable(disabled_from_environment())) | set(
        check_disable(disable, "plugins.disable")
    )
    if _DEFAULT is None or (disable and wanted != _DEFAULT._block):
        _DEFAULT = PluginHost(block=wanted)
    return _DEFAULT
