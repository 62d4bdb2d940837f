"""The contract every registered cue keeps, checked for every cue the installed plugins register.

The list of cues is the default :class:`~cuetrack.plugin_host.PluginHost`'s registry, so a
third-party cue that is pip-installed (``tests/example_plugin``, or your own) is checked by the
same tests as cuetrack's own, with no change here:

    python -m pytest tests/contract -k edge

Each cue is built from its schema's defaults with a real two-camera rig and runs on ray-cast
images of a person (``conftest.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cuetrack.config.build import BuildContext, to_params
from cuetrack.interfaces import Cue, HeadLocalisingCue
from cuetrack.plugin_host.host import default_host
from cuetrack.state import make_states

REGISTRY = default_host().registry
CUE_NAMES = REGISTRY.names("cue")

# Cues expected to score the true head above a head 0.5 m away, and in which directions, on the
# contract scenes. cuetrack's own are listed here; any other cue opts in to the image-plane
# directions with a class attribute ``localises_head = True`` (the optional capability
# :class:`cuetrack.interfaces.HeadLocalisingCue`, as the example plugin's ``edge`` does), so a third party needs no change here. Cues not marked (a prior, a cue that needs
# motion) are not checked for it.
IMAGE_PLANE = "image-plane"  # 0.5 m left, right, up and down: the head moves in the images
DEPTH = "depth"  # 0.5 m nearer and farther: the head moves along the cameras' axes
LOCALISING_CUES = {
    "skin": IMAGE_PLANE,
    "body": IMAGE_PLANE,
    "stereo": DEPTH,
    "outline": IMAGE_PLANE,
}
# The stereo cue compares cameras with each other: it fixes depth, but a particle on the shirt at
# the right depth is as consistent as one on the head, so it is not marked for the image plane.
DISPLACEMENTS_M = {
    IMAGE_PLANE: [(0.5, 0.0, 0.0), (-0.5, 0.0, 0.0), (0.0, -0.5, 0.0), (0.0, 0.5, 0.0)],
    DEPTH: [(0.0, 0.0, -0.5), (0.0, 0.0, 0.5)],
}


def build_cue(name: str, rig):
    spec = REGISTRY.get("cue", name)
    where = f"tracker.cue_params.{name}"
    context = BuildContext(registry=REGISTRY, rig=rig, seed=0, path=where)
    return spec.factory(to_params(spec.schema, None, where), context)


@pytest.fixture(params=CUE_NAMES)
def cue_name(request) -> str:
    return request.param


@pytest.fixture
def started(cue_name, scene, rng):
    """The cue, built from its defaults and started on the scene's first frame."""
    cue = build_cue(cue_name, scene.rig)
    frame = scene.frame()
    cue.start(frame, scene.views(scene.start_states(rng), frame), scene.target())
    return cue


def test_registry_has_cues():
    assert {"skin", "body", "stereo"} <= set(CUE_NAMES)


def test_registration_has_summary_and_dataclass_schema(cue_name):
    spec = REGISTRY.get("cue", cue_name)
    assert spec.summary.strip() and "\n" not in spec.summary
    assert dataclasses.is_dataclass(spec.schema)
    defaults = spec.schema()  # every parameter has a default
    assert all(
        f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        for f in dataclasses.fields(defaults)
    )


def test_builds_a_cue(cue_name, scene):
    cue = build_cue(cue_name, scene.rig)
    assert isinstance(cue, Cue)
    assert callable(cue.start) and callable(cue.log_likelihood)


@pytest.mark.parametrize(
    "missing", [None, 0, 1], ids=["both-images", "no-left-image", "no-right-image"]
)
def test_many_awkward_particles_give_finite_float64(started, scene, rng, missing):
    states = scene.awkward_states(rng, 300)
    frame = scene.frame(missing=missing)
    out = started.log_likelihood(scene.views(states, frame), frame)
    assert isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (300,)
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize(
    "position",
    [(0.05, -0.05, 2.4), (0.0, 0.0, -1.0), (5.0, 0.0, 2.4), (0.0, 0.0, 0.02)],
    ids=["at-head", "behind-cameras", "outside-images", "touching-camera"],
)
@pytest.mark.parametrize("missing", [None, 1], ids=["both-images", "no-right-image"])
def test_one_particle_gives_finite_float64(started, scene, position, missing):
    frame = scene.frame(missing=missing)
    out = started.log_likelihood(
        scene.views(make_states(np.array([position]), radius=0.1), frame), frame
    )
    assert isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (1,)
    assert np.all(np.isfinite(out))


def test_no_particle_visible_anywhere(started, scene):
    states = make_states(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -2.0]]), radius=0.1)
    frame = scene.frame()
    out = started.log_likelihood(scene.views(states, frame), frame)
    assert out.shape == (2,) and np.all(np.isfinite(out))


def test_deterministic(cue_name, scene, rng):
    states = scene.awkward_states(rng, 300)
    results = []
    for _ in range(2):  # a fresh cue and a fresh frame each time
        cue = build_cue(cue_name, scene.rig)
        frame = scene.frame()
        cue.start(
            frame, scene.views(scene.start_states(np.random.default_rng(7)), frame), scene.target()
        )
        views = scene.views(states, frame)
        results.append(cue.log_likelihood(views, frame))
        results.append(cue.log_likelihood(views, frame))  # again on the same frame (its cache warm)
    for other in results[1:]:
        np.testing.assert_array_equal(other, results[0])


def test_does_not_modify_views(started, scene, rng):
    frame = scene.frame()
    views = scene.views(scene.awkward_states(rng, 300), frame)
    before = [a.copy() for a in (views.states, views.centres, views.radii, views.visible)]
    started.log_likelihood(views, frame)
    after = (views.states, views.centres, views.radii, views.visible)
    for b, a in zip(before, after):
        np.testing.assert_array_equal(a, b)


def test_permutation_equivariant(started, scene, rng):
    states = scene.awkward_states(rng, 300)
    order = rng.permutation(300)
    frame = scene.frame()
    plain = started.log_likelihood(scene.views(states, frame), frame)
    frame = scene.frame()
    shuffled = started.log_likelihood(scene.views(states[order], frame), frame)
    np.testing.assert_allclose(shuffled, plain[order], rtol=1e-9, atol=1e-9)


def test_true_head_beats_a_head_half_a_metre_away(cue_name, started, scene):
    declared = isinstance(started, HeadLocalisingCue) and started.localises_head is True
    kind = LOCALISING_CUES.get(cue_name) or (IMAGE_PLANE if declared else None)
    if kind is None:
        pytest.skip(f"cue '{cue_name}' does not declare localises_head = True")
    offsets = np.array(DISPLACEMENTS_M[kind])
    positions = np.vstack([scene.head, scene.head + offsets])
    frame = scene.frame()
    out = started.log_likelihood(
        scene.views(make_states(positions, radius=scene.radius), frame), frame
    )
    labels = ["truth", *(str(tuple(float(x) for x in o)) for o in offsets)]
    assert np.all(out[0] > out[1:]), dict(zip(labels, out.round(3)))


def test_result_passes_the_particle_filters_run_time_check(started, scene, rng):
    """The filter checks every result (cuetrack.filtering.cue_contract); a cue must pass it."""
    from cuetrack.filtering.cue_contract import check_log_likelihood

    frame = scene.frame()
    views = scene.views(scene.awkward_states(rng, 300), frame)
    result = started.log_likelihood(views, frame)
    assert check_log_likelihood(started, result, 300) is result
