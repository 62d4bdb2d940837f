"""The contract of every other component kind, for every component the installed plugins register.

Motion models, resamplers, initialisers and trackers, each built from its schema's defaults with
a real two-camera rig (``conftest.py``), as the cue contract does for cues: a third party's
component is checked by the same tests (``python -m pytest tests/contract -k random_walk``).
"""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.config.build import BuildContext
from cuetrack.interfaces import Estimate, Frame, Initialisation, Initialiser, MotionModel, Tracker
from cuetrack.plugin_host.host import default_host

REGISTRY = default_host().registry


def build(kind: str, name: str, rig=None, seed: int = 0):
    context = BuildContext(registry=REGISTRY, rig=rig, seed=seed)
    path = "tracker" if kind == "tracker" else f"tracker.{kind}_params.{name}"
    return context.build(kind, name, None, path=path)


def test_every_kind_has_components():
    assert "constant_velocity" in REGISTRY.names("motion")
    assert {"systematic", "multinomial"} <= set(REGISTRY.names("resampler"))
    assert "face_detection" in REGISTRY.names("initialiser")
    assert {"particle_filter", "triangulation_kalman"} <= set(REGISTRY.names("tracker"))


@pytest.mark.parametrize("kind", ["motion", "resampler", "initialiser", "tracker"])
def test_registrations_have_a_one_line_summary(kind):
    for spec in REGISTRY.specs(kind):
        assert spec.summary.strip() and "\n" not in spec.summary, spec.name
        spec.schema()  # every parameter has a default


# --- motion models ---------------------------------------------------------------------------


@pytest.fixture(params=REGISTRY.names("motion"))
def motion(request):
    return build("motion", request.param)


def test_motion_model_is_a_motion_model(motion):
    assert isinstance(motion, MotionModel)


def test_propagate_keeps_the_shape_and_leaves_its_input_alone(motion, scene, rng):
    states = scene.start_states(rng, 200)
    before = states.copy()
    out = motion.propagate(states, 1 / 15, np.random.default_rng(1))
    assert out.shape == (200, 7) and out.dtype == np.float64
    assert np.all(np.isfinite(out))
    np.testing.assert_array_equal(states, before)
    assert out is not states


def test_propagate_draws_only_from_its_generator(motion, scene, rng):
    states = scene.start_states(rng, 100)
    a = motion.propagate(states, 1 / 15, np.random.default_rng(3))
    b = motion.propagate(states, 1 / 15, np.random.default_rng(3))
    c = motion.propagate(states, 1 / 15, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c), "the motion ignores its random generator"


def test_propagate_spreads_more_over_a_longer_step(motion, scene, rng):
    states = np.repeat(scene.start_states(rng, 1), 2000, axis=0)
    short = motion.propagate(states, 1 / 30, np.random.default_rng(5))[:, :3].std(axis=0)
    long = motion.propagate(states, 1.0, np.random.default_rng(5))[:, :3].std(axis=0)
    assert np.all(long > short), (short, long)


# --- resamplers ------------------------------------------------------------------------------


@pytest.fixture(params=REGISTRY.names("resampler"))
def resampler(request):
    return build("resampler", request.param)


def _weights(rng, n: int) -> np.ndarray:
    w = rng.gamma(0.5, size=n)
    w[rng.random(n) < 0.2] = 0.0
    return w / w.sum()


def test_resampler_returns_valid_ancestors(resampler, rng):
    weights = _weights(rng, 300)
    indices = np.asarray(resampler(weights, np.random.default_rng(0)))
    assert indices.shape == (300,) and np.issubdtype(indices.dtype, np.integer)
    assert indices.min() >= 0 and indices.max() < 300
    assert np.all(weights[indices] > 0), "a particle of weight 0 was drawn"


def test_resampler_draws_only_from_its_generator(resampler, rng):
    weights = _weights(rng, 300)
    a = resampler(weights, np.random.default_rng(7))
    b = resampler(weights, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)


def test_resampler_keeps_a_certain_particle(resampler):
    weights = np.zeros(50)
    weights[17] = 1.0
    assert set(np.asarray(resampler(weights, np.random.default_rng(0))).tolist()) == {17}


def test_resampler_is_unbiased(resampler, rng):
    """The mean number of copies of each particle is N w (over many draws: within 5 standard
    errors of the multinomial, the highest-variance scheme)."""
    n, draws = 40, 4000
    weights = _weights(rng, n)
    gen = np.random.default_rng(11)
    counts = np.zeros(n)
    for _ in range(draws):
        counts += np.bincount(resampler(weights, gen), minlength=n)
    mean = counts / draws
    se = np.sqrt(n * weights * (1 - weights) / draws)
    assert np.all(np.abs(mean - n * weights) <= 5 * se + 1e-9)


# --- initialisers ----------------------------------------------------------------------------


@pytest.fixture(params=REGISTRY.names("initialiser"))
def initialiser(request, scene):
    return build("initialiser", request.param, rig=scene.rig)


def test_initialiser_is_an_initialiser(initialiser):
    assert isinstance(initialiser, Initialiser)


def test_nobody_in_black_images_is_found(initialiser, scene, rng):
    black = tuple(np.zeros_like(image) for image in scene.images)
    assert initialiser.initialise(Frame(0, 0.0, black), 50, rng) is None


def test_no_image_at_all_is_nobody(initialiser, scene, rng):
    empty = Frame(0, 0.0, tuple(None for _ in scene.images))
    assert initialiser.initialise(empty, 50, rng) is None


def test_an_initialiser_finds_a_person_facing_the_cameras(facing_scene, rng):
    for name in REGISTRY.names("initialiser"):
        initialiser = build("initialiser", name, rig=facing_scene.rig)
        found = initialiser.initialise(facing_scene.frame(), 64, rng)
        assert isinstance(found, Initialisation), f"initialiser '{name}' found nobody"
        assert found.states.shape == (64, 7) and np.all(np.isfinite(found.states))
        assert found.log_weights.shape == (64,) and np.all(np.isfinite(found.log_weights))
        target = found.target
        assert target.position.shape == (3,) and np.all(np.isfinite(target.position))
        assert len(target.face_boxes) == facing_scene.rig.n_cameras
        assert np.linalg.norm(target.position - facing_scene.head) < 0.3, name


# --- trackers --------------------------------------------------------------------------------


@pytest.fixture(params=REGISTRY.names("tracker"))
def tracker_name(request):
    return request.param


def _run(tracker, frames) -> list[Estimate]:
    return [tracker.step(frame) for frame in frames]


def _frames(scene, n: int, missing_at: int | None = None) -> list[Frame]:
    return [
        Frame(i, i / 15, tuple(None for _ in scene.images) if i == missing_at else scene.images)
        for i in range(n)
    ]


def test_tracker_is_a_tracker(tracker_name, scene):
    assert isinstance(build("tracker", tracker_name, rig=scene.rig), Tracker)


def test_tracker_gives_one_estimate_per_frame(tracker_name, scene):
    tracker = build("tracker", tracker_name, rig=scene.rig)
    estimates = _run(tracker, _frames(scene, 5, missing_at=3))  # frame 3: no camera delivered
    assert len(estimates) == 5
    for estimate in estimates:
        assert isinstance(estimate, Estimate)
        assert estimate.position.shape == (3,)
        assert estimate.has_position or np.all(np.isnan(estimate.position))
        assert isinstance(estimate.state, str) and estimate.state


def test_tracker_is_reproducible_from_its_seed_and_after_reset(tracker_name, scene):
    frames = _frames(scene, 4)
    first = build("tracker", tracker_name, rig=scene.rig, seed=3)
    a = _run(first, frames)
    b = _run(build("tracker", tracker_name, rig=scene.rig, seed=3), frames)
    first.reset()
    c = _run(first, frames)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.position, y.position)
        assert x.state == y.state
    # After reset() the tracker starts afresh (its random stream goes on, so only the start).
    assert c[0].state == a[0].state and c[0].has_position == a[0].has_position
