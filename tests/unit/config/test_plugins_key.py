"""``plugins.disable=[...]``: read from the command line before composing, refused in a file."""

from __future__ import annotations

import pytest

from cuetrack.cli.common import prepare_plugins, validate_command_line
from cuetrack.config.compose import disabled_plugins
from cuetrack.errors import CuetrackError


def test_the_command_line_value_is_read_before_composing():
    argv = ["-m", "seed=0,1", "plugins.disable=[caliscope,edge]", "--cfg", "job"]
    assert disabled_plugins(argv) == ["caliscope", "edge"]
    assert disabled_plugins(["seed=1"]) == []
    assert disabled_plugins(["plugins.disable=caliscope"]) == ["caliscope"]


@pytest.mark.parametrize(
    "override, message",
    [
        ("plugins.disable=[a],[b]", "cannot be swept"),
        ("plugins.disable=[1,2]", "list of plugin names"),
    ],
)
def test_a_bad_value_is_one_line(override, message):
    with pytest.raises(CuetrackError, match=message):
        disabled_plugins(["-m", override])


def test_a_config_file_that_sets_it_is_refused(tmp_path):
    prepare_plugins()
    (tmp_path / "mine.yaml").write_text(
        "defaults:\n  - track\n  - _self_\nplugins:\n  disable: [caliscope]\n"
    )
    with pytest.raises(CuetrackError, match="set it on the command line"):
        validate_command_line("mine", ["--config-dir", str(tmp_path), "--config-name", "mine"])
    # The same value given on the command line is what the file holds: accepted.
    validate_command_line(
        "mine",
        ["--config-dir", str(tmp_path), "--config-name", "mine", "plugins.disable=[caliscope]"],
    )
