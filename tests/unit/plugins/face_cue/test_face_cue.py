"""The ``face`` cue on a rendered frame: real OpenCV Haar cascade, real simulator images."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.errors import ConfigError
from cuetrack.filtering.particle_filter import project_particles
from cuetrack.interfaces import Frame
from cuetrack.sim import SimulatedSource
from cuetrack.state import make_states
from cuetrack_plugins.face_cue.cue import FaceDetectionCue, search_region
from cuetrack_plugins.face_cue.params import FaceCueParams


@pytest.fixture(scope="module")
def walk_frame():
    source = SimulatedSource("walk", seed=0, n_frames=1, width=640, height=480)
    truth = source.truth_at(0)
    return source.rig, source.frame(0), np.asarray(truth[:3], dtype=np.float64), float(truth[3])


def _cloud(centre: np.ndarray, radius: float, rng: np.random.Generator, n: int = 200) -> np.ndarray:
    return make_states(centre + rng.normal(0.0, 0.03, (n, 3)), radius=radius)


def test_particles_at_the_head_beat_particles_slid_in_depth(walk_frame, rng):
    rig, frame, head, radius = walk_frame
    cue = FaceDetectionCue(rig, FaceCueParams())
    views = project_particles(rig, _cloud(head, radius, rng), frame)
    near = cue.log_likelihood(views, frame)
    assert cue.last_match is not None, "the face of walk's first frame is found near the cloud"
    assert np.linalg.norm(cue.last_match.position - head) < 0.08
    # The same cloud 40 cm further along the left camera's viewing ray: same place in the left image.
    slid = head * (np.linalg.norm(head) + 0.4) / np.linalg.norm(head)
    far = FaceDetectionCue(rig, FaceCueParams()).log_likelihood(
        project_particles(rig, _cloud(slid, radius, rng), frame), frame
    )
    assert np.mean(near) > np.mean(far) + 3.0
    assert np.all(far >= -FaceCueParams().max_penalty - 1e-9), "robust: bounded below"


def test_a_reduced_search_finds_the_same_face_in_full_image_pixels(walk_frame, rng):
    rig, frame, head, radius = walk_frame
    views = project_particles(rig, _cloud(head, radius, rng), frame)
    full = FaceDetectionCue(rig, FaceCueParams(face_px=0.0))
    reduced = FaceDetectionCue(
        rig, FaceCueParams(face_px=32.0)
    )  # the walk face is about 40 px wide
    boxes_full, boxes_reduced = full.boxes(views, frame), reduced.boxes(views, frame)
    for a, b in zip(boxes_full, boxes_reduced):
        assert a.shape == b.shape == (1, 4)
        np.testing.assert_allclose(b[0, :2] + b[0, 2:] / 2, a[0, :2] + a[0, 2:] / 2, atol=4)
        assert abs(int(b[0, 2]) - int(a[0, 2])) <= 6


def test_no_face_adds_nothing(walk_frame, rng):
    rig, frame, head, radius = walk_frame
    black = Frame(index=0, timestamp=0.0, images=tuple(np.zeros_like(im) for im in frame.images))
    cue = FaceDetectionCue(rig, FaceCueParams())
    out = cue.log_likelihood(project_particles(rig, _cloud(head, radius, rng), black), black)
    assert out.dtype == np.float64 and np.all(out == 0.0)
    assert cue.last_match is None


def test_every_frames_skips_detection(walk_frame, rng):
    rig, frame, head, radius = walk_frame
    cue = FaceDetectionCue(rig, FaceCueParams(every_frames=2))
    views = project_particles(rig, _cloud(head, radius, rng), frame)
    first, second = cue.log_likelihood(views, frame), cue.log_likelihood(views, frame)
    assert np.any(first != 0.0) and np.all(second == 0.0)


def test_search_region_is_clipped_bounding_box():
    centres = np.array([[10.0, 20.0], [50.0, 40.0]])
    radii = np.array([5.0, 10.0])
    x, y, w, h = search_region(centres, radii, margin=1.0, width=60, height=100)
    assert (x, y) == (0, 10)  # x: 50 - 2 * 10 = 30 but 10 - 2 * 5 = 0; y: 20 - 2 * 5 = 10
    assert (x + w, y + h) == (60, 60)  # 50 + 20 = 70 clipped to 60; 40 + 20 = 60
    assert search_region(np.zeros((0, 2)), np.zeros(0), 1.0, 60, 100) is None


@pytest.mark.parametrize(
    "key, value",
    [("sigma", 0.0), ("max_penalty", -1.0), ("every_frames", 0), ("size_tolerance", 0.9)],
)
def test_bad_parameters_are_config_errors(walk_frame, key, value):
    rig = walk_frame[0]
    with pytest.raises(ConfigError, match=f"cue_params.face.{key}"):
        FaceDetectionCue(rig, FaceCueParams(**{key: value}))
