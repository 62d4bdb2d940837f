"""The wheel built from the repo ships every module, config file and data file."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel_names(tmp_path_factory) -> set[str]:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "-o", str(out), str(REPO)],
        check=True,
        capture_output=True,
    )
    (wheel,) = out.glob("cuetrack-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        return set(zf.namelist())


def _expected(root: Path, package: str, patterns: tuple[str, ...]) -> set[str]:
    names = set()
    for pattern in patterns:
        for path in root.rglob(pattern):
            if "__pycache__" in path.parts:
                continue
            names.add(f"{package}/{path.relative_to(root).as_posix()}")
    return names


def test_wheel_has_every_module_and_config(wheel_names):
    expected = (
        _expected(REPO / "framework" / "cuetrack", "cuetrack", ("*.py", "py.typed"))
        | _expected(
            REPO / "plugins" / "cuetrack_plugins", "cuetrack_plugins", ("*.py", "*.npz", "py.typed")
        )
        | _expected(REPO / "conf", "cuetrack/conf", ("*.yaml", "*.py"))
    )
    missing = sorted(expected - wheel_names)
    assert not missing, f"missing from the wheel: {missing}"


def test_wheel_has_the_data_files(wheel_names):
    """The face detector's networks and the simulator's face photos: no download at run time."""
    root = REPO / "framework" / "cuetrack"
    expected = {
        f"cuetrack/{path.relative_to(root).as_posix()}"
        for folder in (root / "vision" / "models", root / "sim" / "assets")
        for path in folder.rglob("*")
        if path.is_file()
    }
    assert {"cuetrack/vision/models/mtcnn/pnet.onnx", "cuetrack/sim/assets/face.png"} <= expected
    missing = sorted(expected - wheel_names)
    assert not missing, f"missing from the wheel: {missing}"


def test_wheel_has_no_generic_top_level(wheel_names):
    tops = {name.split("/")[0] for name in wheel_names if not name.endswith(".dist-info")}
    tops = {t for t in tops if not t.endswith(".dist-info")}
    assert tops == {"cuetrack", "cuetrack_plugins"}, tops


def test_both_packages_are_marked_typed(wheel_names):
    assert {"cuetrack/py.typed", "cuetrack_plugins/py.typed"} <= wheel_names
