"""Layering rules: the core never imports a plugin; framework/ and plugins/ are source roots."""

from __future__ import annotations

import ast
import importlib.metadata as md
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_core_never_imports_a_plugin():
    offenders = [
        str(p.relative_to(REPO))
        for p in (REPO / "framework" / "cuetrack").rglob("*.py")
        if any(n.split(".")[0] == "cuetrack_plugins" for n in _imports(p))
    ]
    assert offenders == []


def test_source_roots_are_not_packages():
    for root in ("framework", "plugins"):
        assert not (REPO / root / "__init__.py").exists()


def test_no_generic_imports_anywhere():
    banned = {"framework", "plugins", "conf"}
    offenders = []
    for p in (
        list(REPO.glob("framework/**/*.py"))
        + list(REPO.glob("plugins/**/*.py"))
        + list(REPO.glob("tests/**/*.py"))
    ):
        if any(n.split(".")[0] in banned for n in _imports(p)):
            offenders.append(str(p.relative_to(REPO)))
    assert offenders == []


def test_each_entry_point_name_maps_to_one_value():
    eps = md.entry_points(group="cuetrack")
    by_name: dict[str, set[str]] = {}
    for ep in eps:
        by_name.setdefault(ep.name, set()).add(ep.value)
    assert by_name, "no cuetrack entry points installed"
    assert all(len(v) == 1 for v in by_name.values()), by_name


def test_shipped_conf_uses_no_target():
    for path in (REPO / "conf").rglob("*.yaml"):
        assert "_target_" not in path.read_text(encoding="utf-8"), path
