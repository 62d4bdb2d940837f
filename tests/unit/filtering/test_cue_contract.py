"""The cue contract held at run time: read-only particle views, checked results."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.filtering.cue_contract import CueContractError, check_log_likelihood
from cuetrack.filtering.motion import ConstantVelocityMotion, ConstantVelocityParams
from cuetrack.filtering.particle_filter import ParticleFilterTracker
from cuetrack.filtering.resampling import RESAMPLERS
from cuetrack.filtering.settings import ParticleFilterSettings
from cuetrack.filtering.sir import project_particles
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, Initialisation, TargetInfo
from cuetrack.state import make_states

N = 40
IMAGES = (np.zeros((240, 320, 3), np.uint8),) * 2


def _rig() -> Rig:
    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 320, 240)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


class Probe:
    """A cue whose result (or misdeed) is chosen per test."""

    name = "probe"

    def __init__(self, behaviour):
        self.behaviour = behaviour

    def start(self, frame, views, target):
        pass

    def log_likelihood(self, views, frame):
        return self.behaviour(views)


class StartAt:
    def initialise(self, frame, n, rng):
        states = make_states(np.array([0.0, 0.0, 2.0]) + rng.normal(0, 0.02, (n, 3)), None, 0.1)
        return Initialisation(states, np.zeros(n), TargetInfo(np.zeros(3), 0.1, [None, None]))


def _tracker(cue) -> ParticleFilterTracker:
    return ParticleFilterTracker(
        _rig(),
        ConstantVelocityMotion(
            ConstantVelocityParams(0.05, 0.3, 0.0, 0.05, 0.2, jump_fraction=0.0)
        ),
        [cue],
        StartAt(),
        RESAMPLERS["systematic"],
        np.random.default_rng(0),
        settings=ParticleFilterSettings(n_particles=N),
    )


def test_the_particle_views_are_read_only_and_the_states_stay_the_filters():
    states = make_states(np.tile([0.0, 0.0, 2.0], (N, 1)), None, 0.1)
    views = project_particles(_rig(), states, Frame(0, 0.0, IMAGES))
    for array in (views.states, views.centres, views.radii, views.visible):
        with pytest.raises(ValueError, match="read-only"):
            array[...] = 0
    states[:, 0] += 1.0  # the owner still can
    assert views.states[0, 0] == 1.0


def test_a_cue_writing_into_the_states_is_an_error_and_does_not_move_the_particles():
    def shove(views):
        views.states[:, 0] += 3.0
        return np.zeros(views.n_particles)

    tracker = _tracker(Probe(lambda v: np.zeros(v.n_particles)))
    tracker.step(Frame(0, 0.0, IMAGES))
    before = tracker.states.copy()
    tracker.cues[0] = Probe(shove)
    with pytest.raises(CueContractError, match="^cue 'probe' wrote into the particle views"):
        tracker.step(Frame(1, 0.1, IMAGES))
    assert np.abs(tracker.states[:, 0] - before[:, 0]).max() < 0.5  # moved by the motion only


@pytest.mark.parametrize(
    ("result", "message"),
    [
        (np.float64(0.0), f"cue 'probe' returned shape (), expected ({N},)"),
        (0.0, f"cue 'probe' returned a float, expected an array of shape ({N},)"),
        ([0.0] * N, f"cue 'probe' returned a list, expected an array of shape ({N},)"),
        (np.zeros((1, N)), f"cue 'probe' returned shape (1, {N}), expected ({N},)"),
        (np.zeros(N + 1), f"cue 'probe' returned shape ({N + 1},), expected ({N},)"),
        (np.zeros(N, dtype=np.int64), "cue 'probe' returned dtype int64, expected real floats"),
        (np.zeros(N, dtype=complex), "cue 'probe' returned dtype complex128, expected real floats"),
        (
            np.r_[np.zeros(N - 2), np.nan, np.nan],
            f"cue 'probe' returned NaN for 2 of {N} particles",
        ),
        (np.r_[np.zeros(N - 1), np.inf], f"cue 'probe' returned +inf for 1 of {N} particles"),
    ],
)
def test_a_broken_result_is_one_line_naming_the_cue_and_the_fault(result, message):
    with pytest.raises(CueContractError) as err:
        check_log_likelihood(Probe(None), result, N)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    tracker = _tracker(Probe(lambda v: result))
    with pytest.raises(CueContractError, match="^cue 'probe' returned"):
        tracker.step(Frame(0, 0.0, IMAGES))


def test_minus_inf_rules_particles_out_and_all_minus_inf_starts_over():
    some = np.r_[np.full(N // 2, -np.inf), np.zeros(N - N // 2)]
    assert check_log_likelihood(Probe(None), some, N) is some
    assert _tracker(Probe(lambda v: some)).step(Frame(0, 0.0, IMAGES)).state == "tracking"
    none = _tracker(Probe(lambda v: np.full(v.n_particles, -np.inf)))
    assert none.step(Frame(0, 0.0, IMAGES)).state == "lost"
    assert none.states is None


def test_float32_results_are_accepted():
    result = np.zeros(N, np.float32)
    assert check_log_likelihood(Probe(None), result, N) is result


def test_a_cue_writing_into_the_views_when_started_is_an_error():
    class WritesOnStart(Probe):
        def start(self, frame, views, target):
            views.visible[:] = True

    tracker = _tracker(WritesOnStart(lambda v: np.zeros(v.n_particles)))
    with pytest.raises(CueContractError, match="^cue 'probe' wrote into the particle views"):
        tracker.step(Frame(0, 0.0, IMAGES))
