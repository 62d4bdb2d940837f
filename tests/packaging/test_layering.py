"""Layering rules: the core never imports a plugin; the layers import downwards only; framework/
and plugins/ are source roots.

Every import counts: module level, inside functions (lazy imports) and under ``TYPE_CHECKING``.
The layers, lowest first: ``io`` (files) < ``config``/``plugin_host`` (composition, the registry)
< ``evaluation`` < ``cli`` (the commands, imported by nothing).
"""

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


CUETRACK = REPO / "framework" / "cuetrack"


def _package_imports(package: str) -> dict[str, set[str]]:
    """``relative path -> imported module names`` of every module of ``cuetrack.<package>``."""
    root = CUETRACK / package
    files = [root.with_suffix(".py")] if root.with_suffix(".py").is_file() else root.rglob("*.py")
    return {str(p.relative_to(REPO)): _imports(p) for p in files}


def _offenders(package: str, banned: tuple[str, ...]) -> list[str]:
    return sorted(
        f"{path} imports {name}"
        for path, names in _package_imports(package).items()
        for name in names
        if any(name == b or name.startswith(b + ".") for b in banned)
    )


def test_function_level_imports_are_seen():
    """The scan reads imports inside functions and under TYPE_CHECKING (the lazy ones)."""
    names = _imports(CUETRACK / "cli" / "track.py")
    assert "cuetrack.sim" in names  # imported inside _open_unrecorded_source only


def test_nothing_imports_the_cli():
    outside_cli = [p for p in CUETRACK.rglob("*.py") if (CUETRACK / "cli") not in p.parents]
    offenders = sorted(
        f"{p.relative_to(REPO)} imports {n}"
        for p in outside_cli + list((REPO / "plugins").rglob("*.py"))
        for n in _imports(p)
        if n == "cuetrack.cli" or n.startswith("cuetrack.cli.")
    )
    assert offenders == []


def test_io_imports_neither_config_nor_the_plugin_host():
    assert _offenders("io", ("cuetrack.config", "cuetrack.plugin_host", "cuetrack.cli")) == []


def test_config_and_plugin_host_import_no_command_package():
    """Composing a config sits below the commands: no calib, sim, evaluation or cli in it."""
    banned = ("cuetrack.calib", "cuetrack.sim", "cuetrack.evaluation", "cuetrack.cli")
    assert _offenders("config", banned) + _offenders("plugin_host", banned) == []


def test_the_core_names_no_plugin_package_even_as_a_string():
    """No ``importlib`` by name either: plugins hand their resources over (the skin model)."""
    offenders = []
    for path in CUETRACK.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Constant)
                and isinstance(node.value, str)
                and node.value.startswith("cuetrack_plugins")
            ):
                offenders.append(f"{path.relative_to(REPO)}: {node.value!r}")
    assert offenders == []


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
