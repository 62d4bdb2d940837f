"""The particle filter's old flat keys (before the nested settings) name their new key."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from cuetrack.cli.common import prepare_plugins, validate_command_line
from cuetrack.config.renamed import RENAMED_TRACKER_KEYS, check_renamed_keys, renamed_hint
from cuetrack.errors import ConfigError, CuetrackError

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def host():
    return prepare_plugins()


@pytest.fixture(scope="module")
def default_track(host):
    from cuetrack.config.compose import compose_config

    return compose_config("track", [])


@pytest.mark.parametrize("old, new", sorted(RENAMED_TRACKER_KEYS.items()))
def test_every_new_key_exists_and_no_old_one_does(default_track, old, new):
    assert OmegaConf.select(default_track, new, default="<missing>") != "<missing>", new
    if old != "tracker.reacquire":  # a group of the same name today
        assert OmegaConf.select(default_track, old, default="<missing>") == "<missing>", old


@pytest.mark.parametrize("old, new", sorted(RENAMED_TRACKER_KEYS.items()))
def test_an_old_key_on_the_command_line_names_the_new_one(host, old, new):
    with pytest.raises(CuetrackError, match=f"{old} was renamed to {new}"):
        validate_command_line("track", [f"{old}=1"])


def test_prefixes_and_sweeps_are_caught_too(host):
    for override in (
        "+tracker.refine_cues=[]",
        "~tracker.refine_cues",
        "tracker.refine_layers=1,2",
    ):
        with pytest.raises(ConfigError, match="tracker.refine"):
            check_renamed_keys([override])
    with pytest.raises(CuetrackError, match="tracker.refine.layers"):
        validate_command_line("eval", ["-m", "tracker.refine_layers=1,2"])


def test_the_new_group_value_of_reacquire_is_not_refused(host):
    check_renamed_keys(["tracker.reacquire={enabled: false}"])
    validate_command_line("track", ["tracker.reacquire.enabled=false"])
    with pytest.raises(ConfigError, match="tracker.reacquire.enabled=false"):
        check_renamed_keys(["tracker.reacquire=false"])


def test_a_hydra_message_about_an_old_key_gets_the_hint():
    text = "Key 'refine_cues' not in 'ParticleFilterParams' full_key: tracker.refine_cues"
    assert renamed_hint(text) == "; tracker.refine_cues was renamed to tracker.refine.cues"
    assert renamed_hint("Key 'n_particle' not in 'ParticleFilterParams'") == ""


def test_the_command_exits_2_with_one_line(tmp_path):
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"))
    proc = subprocess.run(
        [str(BIN / "cuetrack-track"), "tracker.refine_cues=[]"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == (
        "cuetrack: tracker.refine_cues was renamed to tracker.refine.cues (the particle "
        "filter's settings are grouped now): write tracker.refine.cues=[]"
    )
    assert not (tmp_path / "runs").exists()
