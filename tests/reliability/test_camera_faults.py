"""Camera faults: the tracker goes on with the camera that still sees, its cloud widens, it recovers.

The scene is the simulator's ``camera_fault`` scenario (a walk at 1.5-2.3 m; the right camera is
black from 2.0 to 3.2 s, frozen from 4.5 to 5.7 s and missing from 7.0 to 8.2 s) rendered at
320x240 into a sequence folder (formats.md: a missing image is a zero-byte file). The default
particle filter tracks it through the Python API (to read the particle cloud) and through the
installed ``cuetrack-track`` (to check what the user sees).
"""

from __future__ import annotations

import logging
import subprocess
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from cuetrack.cli.common import prepare_plugins
from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.filtering.particle_filter import ParticleFilterTracker
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, Initialisation, TargetInfo
from cuetrack.io.camera_health import CameraHealthConfig
from cuetrack.io.sequence import SequenceFolder
from cuetrack.io.tracks import read_tracks
from cuetrack.runner import RunResult, run_tracker
from cuetrack.sim import compose_config, ensure_sequence
from cuetrack.state import make_states

from .conftest import command, environment

SIZE = {"width": 320, "height": 240}
FAULTS = {f.kind: (f.t0, f.t1) for f in compose_config("camera_fault").scenario.faults}
NORMAL_CM = 10.0  # the clean run's error stays below this (max 7-9 cm over seeds 0-2)


def compose_tracker(rig: Rig, seed: int = 0):
    from hydra import compose, initialize_config_module

    host = prepare_plugins()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        cfg = compose(config_name="track")
    return build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=rig, seed=seed))


@dataclass
class Tracked:
    result: RunResult
    error_cm: np.ndarray  # (F,) distance to the ground truth
    spread_cm: np.ndarray  # (F,) norm of the per-axis std of the particle positions
    warnings: list[str]
    fps: float

    def frames_of(self, t0: float, t1: float) -> slice:
        """Frames with ``t0 <= t < t1``."""
        return slice(int(np.ceil(t0 * self.fps - 1e-9)), int(np.ceil(t1 * self.fps - 1e-9)))


def track(
    sequence: Path, health: CameraHealthConfig | None = None, max_frames: int | None = None
) -> Tracked:
    source = SequenceFolder(sequence)
    tracker = compose_tracker(source.rig)
    spread: list[float] = []

    def cloud(frame: Frame, estimate) -> None:
        states = tracker.states
        spread.append(
            np.nan if states is None else float(np.linalg.norm(states[:, :3].std(axis=0)))
        )

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_tracker(
            tracker, source, on_estimate=cloud, camera_health=health, max_frames=max_frames
        )
    truth = source.groundtruth.xyz[: len(result.frames)]  # every frame has a truth row
    error = 100 * np.linalg.norm(result.positions - truth, axis=1)
    return Tracked(
        result, error, 100 * np.array(spread), [str(w.message) for w in caught], source.fps
    )


@pytest.fixture(scope="module")
def fault_sequence(tmp_path_factory) -> Path:
    return ensure_sequence("camera_fault", seed=0, cache_dir=tmp_path_factory.mktemp("sim"), **SIZE)


@pytest.fixture(scope="module")
def cli_run(fault_sequence, tmp_path_factory):
    """``cuetrack-track sequence=<camera_fault>``, started at once, waited for by its test."""
    work = tmp_path_factory.mktemp("cli")
    proc = subprocess.Popen(
        command("cuetrack-track", f"sequence={fault_sequence}", f"output={work / 'tracks.csv'}"),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=environment(work / "runs"), cwd=work,
    )  # fmt: skip
    yield proc, work / "tracks.csv"
    if proc.poll() is None:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def tracked(fault_sequence, cli_run) -> Tracked:
    return track(fault_sequence)


def test_every_fault_is_reported_once_and_counted(tracked):
    camera = [m for m in tracked.warnings if m.startswith("camera ")]
    assert camera == [
        "camera 1: black images from frame 30 (t=2.00 s); treated as unobserved until it recovers",
        "camera 1: frozen images from frame 68 (t=4.53 s); treated as unobserved until it recovers",
    ]
    unreadable = [m for m in tracked.warnings if "cannot be read" in m]
    assert len(unreadable) == 18 and "right/000105.png" in unreadable[0]
    assert tracked.result.camera_faults == {(1, "black"): 18, (1, "frozen"): 18}


def test_the_tracker_carries_on_through_every_fault(tracked):
    """An estimate on every frame (no loss: each fault is shorter than the loss time)."""
    assert tracked.result.states == ["tracking"] * len(tracked.result.frames)
    assert np.all(np.isfinite(tracked.result.positions))
    before = tracked.error_cm[tracked.frames_of(1.0, FAULTS["black"][0])]
    assert before.max() < NORMAL_CM
    for kind, (t0, t1) in FAULTS.items():
        during = tracked.error_cm[tracked.frames_of(t0, t1)]
        assert during.max() < 60.0, (kind, during.round(1))


def test_the_cloud_widens_during_each_fault(tracked):
    before = np.mean(tracked.spread_cm[tracked.frames_of(1.0, FAULTS["black"][0])])
    for kind, (t0, t1) in FAULTS.items():
        during = np.mean(tracked.spread_cm[tracked.frames_of(t0, t1)])
        assert during > 3 * before, (kind, during, before)


def test_the_error_is_back_to_normal_within_a_second_of_each_fault(tracked):
    ends = sorted(t1 for _, t1 in FAULTS.values())
    nexts = sorted(t0 for t0, _ in FAULTS.values())[1:] + [len(tracked.result.frames) / tracked.fps]
    for t1, t_next in zip(ends, nexts):
        error = tracked.error_cm[tracked.frames_of(t1 + 1.0, t_next)]
        assert error.max() < NORMAL_CM, (t1, error.round(1))


def test_without_the_health_check_a_frozen_camera_drags_the_track_away(fault_sequence, tracked):
    t0, t1 = FAULTS["frozen"]
    unchecked = track(
        fault_sequence, CameraHealthConfig(enabled=False), max_frames=int((t1 + 1.0) * 15)
    )
    window = unchecked.frames_of(t0, t1 + 1.0)
    assert unchecked.result.camera_faults == {}
    assert np.max(unchecked.error_cm[window]) > 3 * np.max(tracked.error_cm[window]), (
        np.max(unchecked.error_cm[window]), np.max(tracked.error_cm[window]))  # fmt: skip


def test_the_command_line_shows_one_line_per_fault_and_a_summary(cli_run):
    proc, out = cli_run
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr
    lines = [ln for ln in stderr.splitlines() if ln.startswith("cuetrack: warning: ")]
    assert "cuetrack: warning: camera 1: black images from frame 30 (t=2.00 s); treated as unobserved " \
           "until it recovers" in lines  # fmt: skip
    assert any(
        ln.startswith("cuetrack: warning: camera 1: frozen images from frame 68") for ln in lines
    )
    assert sum("cannot be read" in ln for ln in lines) == 18
    assert len(lines) == 20
    assert (
        "camera faults (treated as unobserved): camera 1 black 18 frames, camera 1 frozen 18 frames"
        in stdout
    )
    assert "unreadable images skipped: 18" in stdout
    tracks = read_tracks(out)
    assert len(tracks["frame"]) == 150 and set(tracks["state"]) == {"tracking"}


# ----------------------------------------------------------------------------------------------
# every particle impossible


class Blinding:
    """A real (tiny) cue: no information, except on ``blind`` frames where it rules out every
    particle with ``value`` (-inf: zero likelihood; NaN: a broken cue)."""

    name = "blinding"

    def __init__(self, blind: set[int], value: float) -> None:
        self.blind, self.value = blind, value

    def start(self, frame, views, target) -> None:
        pass

    def log_likelihood(self, views, frame) -> np.ndarray:
        return np.full(views.n_particles, self.value if frame.index in self.blind else 0.0)


class StartAt:
    def __init__(self, position: np.ndarray) -> None:
        self.position = position

    def initialise(self, frame, n, rng):
        states = make_states(self.position + rng.normal(0, 0.02, (n, 3)), None, 0.1)
        return Initialisation(states, np.zeros(n), TargetInfo(self.position, 0.1, [None, None]))


def blinded_tracker(value: float, rng: np.random.Generator) -> ParticleFilterTracker:
    from cuetrack.filtering.motion import ConstantVelocityMotion, ConstantVelocityParams
    from cuetrack.filtering.resampling import RESAMPLERS
    from cuetrack.filtering.settings import ParticleFilterSettings

    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    camera = Camera(K, np.zeros(5), 320, 240)
    rig = Rig.stereo(camera, camera, np.eye(3), np.array([-0.2, 0.0, 0.0]))
    return ParticleFilterTracker(
        rig, ConstantVelocityMotion(ConstantVelocityParams(0.05, 0.3, 0.0, 0.05, 0.2, jump_fraction=0.0)), [Blinding({3, 4}, value)],
        StartAt(np.array([0.0, 0.0, 1.5])), RESAMPLERS["systematic"], rng,
        settings=ParticleFilterSettings(n_particles=100),
    )  # fmt: skip


IMAGES = (np.full((240, 320, 3), 100, np.uint8),) * 2


def test_all_particles_impossible_reinitialises_and_never_emits_nan(rng, caplog):
    tracker = blinded_tracker(-np.inf, rng)
    with caplog.at_level(logging.WARNING, logger="cuetrack.filtering.particle_filter"):
        estimates = [tracker.step(Frame(i, i / 10.0, IMAGES)) for i in range(7)]
    assert [e.state for e in estimates] == ["tracking"] * 3 + [
        "lost",
        "lost",
        "tracking",
        "tracking",
    ]
    for e in estimates:
        assert np.all(np.isfinite(e.position)) == (e.state == "tracking")
    assert "frame 3: all particle likelihoods are zero; re-initialising" in caplog.text


def test_a_cue_returning_nan_is_an_error_not_a_nan_estimate(rng):
    """NaN is a cue's bug (interfaces.Cue forbids it): the step fails loudly instead of hiding it."""
    tracker = blinded_tracker(np.nan, rng)
    for i in range(3):
        assert np.all(np.isfinite(tracker.step(Frame(i, i / 10.0, IMAGES)).position))
    from cuetrack.filtering.cue_contract import CueContractError

    with pytest.raises(
        CueContractError, match=r"^cue 'blinding' returned NaN for 100 of 100 particles"
    ):
        tracker.step(Frame(3, 0.3, IMAGES))
