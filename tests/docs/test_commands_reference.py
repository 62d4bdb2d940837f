"""docs/reference/commands.md documents every console script of pyproject.toml and its options."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from docs_helpers import DOCS, REPO

PAGE = DOCS / "reference" / "commands.md"
SCRIPTS = sorted(tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"])
BIN = Path(sys.executable).parent


def section(name: str) -> str:
    text = PAGE.read_text(encoding="utf-8")
    heading = f"### `{name}`"
    assert heading in text, f"commands.md has no section {heading}"
    return text.split(heading, 1)[1].split("\n### ", 1)[0]


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_command_has_a_section_with_an_example(name):
    body = section(name)
    assert f"$ .venv/bin/{name}" in body, f"commands.md: no example of {name}"


@pytest.mark.parametrize(
    "name, module",
    [
        ("cuetrack-report", "cuetrack.cli.report"),
        ("cuetrack-import", "cuetrack.cli.import_cmd"),
        ("cuetrack-render-video", "cuetrack.cli.render_video"),
    ],
)
def test_every_key_of_the_plain_commands_is_documented(name, module):
    keys = __import__(module, fromlist=["_KEYS"])._KEYS
    body = section(name)
    for key in keys:
        assert f"`{key}=" in body or f"{key}=" in body, f"commands.md: {name} lacks {key}="


@pytest.mark.parametrize("name", ["cuetrack-train-skin", "cuetrack-plugins"])
def test_every_flag_of_the_argparse_commands_is_documented(name):
    helptext = subprocess.run(
        [str(BIN / name), "--help"], capture_output=True, text=True, check=True
    ).stdout
    flags = sorted(set(re.findall(r"(--[a-z][a-z-]+)", helptext)) - {"--help"})
    assert flags
    body = section(name)
    for flag in flags:
        assert f"`{flag}" in body, f"commands.md: {name} lacks {flag}"
