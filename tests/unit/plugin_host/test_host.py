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


def _module_with(name: str, hook) -> types.ModuleType:
    module = types.ModuleType(name)
    module.cuetrack_register_cues = hookimpl(hook)
    module.__file__ = f"<{name}>"
    return module


def test_a_lazy_reference_is_imported_only_when_built():
    import sys

    host = PluginHost(
        load_entry_points=False,
        extra=[
            (
                "lazy",
                _module_with(
                    "lazy",
                    lambda register: register(
                        "json_cue", "json.decoder:JSONDecoder", summary="lazy"
                    ),
                ),
            )
        ],
    )
    spec = host.registry.get("cue", "json_cue")
    assert spec.target == "json.decoder:JSONDecoder"
    import json.decoder

    assert spec.factory is json.decoder.JSONDecoder
    assert "json.decoder" in sys.modules


def test_an_unimportable_reference_names_the_plugin_when_built():
    host = PluginHost(
        load_entry_points=False,
        extra=[
            (
                "typo",
                _module_with("typo", lambda register: register("c", "no_such_module_x:build")),
            )
        ],
    )
    spec = host.registry.get("cue", "c")  # registering is cheap: nothing imported yet
    with pytest.raises(ConfigError, match=r"plugin 'typo': cue 'c': cannot import its factory"):
        spec.factory  # noqa: B018


def test_a_malformed_reference_leaves_its_plugin_out():
    host = PluginHost(
        load_entry_points=False,
        extra=[
            ("bad", _module_with("bad", lambda register: register("c", "not a reference"))),
            ("good", _plugin("good", "edge")),
        ],
    )
    assert host.registry.names("cue") == ["edge"]
    assert [f.name for f in host.failed] == ["bad"]
    assert "'package.module:factory'" in host.failed[0].error


def test_a_raising_hook_takes_out_its_own_plugin_only():
    def hook(register):
        register("first", lambda params, ctx: None)
        raise RuntimeError("half way")

    host = PluginHost(
        load_entry_points=False,
        extra=[("half", _module_with("half", hook)), ("good", _plugin("good", "edge"))],
    )
    assert host.registry.names("cue") == ["edge"]
    assert [p.name for p in host.plugins] == ["good"]
    (failure,) = host.failed
    assert failure.stage == "register" and failure.error == "RuntimeError: half way"
    assert "\n" not in failure.line()


def test_core_cannot_be_blocked_through_the_default_host(monkeypatch):
    from cuetrack.plugin_host.host import default_host

    monkeypatch.setenv("CUETRACK_DISABLE_PLUGINS", "skin,core")
    with pytest.raises(ConfigError, match="core plugin 'core' cannot be disabled"):
        default_host()
