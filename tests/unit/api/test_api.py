"""The Python API (cuetrack.api) on a real rendered scene, with the real registry and Hydra."""

from __future__ import annotations

import numpy as np
import pytest

import cuetrack
from cuetrack.cli.common import prepare_plugins, validate_command_line
from cuetrack.errors import ConfigError, CuetrackError, DataError
from cuetrack.io.tracks import TRACK_COLUMNS, read_tracks

FRAMES = 6


@pytest.fixture(scope="module")
def sequence():
    """The first frames of the walk scene at full size (the face detector needs it), rendered
    once into the simulator's cache."""
    return cuetrack.open_sequence("sim:walk", n_frames=FRAMES)


@pytest.fixture(scope="module")
def tracker(sequence):
    return cuetrack.compose_tracker(["tracker.n_particles=100"], rig=sequence.rig, seed=1)


def test_open_sequence_renders_a_scene_with_ground_truth(sequence):
    assert len(sequence) == FRAMES
    assert sequence.groundtruth is not None
    frame = next(iter(sequence))
    assert frame.images[0].shape == (480, 640, 3)


def test_track_yields_one_estimate_per_frame(sequence, tracker):
    rows = list(tracker.track(sequence))
    assert [r.frame for r in rows] == list(range(FRAMES))
    assert all(r.position.shape == (3,) for r in rows)
    assert {r.state for r in rows} <= {"detecting", "tracking", "lost"}
    assert any(r.has_position for r in rows)


def test_the_same_seed_gives_the_same_run_and_another_seed_another(sequence, tracker):
    a = tracker.run(sequence)
    b = tracker.run(sequence)
    np.testing.assert_array_equal(a.positions, b.positions)
    other = cuetrack.compose_tracker(["tracker.n_particles=100", "seed=2"]).run(sequence)
    assert not np.array_equal(np.nan_to_num(a.positions), np.nan_to_num(other.positions))


def test_run_writes_tracks_csv_in_the_shared_format(sequence, tracker, tmp_path):
    out = tmp_path / "tracks.csv"
    result = tracker.run(sequence, output=out)
    assert result.output == out
    header = out.read_text().splitlines()[0].split(",")
    assert tuple(header) == TRACK_COLUMNS
    columns = read_tracks(out)
    np.testing.assert_array_equal(columns["frame"], result.frames)
    np.testing.assert_allclose(
        np.stack([columns["x"], columns["y"], columns["z"]], axis=1), result.positions, atol=1e-6
    )
    with pytest.raises(ConfigError, match="exists; choose another output"):
        tracker.run(sequence, output=out)
    with pytest.raises(DataError, match="output="):
        tracker.run(sequence, output=sequence.path / "tracks.csv")


def test_stopping_early_leaves_no_tracks_file(sequence, tracker, tmp_path):
    out = tmp_path / "early.csv"
    for row in tracker.track(sequence, output=out):
        if row.frame == 2:
            break
    assert not out.exists()


def test_evaluate_a_run_and_its_file_alike(sequence, tracker, tmp_path):
    out = tmp_path / "tracks.csv"
    result = tracker.run(sequence, output=out)
    from cuetrack.evaluation.run_metrics import evaluate_run

    expected = evaluate_run(
        result.frames, result.positions, sequence.groundtruth, result.timestamps
    )
    assert cuetrack.evaluate(result, sequence) == expected
    from_file = cuetrack.evaluate(out, sequence)
    assert from_file["mean_error_cm"] == pytest.approx(expected["mean_error_cm"], abs=1e-3)
    assert np.isfinite(expected["mean_error_cm"])


@pytest.mark.parametrize(
    "overrides",
    [
        ["tracker.n_particle=3"],
        ["tracker.refine_cues=[]"],
        ["tracker=nope"],
        ["tracker.cue_params.face.size_tolerance=2"],
    ],
)
def test_compose_errors_are_the_command_lines(overrides):
    prepare_plugins()
    with pytest.raises(CuetrackError) as command_line:
        validate_command_line("track", overrides)
    with pytest.raises(ConfigError) as api:
        cuetrack.compose_tracker(overrides)
    assert str(api.value) == str(command_line.value)
    assert "\n" not in str(api.value)


def test_keys_that_are_not_the_trackers_are_refused():
    with pytest.raises(ConfigError, match=r"sequence=x: not a tracker key, a run's"):
        cuetrack.compose_tracker(["sequence=x"])
    with pytest.raises(ConfigError, match=r"tracker.n_particles=3\?"):
        cuetrack.compose_tracker(["n_particles=3"])
    with pytest.raises(ConfigError, match="both given"):
        cuetrack.compose_tracker(["tracker=particle_filter"], name="triangulation_kalman")


def test_a_value_the_tracker_refuses_fails_at_compose_with_a_rig(sequence):
    with pytest.raises(ConfigError, match="tracker.n_particles must be >= 1"):
        cuetrack.compose_tracker(["tracker.n_particles=0"], rig=sequence.rig)


def test_name_selects_the_tracker(sequence):
    baseline = cuetrack.compose_tracker(name="triangulation_kalman")
    assert baseline.name == "triangulation_kalman"
    assert len(baseline.run(sequence, max_frames=2).frames) == 2


def test_open_sequence_refuses_what_a_folder_cannot_take(tmp_path):
    with pytest.raises(ConfigError, match="scene_seed applies to simulated scenes"):
        cuetrack.open_sequence(tmp_path, scene_seed=3)
    with pytest.raises(DataError):
        cuetrack.open_sequence(tmp_path / "missing")
    with pytest.raises(ConfigError, match="unknown scene family"):
        cuetrack.open_sequence("family:nope")
