"""The shared command line of the cuetrack-* commands (cli/common.py), through the real scripts.

User config folders (``--config-dir``, ``hydra.searchpath``), ``hydra/<group>=`` overrides naming
an option that is not installed, and a stdout pipe closed early (``--help | head -1``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cuetrack.cli.common import prepare_plugins, validate_command_line
from cuetrack.errors import CuetrackError

REPO = Path(__file__).resolve().parents[3]
BIN = Path(sys.executable).parent
#: A scene small enough to render in well under a second.
TINY = ["width=64", "height=48", "n_frames=3", "progress=false"]


def _run(tmp_path: Path, command: str, *args: str, stdout: int | None = subprocess.PIPE):
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"))
    return subprocess.run(
        [str(BIN / command), *args],
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )


def _one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cuetrack: "), proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def user_conf(tmp_path) -> Path:
    """A user's config folder with ``scenario/stroll.yaml`` (the shipped walk, renamed and short)."""
    walk = (REPO / "conf" / "scenario" / "walk.yaml").read_text(encoding="utf-8")
    lines = []
    for line in walk.splitlines():
        if line.startswith("name:"):
            line = "name: stroll"
        elif line.startswith("duration:"):
            line = "duration: 0.4"
        lines.append(line)
    folder = tmp_path / "my_conf"
    (folder / "scenario").mkdir(parents=True)
    (folder / "scenario" / "stroll.yaml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return folder


@pytest.mark.parametrize("flag", ["--config-dir", "-cd", "--config-dir="])
def test_config_dir_scenario_simulates(tmp_path, user_conf, flag):
    out = tmp_path / "stroll_sequence"
    where = [f"{flag}{user_conf}"] if flag.endswith("=") else [flag, str(user_conf)]
    proc = _run(tmp_path, "cuetrack-simulate", *where, "scenario=stroll", f"out={out}", *TINY)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("stroll: 3 frames, 64x48"), proc.stdout
    assert (out / "groundtruth.csv").is_file() and (out / "calibration.yml").is_file()


def test_hydra_searchpath_override_finds_the_user_scenario(tmp_path, user_conf):
    out = tmp_path / "stroll_sequence"
    proc = _run(
        tmp_path,
        "cuetrack-simulate",
        f"hydra.searchpath=[file://{user_conf}]",
        "scenario=stroll",
        f"out={out}",
        *TINY,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("stroll: "), proc.stdout


def test_config_dir_sweep_checks_every_job(tmp_path, user_conf):
    proc = _run(
        tmp_path, "cuetrack-simulate", "-m", "--config-dir", str(user_conf), "scenario=stroll,strol"
    )
    _one_line_error(proc, "Could not find 'scenario/strol'", "stroll")


def test_without_the_config_dir_the_user_scenario_is_unknown(tmp_path):
    proc = _run(tmp_path, "cuetrack-simulate", "scenario=stroll", *TINY)
    _one_line_error(proc, "Could not find 'scenario/stroll'", "walk")


def test_missing_config_dir_is_one_line(tmp_path):
    proc = _run(tmp_path, "cuetrack-track", "--config-dir", str(tmp_path / "nowhere"))
    _one_line_error(proc, "--config-dir", "nowhere")


@pytest.mark.parametrize("entry", ["file://{}", "{}"])
def test_missing_searchpath_folder_is_one_line(tmp_path, entry):
    missing = entry.format(tmp_path / "nowhere")
    proc = _run(tmp_path, "cuetrack-track", f"hydra.searchpath=[{missing}]")
    _one_line_error(proc, "hydra.searchpath", "nowhere")


def test_config_name_from_the_config_dir_composes(user_conf):
    prepare_plugins()
    (user_conf / "my_simulate.yaml").write_text(
        "defaults:\n  - simulate\n  - override scenario: stroll\n  - _self_\nwidth: 33\n",
        encoding="utf-8",
    )
    validate_command_line("simulate", ["-cd", str(user_conf), "-cn", "my_simulate", "height=20"])
    with pytest.raises(CuetrackError, match="widht"):
        validate_command_line("simulate", ["-cd", str(user_conf), "-cn", "my_simulate", "widht=20"])


def test_uninstalled_launcher_is_one_line(tmp_path):
    # hydra-ray-launcher is not installed (hydra-submitit-launcher is, in the test extra)
    proc = _run(tmp_path, "cuetrack-simulate", "-m", "hydra/launcher=ray", "scenario=walk")
    line = _one_line_error(proc, "hydra/launcher=ray", "launcher 'ray'", "basic")
    assert "available: " in line


def test_installed_launcher_is_accepted(user_conf):
    prepare_plugins()
    validate_command_line("simulate", ["-m", "hydra/launcher=basic", "seed=0,1"])
    with pytest.raises(CuetrackError, match="no sweeper 'optuna'.*basic"):
        validate_command_line("simulate", ["-m", "hydra/sweeper=optuna"])


@pytest.mark.parametrize(
    "command",
    [
        "cuetrack-import",
        "cuetrack-track",
        "cuetrack-plugins",
        "cuetrack-report",
        "cuetrack-train-skin",
    ],
)
def test_help_into_a_closed_pipe_exits_quietly(tmp_path, command):
    # The reader has gone before the command writes (what `| head -1` does, without the race).
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = _run(tmp_path, command, "--help", stdout=write_end)
    finally:
        os.close(write_end)
    # 1 after the Python docs' recipe; argparse's own --help ignores a write error and exits 0.
    assert proc.returncode in (0, 1), proc.stderr
    assert proc.stderr == "", proc.stderr


def test_help_into_head_prints_one_line(tmp_path):
    proc = subprocess.run(
        f"'{BIN / 'cuetrack-import'}' --help | head -1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0 and len(proc.stdout.splitlines()) == 1, proc
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr


def test_eval_sweep_honours_the_config_dir(tmp_path, user_conf):
    """cuetrack-eval's own up-front sweep check composes with the user's folder too."""
    proc = _run(
        tmp_path, "cuetrack-eval", "-m", "--config-dir", str(user_conf), "scenario=stroll,strol"
    )
    line = _one_line_error(proc, "Could not find 'scenario/strol'")
    assert "scenario/stroll'" not in line, "stroll comes from the user's folder"
