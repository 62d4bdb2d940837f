"""``triangulation_raw`` through the real plugin discovery and Hydra composition."""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_module

from cuetrack.cli.common import prepare_plugins
from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.errors import ConfigError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.geometry.triangulation import triangulate_rays
from cuetrack.interfaces import Frame, Tracker
from cuetrack.vision.face_paste import render_head_views, textured_background
from cuetrack.vision.face_search import eye_points
from cuetrack_plugins.triangulation_raw.params import TriangulationRawParams
from cuetrack_plugins.triangulation_raw.tracker import TriangulationRawTracker

HEADS = np.array([[-0.2, -0.03, 1.5], [0.4, 0.0, 1.4], [0.0, 0.05, 2.0]])


def composed(overrides: list[str]):
    prepare_plugins()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        return compose(config_name="track", overrides=["tracker=triangulation_raw", *overrides])


def test_composed_config_builds_the_raw_tracker(stereo_rig):
    cfg = composed(["tracker.whole_image_fallback=false", "tracker.min_neighbors=5"])
    assert cfg.tracker._name == "triangulation_raw"
    assert cfg.tracker.whole_image_fallback is False and cfg.tracker.min_neighbors == 5
    host = prepare_plugins()
    tracker = build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=stereo_rig))
    assert isinstance(tracker, TriangulationRawTracker) and isinstance(tracker, Tracker)
    assert tracker.params.whole_image_fallback is False
    with pytest.raises(Exception, match="smoothing"):  # no Kalman-filter keys here
        composed(["tracker.smoothing=true"])


def test_one_camera_is_refused():
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    rig = Rig((Camera(K, np.zeros(5), 640, 480),), np.eye(3)[None], np.zeros((1, 3)))
    with pytest.raises(ConfigError, match="two or more cameras"):
        TriangulationRawTracker(rig, TriangulationRawParams())


def test_each_frame_is_its_own_triangulated_face(stereo_rig, face_template):
    """No smoothing, no memory: every estimate is the triangulation of that frame's boxes, and a
    frame without a face has none."""
    host = prepare_plugins()
    cfg = composed(["tracker.centre_offset=false"])
    tracker = build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=stereo_rig))
    rng = np.random.default_rng(3)
    backgrounds = [textured_background(480, 640, rng) for _ in range(2)]
    frames = [
        Frame(
            i, i / 15.0, tuple(render_head_views(stereo_rig, face_template, h, 0.095, backgrounds))
        )
        for i, h in enumerate(HEADS)
    ]
    frames.insert(2, Frame(2, 2 / 15.0, tuple(b.copy() for b in backgrounds)))
    estimates = [tracker.step(f) for f in frames]
    assert estimates[2].state == "lost" and not estimates[2].has_position
    for frame, estimate in zip(frames, estimates):
        if not estimate.has_position:
            continue
        match, _ = tracker.search.find(frame, stereo_rig)
        pixels = np.stack([eye_points(b, 0.0) for b in match.boxes])  # (C, 1, 2)
        np.testing.assert_allclose(estimate.position, triangulate_rays(stereo_rig, pixels)[0])
        assert not np.any(np.isfinite(estimate.velocity))
    found = [e.position for e in estimates if e.has_position]
    assert len(found) == 3
    # centre_offset=false: the front of the face, nearer than the head centre, in line with it
    for p, h in zip(found, HEADS):
        assert p[2] < h[2] - 0.03 and np.linalg.norm(p[:2] - h[:2]) < 0.03
