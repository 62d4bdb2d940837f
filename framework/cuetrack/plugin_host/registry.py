"""The registry of components that plugins provide.

A component is registered with a factory ``factory(params, context) -> component``, given either
as the callable itself or as a lazy reference ``"package.module:factory"``: the module is
imported only when the component is built, so plugin discovery stays cheap (OpenCV, numba and a
cue's own code load only when a tracker uses the cue)::

    register("edge", "my_package.cue:EdgeCue", schema=EdgeParams, summary="...")

A class is a factory too when its constructor takes ``(params, context=None)``.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, Protocol, TypeAlias, TypeVar

from cuetrack.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from cuetrack.config.build import BuildContext
    from cuetrack.interfaces import (
        CalibrationLoader,
        Cue,
        Initialiser,
        Metric,
        MotionModel,
        Resampler,
        Tracker,
    )


@dataclass
class NoParams:
    """Schema of a component without parameters."""


C = TypeVar("C", contravariant=True)

# ``factory(params, context) -> component`` per kind; params is an instance of the schema.
CueFactory: TypeAlias = "Callable[[Any, BuildContext], Cue]"
MotionFactory: TypeAlias = "Callable[[Any, BuildContext], MotionModel]"
InitialiserFactory: TypeAlias = "Callable[[Any, BuildContext], Initialiser]"
ResamplerFactory: TypeAlias = "Callable[[Any, BuildContext], Resampler]"
TrackerFactory: TypeAlias = "Callable[[Any, BuildContext], Tracker]"
MetricFactory: TypeAlias = "Callable[[Any, BuildContext], Metric]"
CalibrationLoaderFactory: TypeAlias = "Callable[[Any, BuildContext], CalibrationLoader]"

_REFERENCE = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")


class _Register(Protocol[C]):  # C: what the factory builds
    """The ``register`` callable a hook receives (one per component kind)."""

    def __call__(
        self,
        name: str,
        factory: Callable[[Any, BuildContext], C] | str,
        schema: type | None = None,
        summary: str = "",
    ) -> None: ...


RegisterCue: TypeAlias = "_Register[Cue]"
RegisterMotion: TypeAlias = "_Register[MotionModel]"
RegisterInitialiser: TypeAlias = "_Register[Initialiser]"
RegisterResampler: TypeAlias = "_Register[Resampler]"
RegisterTracker: TypeAlias = "_Register[Tracker]"
RegisterMetric: TypeAlias = "_Register[Metric]"
RegisterCalibrationLoader: TypeAlias = "_Register[CalibrationLoader]"
RegisterFn: TypeAlias = "_Register[Any]"
"""Any kind's ``register`` (for code that handles every kind alike)."""


def resolve_reference(reference: str) -> Any:
    """The object named by ``"package.module:attribute"`` (the attribute may be dotted)."""
    module_name, _, attribute = reference.partition(":")
    obj: Any = importlib.import_module(module_name)
    for part in attribute.split("."):
        obj = getattr(obj, part)
    return obj


@dataclass(frozen=True)
class ComponentSpec:
    """One registered component.

    Attributes
    ----------
    kind : str
        ``cue``, ``motion``, ``initialiser``, ``resampler``, ``tracker``, ``metric``,
        ``calibration_loader``.
    name : str
        The registry name used in configs.
    target : callable or str
        The factory as registered: a callable, or a lazy ``"module:factory"`` reference.
    schema : type
        Dataclass of the component's parameters.
    summary : str
        One line for ``cuetrack-plugins``.
    provider : str
        Entry-point name of the plugin that registered it.
    distribution : str
        The installed distribution that provides the plugin ("" if registered directly).
    module : str
        File of the plugin module.
    """

    kind: str
    name: str
    target: Callable[[Any, Any], Any] | str
    schema: type
    summary: str
    provider: str
    distribution: str = ""
    module: str = ""

    @cached_property
    def factory(self) -> Callable[[Any, Any], Any]:
        """``factory(params, context) -> component`` (a lazy reference is imported on first use).

        Raises
        ------
        ConfigError
            The reference cannot be imported or names nothing callable (naming the plugin).
        """
        if not isinstance(self.target, str):
            return self.target
        try:
            obj = resolve_reference(self.target)
        except Exception as exc:  # a broken plugin must say which one it is
            raise ConfigError(
                f"plugin '{self.provider}': {self.kind} '{self.name}': cannot import its factory "
                f"'{self.target}': {type(exc).__name__}: {exc}"
            ) from None
        if not callable(obj):
            raise ConfigError(
                f"plugin '{self.provider}': {self.kind} '{self.name}': factory '{self.target}' "
                f"is not callable"
            )
        return obj

    def build(self, params: Any, context: BuildContext) -> Any:
        """The component: ``factory(params, context)``."""
        return self.factory(params, context)


def check_registration(kind: str, name: Any, factory: Any, schema: Any, provider: str) -> None:
    """Raise ConfigError (naming the plugin) for a registration that cannot work."""
    where = f"plugin '{provider}' registered {kind} '{name}'"
    if not isinstance(name, str) or not name:
        raise ConfigError(f"plugin '{provider}' registered a {kind} without a name: {name!r}")
    if isinstance(factory, str):
        if not _REFERENCE.match(factory):
            raise ConfigError(
                f"{where} with factory '{factory}': a reference is 'package.module:factory'"
            )
    elif not callable(factory):
        raise ConfigError(f"{where} with a factory that is not callable: {factory!r}")
    if schema is not None and not (isinstance(schema, type) and dataclasses.is_dataclass(schema)):
        raise ConfigError(f"{where} with a schema that is not a dataclass: {schema!r}")


class Registry:
    """Components by kind and name. Duplicate names are an error naming both providers."""

    def __init__(self) -> None:
        self._specs: dict[str, dict[str, ComponentSpec]] = {}

    def add(self, spec: ComponentSpec) -> None:
        if not dataclasses.is_dataclass(spec.schema):
            raise ConfigError(
                f"plugin '{spec.provider}' registered {spec.kind} '{spec.name}' with a schema "
                f"that is not a dataclass: {spec.schema!r}"
            )
        bucket = self._specs.setdefault(spec.kind, {})
        if spec.name in bucket:
            other = bucket[spec.name]
            raise ConfigError(
                f"{spec.kind} '{spec.name}' is registered twice: by plugin '{other.provider}' "
                f"({other.distribution or 'no distribution'}) and by plugin '{spec.provider}' "
                f"({spec.distribution or 'no distribution'})"
            )
        bucket[spec.name] = spec

    def get(self, kind: str, name: str) -> ComponentSpec:
        bucket = self._specs.get(kind, {})
        try:
            return bucket[name]
        except KeyError:
            known = ", ".join(sorted(bucket)) or "none"
            raise ConfigError(f"unknown {kind} '{name}'; known {kind}s: {known}") from None

    def names(self, kind: str) -> list[str]:
        return sorted(self._specs.get(kind, {}))

    def specs(self, kind: str | None = None) -> list[ComponentSpec]:
        kinds = [kind] if kind else sorted(self._specs)
        return [self._specs.get(k, {})[n] for k in kinds for n in sorted(self._specs.get(k, {}))]
