"""The face_detection initialiser (paper Sec. 6) on real face pixels pasted into a known rig."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.config.build import BuildContext
from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, Initialisation, Initialiser
from cuetrack.plugin_host import PluginHost
from cuetrack.vision.face_paste import paste_face, render_head_views, textured_background
from cuetrack_plugins.face_detection.initialiser import (
    FaceDetectionInitialiser,
    draw_particles,
    inside_border,
)
from cuetrack_plugins.face_detection.params import FaceDetectionParams

HEAD = np.array([0.06, -0.04, 1.4])
RADIUS = 0.095


def _frame(views) -> Frame:
    return Frame(index=0, timestamp=0.0, images=tuple(views))


def _backgrounds(rig, seed=1):
    rng = np.random.default_rng(seed)
    return [textured_background(c.height, c.width, rng) for c in rig.cameras]


def test_registered_and_built_through_the_plugin_host(stereo_rig):
    registry = PluginHost().registry
    spec = registry.get("initialiser", "face_detection")
    assert spec.schema is FaceDetectionParams and spec.provider == "face_detection"
    context = BuildContext(registry=registry, rig=stereo_rig, path="tracker.initialiser")
    built = context.build(
        "initialiser", "face_detection", {"use_skin_roi": False, "position_std": 0.02}
    )
    assert isinstance(built, FaceDetectionInitialiser) and isinstance(built, Initialiser)
    assert built.params.position_std == 0.02
    with pytest.raises(ConfigError, match="face_detection.*nonsense"):
        context.build("initialiser", "face_detection", {"nonsense": 1})
    with pytest.raises(ConfigError, match="camera rig"):
        BuildContext(registry=registry).build("initialiser", "face_detection", {})


def test_needs_two_cameras(stereo_rig, skin_model):
    mono = Rig(stereo_rig.cameras[:1], stereo_rig.R[:1], stereo_rig.T[:1])
    with pytest.raises(ConfigError, match="two or more cameras"):
        FaceDetectionInitialiser(mono, FaceDetectionParams(), skin_model=skin_model)


def test_stereo_pair_recovers_the_head(stereo_rig, face_template, skin_model, rng):
    views = render_head_views(stereo_rig, face_template, HEAD, RADIUS, _backgrounds(stereo_rig))
    init = FaceDetectionInitialiser(stereo_rig, FaceDetectionParams(), skin_model=skin_model)
    result = init.initialise(_frame(views), 400, rng)
    assert isinstance(result, Initialisation)
    target = result.target
    assert np.linalg.norm(target.position - HEAD) < 0.03
    assert abs(target.radius - RADIUS) < 0.015
    assert len(target.face_boxes) == 2 and all(b.shape == (4,) for b in target.face_boxes)
    assert result.states.shape == (400, 7) and result.log_weights.shape == (400,)
    assert np.linalg.norm(result.states[:, :3].mean(axis=0) - target.position) < 0.015
    assert np.all(np.abs(result.states[:, 3:6].mean(axis=0)) < 0.03)


def test_three_cameras(stereo_rig, face_template, skin_model, rng):
    a = np.deg2rad(20.0)  # optical axis turned towards the scene
    R3 = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rig = Rig(
        stereo_rig.cameras + stereo_rig.cameras[:1],
        np.concatenate([stereo_rig.R, R3[None]]),
        np.concatenate([stereo_rig.T, (-R3 @ np.array([0.6, 0.0, 0.1]))[None]]),
    )
    views = render_head_views(rig, face_template, HEAD, RADIUS, _backgrounds(rig))
    init = FaceDetectionInitialiser(rig, FaceDetectionParams(), skin_model=skin_model)
    result = init.initialise(_frame(views), 100, rng)
    assert result is not None and init.last_match.n_views == 3
    assert np.linalg.norm(result.target.position - HEAD) < 0.03
    # Camera 2 delivered no image: the other two still find the person.
    result = init.initialise(_frame([views[0], views[1], None]), 100, rng)
    assert result is not None and result.target.face_boxes[2] is None
    assert np.linalg.norm(result.target.position - HEAD) < 0.03


def test_nobody_no_result(stereo_rig, face_template, skin_model, rng):
    init = FaceDetectionInitialiser(stereo_rig, FaceDetectionParams(), skin_model=skin_model)
    assert init.initialise(_frame(_backgrounds(stereo_rig)), 50, rng) is None
    views = render_head_views(stereo_rig, face_template, HEAD, RADIUS, _backgrounds(stereo_rig))
    assert init.initialise(_frame([views[0], None]), 50, rng) is None  # one view is not enough


def test_face_poster_in_one_view_is_not_the_person(
    stereo_rig, face_template, poster_template, skin_model, rng
):
    views = render_head_views(stereo_rig, face_template, HEAD, RADIUS, _backgrounds(stereo_rig))
    # A large face on a poster near the left camera: same image row, twice the size.
    left_with_poster = paste_face(views[0], poster_template, np.array([110.0, 200.0]), 120.0)
    init = FaceDetectionInitialiser(stereo_rig, FaceDetectionParams(), skin_model=skin_model)
    assert init.search.boxes(_frame([left_with_poster, views[1]]))[0].shape[0] == 2
    result = init.initialise(_frame([left_with_poster, views[1]]), 50, rng)
    assert result is not None
    assert np.linalg.norm(result.target.position - HEAD) < 0.03


def test_particles_follow_eqs_23_and_24(rng):
    x_f = np.array([0.1, 0.2, 1.5])
    states, log_w = draw_particles(x_f, 0.1, 20000, rng, 0.05, 0.2, 0.01, 0.04)
    np.testing.assert_allclose(states[:, :3].mean(axis=0), x_f, atol=2e-3)
    np.testing.assert_allclose(states.std(axis=0), [0.05] * 3 + [0.2] * 3 + [0.01], rtol=0.03)
    d = np.linalg.norm(states[:, :3] - x_f, axis=1)
    np.testing.assert_allclose(log_w, -0.5 * d**2 / 0.04**2 - 0.5 * np.log(2 * np.pi * 0.04**2))
    assert np.all(states[:, 6] > 0)
    again, _ = draw_particles(x_f, 0.1, 5, np.random.default_rng(1), 0.05, 0.2, 0.01, 0.04)
    np.testing.assert_array_equal(
        again, draw_particles(x_f, 0.1, 5, np.random.default_rng(1), 0.05, 0.2, 0.01, 0.04)[0]
    )


def test_candidates_offer_the_head_the_detector_misses(stereo_rig, face_template, skin_model, rng):
    import cv2

    views = render_head_views(stereo_rig, face_template, HEAD, RADIUS, _backgrounds(stereo_rig))
    # Blurred beyond Viola-Jones (as a face seen from the side is): no face, the skin blob stays.
    blurred = [cv2.GaussianBlur(v, (0, 0), 8) for v in views]
    init = FaceDetectionInitialiser(stereo_rig, FaceDetectionParams(), skin_model=skin_model)
    assert init.initialise(_frame(blurred), 50, rng) is None
    candidates = init.candidates(_frame(blurred), 2000, rng, limit=3)
    assert 1 <= len(candidates) <= 3
    # A blob centre is a rougher measurement than a face box (hence the wider candidate cloud).
    assert min(np.linalg.norm(c.target.position - HEAD) for c in candidates) < 0.08
    spread = candidates[0].states[:, :3].std(axis=0)
    np.testing.assert_allclose(spread, FaceDetectionParams().candidate_position_std, rtol=0.1)
    assert init.candidates(_frame(_backgrounds(stereo_rig)), 50, rng) == []


def test_blobs_cut_by_the_image_border_are_no_candidates():
    boxes = np.array([[0, 100, 30, 30], [100, 100, 30, 30], [610, 5, 30, 30], [600, 440, 30, 30]])
    np.testing.assert_array_equal(inside_border(boxes, 640, 480), boxes[[1, 3]])


def test_detect_near_finds_the_face_where_the_cloud_is(stereo_rig, face_template, skin_model):
    """The particle filter's proposal: the face near a predicted head, none near a wrong one."""
    views = render_head_views(stereo_rig, face_template, HEAD, RADIUS, _backgrounds(stereo_rig))
    init = FaceDetectionInitialiser(stereo_rig, FaceDetectionParams(), skin_model=skin_model)
    frame = _frame(views)
    cov = np.diag([0.05, 0.05, 0.1]) ** 2
    near = init.detect_near(frame, HEAD + np.array([0.04, 0.02, 0.08]), cov, RADIUS)
    assert near is not None and np.linalg.norm(near.position - HEAD) < 0.03
    far = HEAD + np.array([0.6, 0.0, 0.0])  # the window there holds no face
    assert init.detect_near(_frame(views), far, cov, RADIUS) is None
