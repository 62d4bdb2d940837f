"""Options the composed config would ignore, or that contradict each other: one line each."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cuetrack.cli.common import prepare_plugins, validate_command_line
from cuetrack.errors import CuetrackError

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def host():
    return prepare_plugins()


def test_sequence_and_scenario_together_are_refused(host, tmp_path):
    with pytest.raises(CuetrackError, match=r"scenario=occlusion and sequence=.* both given"):
        validate_command_line("track", [f"sequence={tmp_path}", "scenario=occlusion"])
    with pytest.raises(
        CuetrackError, match=r"scenario.duration=2 and sequence=sim:walk both given"
    ):
        validate_command_line("eval", ["sequence=sim:walk", "scenario.duration=2"])
    validate_command_line("eval", ["scenario=occlusion"])  # alone: fine
    validate_command_line("eval", ["sequence=sim:walk"])


def test_parameters_of_a_cue_not_used_are_refused(host):
    with pytest.raises(CuetrackError, match=r"tracker.cue_params.face.size_tolerance: cue 'face'"):
        validate_command_line("track", ["tracker.cue_params.face.size_tolerance=2"])
    validate_command_line(
        "track", ["tracker.cues=[skin,face]", "tracker.cue_params.face.size_tolerance=2"]
    )
    # a refining cue counts as used
    from dataclasses import fields

    outline = next(f.name for f in fields(host.registry.get("cue", "outline").schema))
    validate_command_line("track", [f"tracker.cue_params.outline.{outline}=1"])


def test_parameters_of_a_motion_model_not_selected_are_refused(host):
    names = host.registry.names("motion")
    other = next(n for n in names if n != "constant_velocity")
    spec = host.registry.get("motion", other)
    from dataclasses import fields

    field = next(iter(fields(spec.schema)), None)
    if field is None:
        pytest.skip(f"motion model {other} has no parameters")
    key = f"tracker.motion_params.{other}.{field.name}={field.default}"
    with pytest.raises(CuetrackError, match=f"motion '{other}' is not used"):
        validate_command_line("track", [key])
    validate_command_line("track", [f"tracker.motion={other}", key])


def test_in_a_sweep_a_key_used_by_some_job_is_fine(host):
    validate_command_line(
        "eval",
        ["-m", "tracker.cues=[skin],[skin,face]", "tracker.cue_params.face.size_tolerance=2"],
    )
    with pytest.raises(CuetrackError, match="cue 'face' is not used"):
        validate_command_line(
            "eval",
            ["-m", "tracker.cues=[skin],[body]", "tracker.cue_params.face.size_tolerance=2"],
        )


def test_the_scene_seed_with_a_folder_is_refused(host, tmp_path):
    with pytest.raises(CuetrackError, match="scene_seed applies to scenarios only"):
        validate_command_line("track", [f"sequence={tmp_path}", "scene_seed=3"])
    validate_command_line("eval", ["sequence=sim:walk", "scene_seed=3"])


def test_simulate_refuses_both_seed_names(host):
    with pytest.raises(CuetrackError, match="seed is the older name of scene_seed"):
        validate_command_line("simulate", ["seed=1", "scene_seed=2"])
    validate_command_line("simulate", ["scene_seed=2"])


def test_scene_or_sequence_keys_with_live_cameras_are_refused(host, tmp_path):
    for key in (f"sequence={tmp_path}", "scenario=occlusion", "scene_seed=2", "n_frames=5"):
        with pytest.raises(CuetrackError, match="source=cameras tracks live cameras"):
            validate_command_line("track", ["source=cameras", key])


def test_a_live_camera_option_without_the_camera_source_says_so(host):
    with pytest.raises(CuetrackError, match=r"source.devices is an option of live cameras"):
        validate_command_line("track", ["source.devices=[0,1]"])


def _run(tmp_path: Path, command: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"))
    return subprocess.run(
        [str(BIN / command), *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=300,
    )


def test_simulate_takes_scene_seed_and_warns_about_seed(tmp_path):
    tiny = ["width=64", "height=48", "n_frames=2", "progress=false"]
    new = _run(tmp_path, "cuetrack-simulate", "scene_seed=3", "out=a", *tiny)
    assert new.returncode == 0, new.stderr
    assert "seed 3" in new.stdout and "deprecated" not in new.stderr
    old = _run(tmp_path, "cuetrack-simulate", "seed=3", "out=b", *tiny)
    assert old.returncode == 0, old.stderr
    assert "seed= is deprecated in cuetrack-simulate" in old.stderr
    # the same scene under either name
    assert (tmp_path / "a" / "left").is_dir()
    a = sorted(p.read_bytes() for p in (tmp_path / "a" / "left").iterdir())
    b = sorted(p.read_bytes() for p in (tmp_path / "b" / "left").iterdir())
    assert a == b


def test_a_conflict_is_one_line_and_exit_2(tmp_path):
    proc = _run(tmp_path, "cuetrack-track", f"sequence={tmp_path}", "scenario=occlusion")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("cuetrack: ")
    assert "Traceback" not in proc.stderr


def test_the_eval_sweep_plan_refuses_before_rendering_anything(host):
    from cuetrack.evaluation.sweep import prepare_sweep

    with pytest.raises(CuetrackError, match="both given"):
        prepare_sweep("eval", ["sequence=sim:walk", "scenario=occlusion"], render=False)
    with pytest.raises(CuetrackError, match="tracker.refine_cues was renamed"):
        prepare_sweep("eval", ["-m", "tracker.refine_cues=[],[outline]"], render=False)
