"""docs/reference/hooks.md documents every hook of cuetrack.plugin_host.hookspecs with its signature."""

from __future__ import annotations

import inspect

import pytest
from docs_helpers import DOCS

from cuetrack.plugin_host import hookspecs

PAGE = DOCS / "reference" / "hooks.md"
HOOKS = sorted(
    name
    for name, obj in vars(hookspecs).items()
    if inspect.isfunction(obj) and hasattr(obj, f"{hookspecs.PROJECT}_spec")
)


def signature(name: str) -> str:
    """``name(arg: Type) -> Return`` as the page writes it (string annotations unquoted)."""
    return f"{name}{inspect.signature(getattr(hookspecs, name))}".replace("'", "")


def test_every_hook_kind_has_a_hookspec():
    assert sorted(hookspecs.KINDS.values()) == HOOKS


@pytest.mark.parametrize("name", HOOKS)
def test_hook_is_documented_with_its_signature_and_an_example(name):
    text = PAGE.read_text(encoding="utf-8")
    heading = f"### `{signature(name)}`"
    assert heading in text, f"hooks.md lacks the heading {heading}"
    section = text.split(heading, 1)[1].split("\n### ", 1)[0]
    assert f"def {name}(register)" in section, f"hooks.md: no example implementing {name}"
    assert "@hookimpl" in section
