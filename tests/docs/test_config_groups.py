"""Every option of every config group composes (Hydra's compose API), for every command using it.

Options come from Hydra itself (``conf/`` and the ConfigStore, where plugins' trackers land), so a
new YAML file or a new registered tracker is covered without editing this test; a new group
must be added to ``GROUP_USERS``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra

from cuetrack.cli.common import check_config, prepare_plugins
from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig

#: Config group -> the commands (primary configs) that use it.
GROUP_USERS = {
    "tracker": ("track", "eval"),
    "scenario": ("track", "eval", "simulate"),
    "source": ("track",),
    "viewer": ("track",),
    "experiment": ("eval",),
    "hydra/launcher": ("track", "eval", "simulate", "calibrate"),
}
COMMANDS = ("track", "eval", "simulate", "calibrate")
INTERNAL = ("schema", "hydra")  # the schemas the YAML extends, and Hydra's own groups


@pytest.fixture(scope="module")
def hydra_context():
    host = prepare_plugins()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        yield host, GlobalHydra.instance().config_loader()
    GlobalHydra.instance().clear()


def options_of(loader, group: str) -> list[str]:
    return sorted(loader.get_group_options(group))


def test_every_group_is_known(hydra_context):
    _, loader = hydra_context
    groups = {g for g in loader.list_groups("") if g not in INTERNAL}
    assert groups == {g for g in GROUP_USERS if "/" not in g}, (
        "a new config group: add it to GROUP_USERS"
    )
    for group in GROUP_USERS:
        assert options_of(loader, group), group


def cases() -> list[tuple[str, str]]:
    prepare_plugins()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        loader = GlobalHydra.instance().config_loader()
        out = [(group, option) for group in GROUP_USERS for option in options_of(loader, group)]
    GlobalHydra.instance().clear()
    return out


@pytest.mark.parametrize("group, option", cases(), ids=lambda v: str(v))
def test_option_composes_for_every_command_using_it(hydra_context, group, option):
    for command in GROUP_USERS[group]:
        cfg = compose(
            config_name=command,
            overrides=[f"{group}={option}"],
            return_hydra_config=group.startswith("hydra"),
        )
        check_config(cfg)  # registry names (cues, motion, ...) exist
        if group == "tracker":
            assert cfg.tracker._name == option
        if group == "scenario":
            assert cfg.scenario.name and cfg.scenario.duration > 0


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_composes_with_its_defaults(hydra_context, command):
    cfg = compose(config_name=command)
    check_config(cfg)


def _rig() -> Rig:
    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    camera = Camera(K, np.zeros(5), 320, 240)
    return Rig.stereo(camera, camera, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def test_every_tracker_option_builds(hydra_context):
    host, loader = hydra_context
    for option in options_of(loader, "tracker"):
        cfg = compose(config_name="track", overrides=[f"tracker={option}"])
        tracker = build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=_rig()))
        assert hasattr(tracker, "step") and hasattr(tracker, "reset"), option
