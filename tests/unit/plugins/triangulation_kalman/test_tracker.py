"""The bottom-up baseline on a pasted-face sequence with an outlier, a short and a long gap."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from cuetrack.config.build import BuildContext
from cuetrack.errors import ConfigError
from cuetrack.geometry.triangulation import triangulate_rays
from cuetrack.interfaces import Frame, Tracker
from cuetrack.plugin_host import PluginHost
from cuetrack.vision.face_paste import render_head_views, textured_background
from cuetrack.vision.face_search import FaceSearchConfig, eye_points, match_faces
from cuetrack_plugins.triangulation_kalman.params import TriangulationKalmanParams
from cuetrack_plugins.triangulation_kalman.tracker import (
    TriangulationKalmanTracker,
    constant_velocity_model,
)
from cuetrack_plugins.triangulation_raw.params import TriangulationRawParams
from cuetrack_plugins.triangulation_raw.tracker import TriangulationRawTracker

FPS = 15.0
N_FRAMES = 60
RADIUS = 0.095
OUTLIER = 12  # the face jumps 0.3 m sideways for one frame
SHORT_GAP = range(20, 25)  # 0.33 s without faces: coast
LONG_GAP = range(33, 51)  # 1.2 s without faces: lost after max_coast_s


def head_path(t: np.ndarray) -> np.ndarray:
    """``(N, 3)`` a walk across the view, bobbing and nearing/receding (about 0.25 m/s)."""
    return np.column_stack(
        [-0.3 + 0.18 * t, -0.04 + 0.03 * np.sin(2.0 * t), 1.5 + 0.15 * np.sin(1.2 * t)]
    )


@pytest.fixture(scope="module")
def sequence(stereo_rig, face_template):
    """(frames, truth (N, 3), has_face (N,) bool)."""
    times = np.arange(N_FRAMES) / FPS
    truth = head_path(times)
    rng = np.random.default_rng(7)
    backgrounds = [textured_background(480, 640, rng) for _ in range(2)]
    frames, has_face = [], np.ones(N_FRAMES, dtype=bool)
    for i, t in enumerate(times):
        if i in SHORT_GAP or i in LONG_GAP:
            views = [b.copy() for b in backgrounds]
            has_face[i] = False
        else:
            where = truth[i] + (np.array([0.3, 0.0, 0.0]) if i == OUTLIER else 0.0)
            views = render_head_views(stereo_rig, face_template, where, RADIUS, backgrounds)
        frames.append(Frame(index=i, timestamp=float(t), images=tuple(views)))
    return frames, truth, has_face


def _run(tracker, frames):
    tracker.reset()
    return [tracker.step(f) for f in frames]


@pytest.fixture(scope="module")
def smoothed(stereo_rig, skin_model, sequence):
    tracker = TriangulationKalmanTracker(stereo_rig, TriangulationKalmanParams(), skin_model)
    return _run(tracker, sequence[0])


def test_params_schema_and_plugin_build(stereo_rig):
    assert fields(TriangulationKalmanParams)[0].name == "_name"
    assert TriangulationKalmanParams()._name == "triangulation_kalman"
    registry = PluginHost().registry
    spec = registry.get("tracker", "triangulation_kalman")
    assert spec.schema is TriangulationKalmanParams
    context = BuildContext(registry=registry, rig=stereo_rig)
    tracker = context.build(
        "tracker", "triangulation_kalman", {"_name": "triangulation_kalman", "use_skin_roi": False}
    )
    assert isinstance(tracker, TriangulationKalmanTracker) and isinstance(tracker, Tracker)
    with pytest.raises(ConfigError, match="gate_chi2"):
        context.build("tracker", "triangulation_kalman", {"gate_chi2": 0.0, "use_skin_roi": False})


def test_constant_velocity_model():
    F, Q = constant_velocity_model(0.1, 2.0)
    x = np.array([1.0, 2.0, 3.0, 0.5, -1.0, 0.0])
    np.testing.assert_allclose(F @ x, [1.05, 1.9, 3.0, 0.5, -1.0, 0.0])
    np.testing.assert_allclose(np.diag(Q), [4 * 0.1**4 / 4] * 3 + [4 * 0.1**2] * 3)
    np.testing.assert_allclose(Q, Q.T)


def test_smoothed_track_is_accurate(smoothed, sequence):
    frames, truth, has_face = sequence
    clean = has_face.copy()
    clean[OUTLIER] = False
    est = np.array([e.position for e in smoothed])
    err = np.linalg.norm(est - truth, axis=1)
    assert all(smoothed[i].state == "tracking" for i in np.flatnonzero(clean))
    assert np.mean(err[clean]) < 0.03 and np.max(err[clean]) < 0.08
    assert abs(smoothed[5].radius - RADIUS) < 0.015
    assert np.all(np.isfinite(smoothed[5].velocity))


def test_gate_rejects_the_outlier(smoothed, sequence, stereo_rig, skin_model):
    frames, truth, _ = sequence
    raw = TriangulationRawTracker(stereo_rig, TriangulationRawParams(), skin_model).step(
        frames[OUTLIER]
    )
    assert np.linalg.norm(raw.position - truth[OUTLIER]) > 0.25  # the detection is an outlier
    estimate = smoothed[OUTLIER]
    assert estimate.extra["gated"] == 1.0 and estimate.extra["mahalanobis2"] > 16.27
    assert np.linalg.norm(estimate.position - truth[OUTLIER]) < 0.05


def test_coasts_through_a_short_gap_then_is_lost_then_restarts(smoothed, sequence):
    frames, truth, _ = sequence
    for i in SHORT_GAP:
        assert smoothed[i].state == "tracking" and smoothed[i].extra["coasting"] == 1.0
        assert np.linalg.norm(smoothed[i].position - truth[i]) < 0.08
    last_update = frames[LONG_GAP.start - 1].timestamp
    limit = TriangulationKalmanParams().max_coast_s
    assert SHORT_GAP.stop - SHORT_GAP.start < limit * FPS < LONG_GAP.stop - LONG_GAP.start
    for i in LONG_GAP:
        e = smoothed[i]
        if frames[i].timestamp - last_update <= limit:
            assert e.state == "tracking" and e.has_position
        else:
            assert e.state == "lost" and not e.has_position
    assert smoothed[LONG_GAP.stop - 1].state == "lost"
    back = smoothed[LONG_GAP.stop]
    assert back.state == "tracking" and np.linalg.norm(back.position - truth[LONG_GAP.stop]) < 0.05


def test_raw_tracker_is_the_triangulated_detection(stereo_rig, skin_model, sequence):
    frames, _, has_face = sequence
    params = TriangulationRawParams(centre_offset=False)
    tracker = TriangulationRawTracker(stereo_rig, params, skin_model)
    config = FaceSearchConfig.from_params(params)
    picked = [0, 1, OUTLIER, SHORT_GAP.start, LONG_GAP.stop]
    estimates = _run(tracker, [frames[i] for i in picked])
    for i, estimate in zip(picked, estimates):
        boxes = tracker.search.union(frames[i])
        match = match_faces(stereo_rig, boxes, config)
        if not has_face[i]:
            assert match is None and not estimate.has_position and estimate.state == "lost"
            continue
        centres = np.stack(
            [eye_points(b, FaceSearchConfig.eye_height) for b in match.boxes]
        )  # (C, 1, 2)
        np.testing.assert_allclose(estimate.position, triangulate_rays(stereo_rig, centres)[0])
        assert estimate.state == "tracking" and not np.any(np.isfinite(estimate.velocity))


def test_detecting_until_the_first_face_and_after_reset(stereo_rig, skin_model, sequence):
    frames, truth, _ = sequence
    tracker = TriangulationKalmanTracker(stereo_rig, TriangulationKalmanParams(), skin_model)
    assert tracker.step(frames[SHORT_GAP.start]).state == "detecting"
    first = tracker.step(frames[0])
    assert first.state == "tracking" and np.linalg.norm(first.position - truth[0]) < 0.05
    tracker.reset()
    assert tracker.step(frames[SHORT_GAP.start]).state == "detecting"


def test_irregular_frame_times(stereo_rig, skin_model, sequence):
    """dt comes from the timestamps: dropping frames irregularly keeps the track."""
    frames, truth, _ = sequence
    keep = [0, 1, 2, 4, 5, 8, 9, 10, 13, 14, 15, 16, 19]
    tracker = TriangulationKalmanTracker(stereo_rig, TriangulationKalmanParams(), skin_model)
    estimates = _run(tracker, [frames[i] for i in keep])
    err = [np.linalg.norm(e.position - truth[i]) for i, e in zip(keep, estimates)]
    assert max(err) < 0.06
