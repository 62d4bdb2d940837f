"""The plugin host: real entry points, real pluggy, duplicate and unknown names."""

from __future__ import annotations

import types
from dataclasses import dataclass

import pytest

from cuetrack.errors import ConfigError
from cuetrack.plugin_host import PluginHost, hookimpl


def _plugin(name: str, component: str, kind_hook: str = "cuetrack_register_cues"):
    module = types.ModuleType(name)

    @dataclass
    class Params:
        gain: float = 1.0

    def register_hook(register):
        register(
            component, lambda params, ctx: params, schema=Params, summary=f"{component} from {name}"
        )

    setattr(module, kind_hook, hookimpl(register_hook))
    module.__file__ = f"<{name}>"
    return module


def test_installed_entry_points_provide_first_party_components():
    host = PluginHost()
    names = {p.name for p in host.plugins}
    assert {"core", "triangulation_kalman"} <= names
    reg = host.registry
    assert "particle_filter" in reg.names("tracker")
    assert "constant_velocity" in reg.names("motion")
    assert set(reg.names("resampler")) >= {"systematic", "stratified", "multinomial", "residual"}
    spec = reg.get("tracker", "particle_filter")
    assert spec.provider == "core" and spec.distribution == "cuetrack"


def test_duplicate_name_names_both_providers():
    with pytest.raises(ConfigError) as err:
        PluginHost(
            load_entry_points=False,
            extra=[("first", _plugin("first", "edge")), ("second", _plugin("second", "edge"))],
        )
    msg = str(err.value)
    assert "first" in msg and "second" in msg and "'edge'" in msg
    assert "\n" not in msg


def test_unknown_name_lists_known_ones():
    host = PluginHost(load_entry_points=False, extra=[("p", _plugin("p", "edge"))])
    with pytest.raises(ConfigError, match=r"unknown cue 'edgy'; known cues: edge"):
        host.registry.get("cue", "edgy")


def test_misspelled_hook_is_an_error_not_silence():
    module = types.ModuleType("typo")
    module.cuetrack_register_cuez = hookimpl(lambda register: None)
    with pytest.raises(Exception, match="cuetrack_register_cuez"):
        PluginHost(load_entry_points=False, extra=[("typo", module)])


def test_block_and_allow_lists():
    blocked = PluginHost(block=["triangulation_kalman"])
    assert "triangulation_kalman" not in blocked.registry.names("tracker")
    only_core = PluginHost(allow=["core"])
    assert {p.name for p in only_core.plugins} == {"core"}


def test_a_class_is_refused_as_plugin():
    class NotAnInstance:
        pass

    with pytest.raises(ConfigError, match="module or an instance"):
        PluginHost(load_entry_points=False, extra=[("cls", NotAnInstance)])
