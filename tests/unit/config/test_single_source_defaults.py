"""One place for every default: constructors take their params dataclass, YAML holds only changes.

Two checks, each over the real sources:

* **Constructors vs dataclasses.** A class whose ``__init__`` takes four or more parameters
  named like the fields of one dataclass re-declares that dataclass; none of those parameters
  may carry a default of its own (other than ``None``, "not given"): it would be a second copy
  of the dataclass's default, free to drift from it (``ConstantVelocityMotion(jump_fraction=0.0)``
  against ``ConstantVelocityParams.jump_fraction = 0.1`` did). Such a class takes the dataclass.
* **YAML vs schema.** A key set in a shipped YAML file to the value its schema already has as
  default is a second copy of that default.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from cuetrack.cli.common import prepare_plugins

REPO = Path(__file__).resolve().parents[3]
MIRROR = 4
"""Shared names from which a constructor counts as re-declaring a dataclass."""

# Owned by branches restructuring them now; strict: when one is fixed, remove it from here.
PENDING: dict[str, str] = {}


@dataclass(frozen=True)
class Constructor:
    path: str
    cls: str
    defaults: dict[str, str]  # parameter -> default (source text)
    names: frozenset[str]


def _sources() -> list[Path]:
    return sorted((REPO / "framework").rglob("*.py")) + sorted((REPO / "plugins").rglob("*.py"))


def _is_dataclass(node: ast.ClassDef) -> bool:
    for deco in node.decorator_list:
        target = deco.func if isinstance(deco, ast.Call) else deco
        if isinstance(target, ast.Name | ast.Attribute) and ast.unparse(target).endswith(
            "dataclass"
        ):
            return True
    return False


def _scan() -> tuple[dict[str, set[str]], list[Constructor]]:
    fields: dict[str, set[str]] = {}
    constructors: list[Constructor] = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ClassDef):
                continue
            if _is_dataclass(node):
                fields[node.name] = {
                    st.target.id
                    for st in node.body
                    if isinstance(st, ast.AnnAssign) and isinstance(st.target, ast.Name)
                }
            for st in node.body:
                if isinstance(st, ast.FunctionDef) and st.name == "__init__":
                    args = st.args
                    positional = args.args[len(args.args) - len(args.defaults) :]
                    defaults = {a.arg: ast.unparse(v) for a, v in zip(positional, args.defaults)}
                    defaults.update(
                        {
                            a.arg: ast.unparse(v)
                            for a, v in zip(args.kwonlyargs, args.kw_defaults)
                            if v is not None
                        }
                    )
                    names = frozenset(a.arg for a in args.args + args.kwonlyargs) - {"self"}
                    constructors.append(
                        Constructor(str(path.relative_to(REPO)), node.name, defaults, names)
                    )
    return fields, constructors


FIELDS, CONSTRUCTORS = _scan()
MIRRORS = sorted(
    {
        (c.cls, dc)
        for c in CONSTRUCTORS
        for dc, names in FIELDS.items()
        if len(c.names & names) >= MIRROR
    }
)


def _pending(name: str) -> list:
    reason = PENDING.get(name)
    return [pytest.mark.xfail(strict=True, reason=reason)] if reason else []


def test_the_scan_finds_constructors_and_dataclasses():
    """The scan can fail: it sees the cues' params and the detector's config."""
    assert {"BodyCueParams", "SkinCueParams", "FaceSearchConfig"} <= set(FIELDS)
    assert {"BodyHistogramCue", "SkinColourCue", "FaceDetector"} <= {c.cls for c in CONSTRUCTORS}


@pytest.mark.parametrize(
    "cls, dataclass_name",
    [pytest.param(c, d, marks=_pending(c), id=f"{c}-{d}") for c, d in MIRRORS],
)
def test_a_constructor_repeats_no_default_of_its_dataclass(cls, dataclass_name):
    (constructor,) = [c for c in CONSTRUCTORS if c.cls == cls]
    repeated = {
        name: default
        for name, default in constructor.defaults.items()
        if name in FIELDS[dataclass_name] and default != "None"
    }
    assert repeated == {}, (
        f"{constructor.path}: {cls}.__init__ re-declares {dataclass_name}'s defaults "
        f"{repeated}; take a {dataclass_name} instead"
    )


@pytest.mark.parametrize("cls", ["BodyHistogramCue", "SkinColourCue", "FaceDetector"])
def test_the_components_take_their_params(cls):
    (constructor,) = [c for c in CONSTRUCTORS if c.cls == cls]
    assert not any(len(constructor.names & names) >= MIRROR for names in FIELDS.values()), (
        constructor
    )
    assert {"params", "config"} & constructor.names


# --- YAML ------------------------------------------------------------------------------------


def _schema_of(path: Path, data: dict) -> str | None:
    """The ConfigStore path of the schema a shipped YAML file extends (``schema/...@_here_``)."""
    if path.parent.name == "scenario":
        return "schema/scenario"
    for entry in data.get("defaults") or []:
        if isinstance(entry, str) and entry.endswith("@_here_") and "schema/" in entry:
            return entry.split("@")[0].lstrip("/")
    return None


def _leaves(data: dict, prefix: str = ""):
    for key, value in data.items():
        if key == "defaults":
            continue
        if isinstance(value, dict) and value:
            yield from _leaves(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _stored(path: str):
    node = ConfigStore.instance().repo
    *groups, name = path.split("/")
    for group in groups:
        node = node[group]
    return node[f"{name}.yaml"].node


YAMLS = sorted((REPO / "conf").rglob("*.yaml"))


@pytest.fixture(scope="module")
def schemas():
    """Every schema in Hydra's ConfigStore, as a command stores them."""
    return prepare_plugins()


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(p, marks=_pending(str(p.relative_to(REPO))), id=str(p.relative_to(REPO)))
        for p in YAMLS
    ],
)
def test_a_yaml_file_sets_only_what_differs_from_its_schema(path, schemas):
    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    if _schema_of(path, data) is None:
        pytest.skip(f"{path.name} extends no schema of its own (a group option or a preset)")
    repeated = repeated_defaults(path)
    assert repeated == [], f"{path.relative_to(REPO)} repeats its schema's defaults: {repeated}"


def repeated_defaults(path: Path) -> list[str]:
    """``key: value`` of every leaf of ``path`` equal to its schema's default."""
    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    schema = _schema_of(path, data)
    assert schema is not None
    defaults = OmegaConf.create(_stored(schema))
    repeated = []
    for key, value in _leaves(data):
        default = OmegaConf.select(defaults, key, throw_on_missing=False, default="<absent>")
        if OmegaConf.is_config(default):
            default = OmegaConf.to_container(default)
        if default == value:
            repeated.append(f"{key}: {value!r}")
    return repeated


def test_the_yaml_check_can_fail(tmp_path, schemas):
    """A file that sets the schema's own value is caught; a changed value is not."""
    path = tmp_path / "mine.yaml"
    path.write_text("defaults:\n  - schema/track@_here_\n  - _self_\nseed: 0\noverwrite: true\n")
    assert repeated_defaults(path) == ["seed: 0"]
