"""Every test the reliability page names exists: the "test" column cannot point at nothing.

``docs/explanation/reliability.md`` names tests as ``tests/PATH.py::test_name[case]``, and
shortens the following ones of the same file to ``::test_name``, ``...[case]`` or ``[case]``.
"""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PAGE = REPO / "docs" / "explanation" / "reliability.md"

#: A backticked test reference: a path, ``::name`` or ``...`` (the previous test), a ``[case]``.
REFERENCE = re.compile(
    r"`(?P<path>tests/[\w/]+\.py)?(?:::(?P<name>\w+))?(?P<same>\.\.\.)?(?:\[(?P<case>[^\]]+)\])?`"
)


def references() -> list[tuple[str, str | None, str | None]]:
    """``(path, test name or None, case or None)`` for every test the page names."""
    found = []
    path = name = None
    for match in REFERENCE.finditer(PAGE.read_text(encoding="utf-8")):
        if not (match["path"] or match["name"] or match["same"] or match["case"]):
            continue  # another backticked span
        if match["path"]:
            path, name = match["path"], None
        if match["name"]:
            name = match["name"]
        assert path is not None, f"{match[0]} names no file before it"
        found.append((path, name, match["case"]))
    return found


def test_every_named_test_exists():
    refs = references()
    assert len(refs) > 60  # the page's tables, parsed
    missing = []
    for path, name, case in refs:
        source = REPO / path
        if not source.is_file():
            missing.append(path)
            continue
        text = source.read_text(encoding="utf-8")
        if name is not None and not re.search(rf"^def {name}\(", text, re.MULTILINE):
            missing.append(f"{path}::{name}")
        elif case is not None and not all(part in text for part in case.split("-")):
            missing.append(f"{path}::{name}[{case}]")
    assert missing == []
