"""The production skin, body and stereo cues against per-particle references and the full image.

``benchmarks/reference_cues.py`` codes Eqs. 12-18 the usual way (a Python loop over particles,
``cv2.calcHist`` and ``cv2.compareHist``); the production cues must give the same log likelihoods
on the same particles and images, whichever kernels run (compiled or numpy), and whatever part of
the image the per-frame caches converted.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from cuetrack.config.build import BuildContext
from cuetrack.filtering.particle_filter import project_particles
from cuetrack.interfaces import Frame
from cuetrack.plugin_host import PluginHost
from cuetrack.sim.true_target import true_target
from cuetrack.state import make_states
from cuetrack.vision import kernels
from cuetrack.vision.colour import HsvBinning, frame_bins_lazy, frame_hsv
from cuetrack_plugins.stereo import kernels as stereo_kernels

REFERENCE = Path(__file__).resolve().parents[3] / "benchmarks" / "reference_cues.py"
KERNELS = ["numpy", "numba"]


def load_reference():
    spec = importlib.util.spec_from_file_location("reference_cues", REFERENCE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(params=KERNELS)
def kernel_path(request, monkeypatch):
    """Run the test with the compiled kernels and with their numpy twins."""
    if request.param == "numba" and not kernels.HAVE_NUMBA:
        pytest.skip("numba is not installed (optional extra 'fast')")
    monkeypatch.setattr(kernels, "ENABLED", request.param == "numba")
    return request.param


@pytest.fixture(scope="module")
def scene():
    """The first frame of the simulator's walk at 320 x 240, its rig and the true head."""
    from cuetrack.sim import SimulatedSource

    source = SimulatedSource("walk", seed=0, n_frames=1, width=320, height=240)
    truth = np.asarray(source.truth_at(0), dtype=np.float64)
    return source.rig, tuple(source.frame(0).images), truth[:3], float(truth[3])


def particles(head, radius, n=120, seed=7):
    """Most near the head, some far off, behind a camera, partly outside the images, odd radii."""
    rng = np.random.default_rng(seed)
    pos = head + rng.normal(0.0, 0.12, (n, 3))
    states = make_states(pos, np.zeros((n, 3)), np.clip(rng.normal(radius, 0.03, n), 0.02, None))
    states[0, 0:3] = (0.0, 0.0, -1.0)
    states[1, 0:3] = (5.0, 0.0, 2.4)
    states[2, 6] = 1e-4
    states[3, 6] = 1.5
    states[4, 0:3] = head + (0.0, 0.6, 0.0)  # torso region below the bottom of the images
    return states


def build(name, rig, params=None):
    return BuildContext(PluginHost().registry, rig=rig).build("cue", name, params or {})


def test_skin_cue_equals_the_per_particle_reference(scene, kernel_path):
    rig, images, head, radius = scene
    cue = build("skin", rig)
    frame = Frame(0, 0.0, images)
    views = project_particles(rig, particles(head, radius), frame)
    expected = load_reference().skin_log_likelihood(cue, views, Frame(0, 0.0, images))
    got = cue.log_likelihood(views, frame)
    assert np.ptp(expected) > 1.0  # the particles see skin and background
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)


def test_body_cue_equals_the_calchist_comparehist_reference(scene, kernel_path):
    rig, images, head, radius = scene
    cue = build("body", rig)
    frame = Frame(0, 0.0, images)
    views = project_particles(rig, particles(head, radius), frame)
    cue.start(frame, views, true_target(rig, head, radius))
    assert all(t is not None for t in cue.targets)
    expected = load_reference().body_log_likelihood(cue, views, Frame(0, 0.0, images))
    got = cue.log_likelihood(views, frame)
    assert np.ptp(expected) > 1.0
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)


def test_reference_histogram_is_eq_12_of_the_production_bins(scene):
    """The reference's calcHist bins are the production binning (bin for bin, on every pixel)."""
    rig, images, head, radius = scene
    import cv2

    hsv = cv2.cvtColor(images[0], cv2.COLOR_BGR2HSV)
    cue = build("body", rig)
    centres, radii, _ = rig.project(head[None, :], np.array([radius]))
    counts = load_reference().torso_histogram(
        hsv, centres[0, 0, 0], centres[0, 0, 1], radii[0, 0], cue
    )
    hist, valid = cue.histograms(Frame(0, 0.0, images), 0, centres[0], radii[0])
    assert valid[0]
    np.testing.assert_allclose(
        counts.astype(np.float64) / counts.sum(), hist[0], rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("name", ["skin", "body", "stereo"])
def test_results_do_not_depend_on_the_converted_region(scene, kernel_path, name, monkeypatch):
    """Region-restricted conversion gives the log likelihoods of the fully converted image."""
    rig, images, head, radius = scene
    cue = build(name, rig)
    states = particles(head, radius)
    start = Frame(0, 0.0, images)
    cue.start(start, project_particles(rig, states, start), true_target(rig, head, radius))
    restricted = Frame(0, 0.0, images)
    got = cue.log_likelihood(project_particles(rig, states, restricted), restricted)

    full = Frame(0, 0.0, images)
    binning = HsvBinning()
    for cam in range(rig.n_cameras):  # the whole image converted and binned before the cue runs
        frame_hsv(full, cam)
        frame_bins_lazy(full, cam, binning).full()
    # and the stereo cue's grey crop is the whole image
    monkeypatch.setattr(stereo_kernels, "patch_box", lambda uv0, axes, offsets, w, h: (0, h, 0, w))
    expected = cue.log_likelihood(project_particles(rig, states, full), full)
    np.testing.assert_array_equal(got, expected)
    assert (
        frame_bins_lazy(restricted, 0, binning).box
        != (0, images[0].shape[0], 0, images[0].shape[1])
        or name == "stereo"
    )


@pytest.mark.parametrize("surface", ["plane", "sphere"])
def test_stereo_cue_same_with_both_kernel_paths(scene, monkeypatch, surface):
    if not kernels.HAVE_NUMBA:
        pytest.skip("numba is not installed (optional extra 'fast')")
    rig, images, head, radius = scene
    cue = build("stereo", rig, {"surface": surface})
    states = particles(head, radius)
    results = []
    for enabled in (True, False):
        monkeypatch.setattr(kernels, "ENABLED", enabled)
        frame = Frame(0, 0.0, images)
        results.append(cue.log_likelihood(project_particles(rig, states, frame), frame))
    assert np.ptp(results[1]) > 1.0
    np.testing.assert_allclose(results[0], results[1], rtol=0, atol=1e-9)
