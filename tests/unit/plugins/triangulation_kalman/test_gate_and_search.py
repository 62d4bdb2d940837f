"""The baseline's gate (filterpy as the oracle), its whole-image fallback, its search near the
prediction and the undistortion of the detections, on real face pixels pasted at known points."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame
from cuetrack.vision.face_paste import (
    face_point_of_head,
    paste_face,
    render_head_views,
    textured_background,
)
from cuetrack.vision.face_search import FaceSearch, FaceSearchConfig
from cuetrack_plugins.triangulation_kalman.params import TriangulationKalmanParams
from cuetrack_plugins.triangulation_kalman.tracker import (
    TriangulationKalmanTracker,
    constant_velocity_model,
)
from cuetrack_plugins.triangulation_raw.params import TriangulationRawParams
from cuetrack_plugins.triangulation_raw.tracker import TriangulationRawTracker

FPS = 15.0
RADIUS = 0.095
N_FRAMES = 24
POSTER_FRAMES = range(10, 18)  # a second face (a poster) 1 m behind and 0.5 m beside the person
ALONE = range(12, 15)  # ... while the person's own face is not seen: only the poster is found
POSTER = np.array([0.5, -0.05, 2.5])


def head_path(t: np.ndarray) -> np.ndarray:
    return np.column_stack([-0.2 + 0.2 * t, -0.03 + 0.02 * np.sin(2.0 * t), 1.5 - 0.1 * t])


@pytest.fixture(scope="module")
def backgrounds():
    rng = np.random.default_rng(11)
    return [textured_background(480, 640, rng) for _ in range(2)]


@pytest.fixture(scope="module")
def poster_sequence(stereo_rig, face_template, poster_template, backgrounds):
    """(frames, truth (N, 3)): the person's face, the poster in POSTER_FRAMES, the person's face
    absent in ALONE."""
    times = np.arange(N_FRAMES) / FPS
    truth = head_path(times)
    frames = []
    for i, t in enumerate(times):
        views = [b.copy() for b in backgrounds]
        if i in POSTER_FRAMES:
            views = render_head_views(stereo_rig, poster_template, POSTER, RADIUS, views)
        if i not in ALONE:
            views = render_head_views(stereo_rig, face_template, truth[i], RADIUS, views)
        frames.append(Frame(index=i, timestamp=float(t), images=tuple(views)))
    return frames, truth


def test_a_far_face_outside_the_gate_is_not_followed(stereo_rig, skin_model, poster_sequence):
    frames, truth = poster_sequence
    params = TriangulationKalmanParams()
    tracker = TriangulationKalmanTracker(stereo_rig, params, skin_model)
    estimates = [tracker.step(f) for f in frames]
    raw = TriangulationRawTracker(stereo_rig, TriangulationRawParams(), skin_model)
    for i in ALONE:  # the only face found is the poster...
        seen = raw.step(frames[i])
        assert np.linalg.norm(seen.position - POSTER) < 0.1
        e = estimates[i]  # ... and the track coasts past it
        assert e.extra["gated"] == 1.0 and e.extra["coasting"] == 1.0
        assert e.extra["mahalanobis2"] > 5 * params.gate_chi2
        assert np.linalg.norm(e.position - truth[i]) < 0.05
    for i in set(POSTER_FRAMES) - set(ALONE):  # both faces: the one inside the gate updates
        assert estimates[i].extra["coasting"] == 0.0
        assert np.linalg.norm(estimates[i].position - truth[i]) < 0.04


def test_the_filter_matches_filterpy_step_by_step(stereo_rig, skin_model, poster_sequence):
    """An independent filterpy filter fed the accepted measurements reproduces the track, and
    its innovation distance of the rejected poster is the tracker's ``mahalanobis2``."""
    frames, _ = poster_sequence
    params = TriangulationKalmanParams(near_search=False)  # the raw tracker's boxes
    tracker = TriangulationKalmanTracker(stereo_rig, params, skin_model)
    raw = TriangulationRawTracker(stereo_rig, TriangulationRawParams(), skin_model)
    oracle = None
    for i, frame in enumerate(frames):
        estimate = tracker.step(frame)
        match, _ = raw.search.find(frame, stereo_rig)
        R = match.covariance(params.centre_std, params.measurement_std)
        if oracle is None:
            oracle = KalmanFilter(dim_x=6, dim_z=3)
            oracle.x = np.concatenate([match.position, np.zeros(3)])[:, None]
            oracle.P = np.zeros((6, 6))
            oracle.P[:3, :3] = R
            oracle.P[3:, 3:] = params.initial_velocity_std**2 * np.eye(3)
            oracle.H = np.hstack([np.eye(3), np.zeros((3, 3))])
        else:
            F, Q = constant_velocity_model(1.0 / FPS, params.accel_std)
            oracle.predict(F=F, Q=Q)
            if i in ALONE:  # the poster: innovation distance from filterpy's own S
                y = match.position[:, None] - oracle.H @ oracle.x
                S = oracle.H @ oracle.P @ oracle.H.T + R
                d2 = (y.T @ np.linalg.inv(S) @ y).item()
                assert d2 > params.gate_chi2
                assert estimate.extra["mahalanobis2"] == pytest.approx(d2, rel=1e-6)
            else:
                if i in POSTER_FRAMES:  # two faces: the person's is the one inside the gate
                    match = min(
                        _matches(stereo_rig, raw, frame),
                        key=lambda m: np.linalg.norm(m.position - oracle.x[:3, 0]),
                    )
                    R = match.covariance(params.centre_std, params.measurement_std)
                oracle.update(match.position, R=R)
        np.testing.assert_allclose(estimate.position, oracle.x[:3, 0], atol=1e-9)
        np.testing.assert_allclose(estimate.velocity, oracle.x[3:, 0], atol=1e-9)


def _matches(rig, raw, frame):
    from cuetrack.vision.face_search import valid_matches

    return valid_matches(rig, raw.search.full(frame), raw.config)


@pytest.fixture(scope="module")
def mismatched_colour_sequence(stereo_rig, face_template, backgrounds):
    """(frames, truth): the right camera sees the face without skin colour (grey), as a camera
    whose colour response the skin model does not fit."""
    times = np.arange(8) / FPS
    truth = head_path(times)
    grey = face_template.grey()
    frames = []
    for i, t in enumerate(times):
        colour = render_head_views(stereo_rig, face_template, truth[i], RADIUS, backgrounds)
        no_skin = render_head_views(stereo_rig, grey, truth[i], RADIUS, backgrounds)
        frames.append(Frame(index=i, timestamp=float(t), images=(colour[0], no_skin[1])))
    return frames, truth


def test_the_skin_gate_misses_the_face_the_whole_image_has(
    stereo_rig, skin_model, mismatched_colour_sequence
):
    frames, truth = mismatched_colour_sequence
    gated = FaceSearch(FaceSearchConfig(use_skin_roi=True), skin_model=skin_model)
    whole = FaceSearch(FaceSearchConfig())  # the default: the whole image
    for frame in frames:
        assert len(gated.boxes(frame)[0]) >= 1 and len(gated.boxes(frame)[1]) == 0
        assert all(len(b) >= 1 for b in whole.boxes(frame))
    for fallback in (True, False):
        gate = {"use_skin_roi": True, "whole_image_fallback": fallback}
        for tracker in (
            TriangulationKalmanTracker(stereo_rig, TriangulationKalmanParams(**gate), skin_model),
            TriangulationRawTracker(stereo_rig, TriangulationRawParams(**gate), skin_model),
        ):
            estimates = [tracker.step(f) for f in frames]
            if fallback:
                errors = [np.linalg.norm(e.position - t) for e, t in zip(estimates, truth)]
                assert max(errors) < 0.05, (type(tracker).__name__, errors)
            else:  # the paper's skin-gated search alone never finds it
                assert not any(e.has_position for e in estimates)


def test_the_search_near_the_prediction_finds_what_the_full_search_finds(
    stereo_rig, skin_model, poster_sequence
):
    frames, truth = poster_sequence
    near = TriangulationKalmanTracker(stereo_rig, TriangulationKalmanParams(), skin_model)
    full = TriangulationKalmanTracker(
        stereo_rig, TriangulationKalmanParams(near_search=False), skin_model
    )
    clean = [i for i in range(1, N_FRAMES) if i not in POSTER_FRAMES]
    a = [near.step(f) for f in frames]
    b = [full.step(f) for f in frames]
    found_near = [i for i in clean if a[i].extra["search"] == 0.0]
    assert len(found_near) >= 0.8 * len(clean)
    assert all(b[i].extra["search"] == 1.0 for i in clean)
    # Both find the face to within 4 cm in every frame, and agree to 2 cm on average: MTCNN's
    # landmarks on the resized near window move by up to about a pixel and a half (3.4 cm of
    # depth at 1.3 m with this 20 cm baseline; a mean 1.0 cm near, 0.5 cm over the whole image).
    for i in clean:
        assert np.linalg.norm(a[i].position - truth[i]) < 0.04
        assert np.linalg.norm(b[i].position - truth[i]) < 0.04
    assert np.mean([np.linalg.norm(a[i].position - b[i].position) for i in clean]) < 0.02


@pytest.fixture(scope="module")
def distorted_rig() -> Rig:
    """Two wide-angle 640x480 cameras 30 cm apart, strong barrel distortion (k1 -0.35, k2 0.12)."""
    K = np.array([[420.0, 0, 322.0], [0, 420.0, 236.0], [0, 0, 1]])
    cam = Camera(K, np.array([-0.35, 0.12, 0.001, -0.001, 0.0]), 640, 480)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.3, 0.0, 0.0]))


def distorted_views(rig: Rig, template, head: np.ndarray, backgrounds) -> tuple[np.ndarray, ...]:
    """The face pasted where the lens puts it, as wide as the lens makes it there (the distance
    between the projections of its left and right edges)."""
    face_point = face_point_of_head(rig, head, RADIUS)
    views = []
    for c, background in enumerate(backgrounds):
        sideways = RADIUS * rig.R[c][0]  # the camera's x axis in reference coordinates
        points = np.stack([face_point, face_point - sideways, face_point + sideways])
        centre, left, right = rig.project(points)[0][c]
        views.append(paste_face(background, template, centre, float(np.linalg.norm(right - left))))
    return tuple(views)


def test_detections_are_undistorted_before_triangulating(distorted_rig, skin_model, face_template):
    """Faces near the image corners of a strongly distorted pair triangulate to the right point;
    the same boxes taken as undistorted pixels miss it by decimetres."""
    rng = np.random.default_rng(5)
    backgrounds = [textured_background(480, 640, rng) for _ in range(2)]
    heads = np.array([[-0.55, -0.35, 1.3], [0.75, 0.35, 1.4], [0.1, 0.0, 1.6]])
    tracker = TriangulationRawTracker(distorted_rig, TriangulationRawParams(), skin_model)
    no_lens = Rig.stereo(
        *(Camera(c.K, np.zeros(5), c.width, c.height) for c in distorted_rig.cameras),
        distorted_rig.R[1],
        distorted_rig.T[1],
    )
    naive = TriangulationRawTracker(
        no_lens, TriangulationRawParams(max_reprojection_error=10.0), skin_model
    )
    centres, _, _ = distorted_rig.project(heads)
    assert np.max(np.abs(centres[..., 0] - 320)) > 200  # far off-centre, where distortion is strong
    for i, head in enumerate(heads):
        views = distorted_views(distorted_rig, face_template, head, backgrounds)
        estimate = tracker.step(Frame(i, i / FPS, views))
        assert np.linalg.norm(estimate.position - head) < 0.03, (head, estimate.position)
        if i < 2:  # the corners
            wrong = naive.step(Frame(i, i / FPS, views))
            assert not wrong.has_position or np.linalg.norm(wrong.position - head) > 0.08
