"""Every command of pyproject's [project.scripts] has cuetrack's own --help and --version.

The commands are read from pyproject.toml, so a new command cannot be missed.
"""

from __future__ import annotations

import importlib.metadata as md
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
BIN = Path(sys.executable).parent
SCRIPTS = sorted(tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"])


def _run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / args[0]), *args[1:]],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )


def test_the_scripts_are_read_from_pyproject():
    assert "cuetrack-track" in SCRIPTS and len(SCRIPTS) >= 9


@pytest.mark.parametrize("name", SCRIPTS)
def test_help_describes_the_command_with_examples(tmp_path, name):
    proc = _run(tmp_path, name, "--help")
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert proc.stderr == "", proc.stderr
    lines = text.splitlines()
    # what it does: the command's name, a colon and a description on one line
    assert any(ln.startswith(name) and len(ln.partition(": ")[2]) > 20 for ln in lines), text
    heading = next((i for i, ln in enumerate(lines) if ln.startswith("Examples")), None)
    assert heading is not None, f"{name} --help has no Examples:\n{text}"
    examples = [ln for ln in lines[heading:] if ln.strip().split(" ")[0] == name]
    assert len(examples) >= 2, f"{name} --help shows fewer than two examples:\n{text}"
    assert "--version" in text
    assert "powered by Hydra" not in text and "schema/" not in text, text


@pytest.mark.parametrize("name", SCRIPTS)
def test_version_prints_cuetracks_version(tmp_path, name):
    proc = _run(tmp_path, name, "--version")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"{name} (cuetrack) {md.version('cuetrack')}"


def test_help_after_a_subcommand(tmp_path):
    proc = _run(tmp_path, "cuetrack-import", "caliscope", "--help")
    assert proc.returncode == 0, proc.stderr
    assert "cuetrack-import caliscope" in proc.stdout


def test_hydra_commands_list_their_main_keys_and_groups(tmp_path):
    text = _run(tmp_path, "cuetrack-track", "--help").stdout
    assert "Main keys" in text
    for key in ("sequence", "scene_seed", "seed", "output", "max_frames"):
        assert f"\n  {key} " in text, key
    assert "tracker, source, scenario, viewer" in text
    eval_text = _run(tmp_path, "cuetrack-eval", "--help").stdout
    assert "\n  scene_seed " in eval_text and "\n  metrics " in eval_text


@pytest.mark.parametrize(
    "args, flag_args",
    [
        (["kind=cue"], ["--kind", "cue"]),
    ],
)
def test_argparse_commands_take_key_value_too(tmp_path, args, flag_args):
    by_key = _run(tmp_path, "cuetrack-plugins", *args)
    by_flag = _run(tmp_path, "cuetrack-plugins", *flag_args)
    assert by_key.returncode == 0, by_key.stderr
    assert by_key.stdout == by_flag.stdout and "skin" in by_key.stdout


def test_an_unknown_key_of_an_argparse_command_is_one_line(tmp_path):
    proc = _run(tmp_path, "cuetrack-train-skin", "uci=x.txt", "output=m.npz")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "unknown key 'output'" in proc.stderr and "out" in proc.stderr
