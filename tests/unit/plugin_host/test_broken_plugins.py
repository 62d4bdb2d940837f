"""From the command line: a broken plugin is named in one line and left out; plugins can be disabled.

A real distribution (``cuetrack-broken``: a ``.dist-info`` folder with ``entry_points.txt`` on a
temporary ``sys.path`` entry, as pip would install it) provides two plugins: one raises on
import, one raises in its register hook after registering a cue. The real ``cuetrack-plugins``
and ``cuetrack-track`` run in subprocesses with that entry on ``PYTHONPATH``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
TIMEOUT = 300


@pytest.fixture(scope="module")
def broken_site(tmp_path_factory) -> Path:
    """A ``sys.path`` entry holding the installed distribution ``cuetrack-broken`` 0.1."""
    site = tmp_path_factory.mktemp("site")
    (site / "cuetrack_broken_import.py").write_text('raise RuntimeError("boom at import")\n')
    (site / "cuetrack_broken_register.py").write_text(
        "from cuetrack import hookimpl\n\n\n"
        "@hookimpl\n"
        "def cuetrack_register_cues(register):\n"
        '    register("half_done", "cuetrack_broken_register:nothing")\n'
        '    raise ValueError("boom in register")\n'
    )
    dist = site / "cuetrack_broken-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: cuetrack-broken\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[cuetrack]\n"
        "broken_import = cuetrack_broken_import\n"
        "broken_register = cuetrack_broken_register\n"
    )
    return site


def run(site: Path, tmp_path: Path, *argv: str, **env: str) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k != "CUETRACK_DISABLE_PLUGINS"}
    environ.update(PYTHONPATH=str(site), CUETRACK_RUNS_DIR=str(tmp_path / "runs"), **env)
    return subprocess.run(
        [str(BIN / argv[0]), *argv[1:]],
        capture_output=True,
        text=True,
        env=environ,
        timeout=TIMEOUT,
        cwd=tmp_path,
    )


def warnings_of(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("cuetrack: warning: plugin")]


def test_cuetrack_plugins_lists_broken_plugins_as_failed_and_the_rest(broken_site, tmp_path):
    result = run(broken_site, tmp_path, "cuetrack-plugins")
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    lines = warnings_of(result.stderr)
    assert len(lines) == 2, result.stderr
    assert "'broken_import' (cuetrack_broken_import) failed to import" in lines[0]
    assert "RuntimeError: boom at import" in lines[0]
    assert "'broken_register' (cuetrack_broken_register) failed to register" in lines[1]
    assert "ValueError: boom in register" in lines[1]
    failed = [ln.split()[0] for ln in result.stdout.splitlines() if " FAILED " in ln]
    assert failed == ["broken_import", "broken_register"]
    # Every other plugin still runs, and nothing the broken hook registered before raising.
    assert "particle_filter" in result.stdout and "triangulation_kalman" in result.stdout
    assert "skin (cuetrack)" in result.stdout
    assert "half_done" not in result.stdout


def test_cuetrack_track_runs_beside_a_broken_plugin(broken_site, tmp_path):
    result = run(
        broken_site,
        tmp_path,
        "cuetrack-track",
        "tracker=triangulation_kalman",
        "max_frames=2",
        "progress=false",
        "output=tracks.csv",
    )
    assert result.returncode == 0, result.stderr
    assert len(warnings_of(result.stderr)) == 2, result.stderr
    assert len((tmp_path / "tracks.csv").read_text().splitlines()) == 3  # header + 2 frames


def test_disabled_plugins_are_not_loaded(broken_site, tmp_path):
    env = run(
        broken_site,
        tmp_path,
        "cuetrack-plugins",
        CUETRACK_DISABLE_PLUGINS="broken_import, broken_register",
    )
    assert env.returncode == 0 and warnings_of(env.stderr) == [], env.stderr
    disabled = [ln.split()[0] for ln in env.stdout.splitlines() if " disabled " in ln]
    assert disabled == ["broken_import", "broken_register"]

    key = run(
        broken_site,
        tmp_path,
        "cuetrack-track",
        "plugins.disable=[broken_import,broken_register,caliscope]",
        "tracker=triangulation_kalman",
        "max_frames=2",
        "progress=false",
        "output=tracks.csv",
        "--cfg",
        "job",
    )
    assert key.returncode == 0 and warnings_of(key.stderr) == [], key.stderr
    assert "- caliscope" in key.stdout  # the key is part of the composed config


def test_a_disabled_plugins_components_are_unknown(broken_site, tmp_path):
    result = run(
        broken_site,
        tmp_path,
        "cuetrack-track",
        "plugins.disable=[triangulation_kalman]",
        "tracker=triangulation_kalman",
        CUETRACK_DISABLE_PLUGINS="broken_import,broken_register",
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("cuetrack: ")
    assert "triangulation_kalman" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize(
    "argv, env",
    [
        (("cuetrack-plugins",), {"CUETRACK_DISABLE_PLUGINS": "core"}),
        (("cuetrack-track", "plugins.disable=[core]"), {}),
    ],
    ids=["environment", "config-key"],
)
def test_the_core_plugin_cannot_be_disabled(broken_site, tmp_path, argv, env):
    result = run(broken_site, tmp_path, *argv, **env)
    assert result.returncode == 2
    errors = [ln for ln in result.stderr.splitlines() if not ln.startswith("cuetrack: warning")]
    assert len(errors) == 1, result.stderr
    assert "core plugin 'core' cannot be disabled" in errors[0]
