"""Choosing one face per camera and triangulating it (synthetic boxes from a known rig)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.vision.face_paste import face_point_of_head
from cuetrack.vision.face_search import (
    FaceSearchConfig,
    box_centres,
    eye_points,
    match_candidates,
    match_faces,
    normalised_widths,
)

F = 500.0
RADIUS = 0.095


def _camera() -> Camera:
    return Camera(np.array([[F, 0, 319.5], [0, F, 239.5], [0, 0, 1]]), np.zeros(5), 640, 480)


def _rot_y(deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


@pytest.fixture
def stereo() -> Rig:
    return Rig.stereo(_camera(), _camera(), np.eye(3), np.array([-0.2, 0.0, 0.0]))


@pytest.fixture
def trio() -> Rig:
    R = np.stack([np.eye(3), np.eye(3), _rot_y(20.0)])
    centres = np.array([[0.0, 0, 0], [0.2, 0, 0], [0.6, 0, 0.1]])
    T = -np.einsum("cij,cj->ci", R, centres)
    return Rig((_camera(),) * 3, R, T)


def _boxes(rig: Rig, head: np.ndarray, radius: float = RADIUS) -> list[np.ndarray]:
    """The face box of a head in every camera, rounded to whole pixels like a detector's.

    The face point projects to the box's eye point, ``eye_height`` box widths above its centre.
    """
    face = face_point_of_head(rig, head, radius)
    centres, widths, _ = rig.project(face[None], np.array([2 * radius]))
    out = []
    for c in range(rig.n_cameras):
        w = round(widths[c, 0])
        x, y = centres[c, 0] + np.array([0.0, FaceSearchConfig.eye_height * w]) - (w - 1) / 2
        out.append(np.array([[round(x), round(y), w, w]], dtype=np.int32))
    return out


HEAD = np.array([0.05, -0.03, 1.5])


def test_one_face_per_camera_triangulates_to_the_head_centre(stereo):
    match = match_faces(stereo, _boxes(stereo, HEAD), FaceSearchConfig())
    assert match is not None and match.n_views == 2
    assert np.linalg.norm(match.position - HEAD) < 0.02
    assert abs(match.radius - RADIUS) < 0.01
    assert np.all(match.rel_errors < 0.05)
    # Without the offset the point is the face surface, a head radius nearer the cameras.
    raw = match_faces(stereo, _boxes(stereo, HEAD), FaceSearchConfig(centre_offset=False))
    assert np.linalg.norm(raw.face_point - face_point_of_head(stereo, HEAD, RADIUS)) < 0.02
    np.testing.assert_allclose(raw.position, raw.face_point)


def test_eye_height_triangulates_the_point_above_the_box_centres(stereo):
    boxes = _boxes(stereo, HEAD)  # placed for the default convention (eye_height 0)
    centre = match_faces(stereo, boxes, FaceSearchConfig(centre_offset=False))
    eyes = match_faces(stereo, boxes, FaceSearchConfig(centre_offset=False, eye_height=0.116))
    width_m = boxes[0][0, 2] * centre.face_point[2] / F  # metres per box width at that depth
    rise = centre.face_point - eyes.face_point  # y points down: the eye point is higher
    assert abs(rise[1] - 0.116 * width_m) < 0.002
    assert abs(rise[0]) < 1e-3 and abs(rise[2]) < 1e-3
    np.testing.assert_allclose(
        eye_points(boxes[0], 0.116)[0, 1], box_centres(boxes[0])[0, 1] - 0.116 * boxes[0][0, 2]
    )


def test_box_centres_use_integer_pixel_centres():
    np.testing.assert_allclose(box_centres(np.array([[10, 20, 5, 7]])), [[12.0, 23.0]])


def test_poster_in_one_view_loses_to_the_real_face(stereo):
    boxes = _boxes(stereo, HEAD)
    real_left = boxes[0][0]
    # A large face on a poster, same image row as the real face, seen by the left camera only.
    poster = np.array([40, real_left[1] - 30, 2 * real_left[2], 2 * real_left[3]], np.int32)
    boxes[0] = np.vstack([poster, real_left])
    match = match_faces(stereo, boxes, FaceSearchConfig())
    np.testing.assert_array_equal(match.boxes[0], real_left)
    # The poster with the real right face alone is no consistent face.
    assert match_faces(stereo, [poster[None], boxes[1]], FaceSearchConfig()) is None


def test_implausible_depth_or_size_is_rejected(stereo):
    boxes = _boxes(stereo, HEAD)
    assert match_faces(stereo, boxes, FaceSearchConfig(max_depth=1.0)) is None
    assert match_faces(stereo, boxes, FaceSearchConfig(max_face_width=0.1)) is None
    shifted = [boxes[0], boxes[1] + np.array([0, 40, 0, 0], np.int32)]  # off the epipolar line
    assert match_faces(stereo, shifted, FaceSearchConfig()) is None
    assert match_faces(stereo, [boxes[0], None], FaceSearchConfig()) is None
    assert match_faces(stereo, [boxes[0], np.zeros((0, 4), int)], FaceSearchConfig()) is None


def test_prior_picks_the_nearest_of_two_people(stereo):
    other = np.array([-0.4, 0.0, 2.0])
    a, b = _boxes(stereo, HEAD), _boxes(stereo, other)
    boxes = [np.vstack([a[0], b[0]]), np.vstack([b[1], a[1]])]
    config = FaceSearchConfig()
    for target in (HEAD, other):
        match = match_faces(stereo, boxes, config, prior=target + 0.05)
        assert np.linalg.norm(match.position - target) < 0.03
        cov_match = match_faces(stereo, boxes, config, prior=target, prior_cov=0.01 * np.eye(3))
        assert np.linalg.norm(cov_match.position - target) < 0.03


def test_three_cameras_use_every_view_and_survive_a_missing_one(trio):
    config = FaceSearchConfig()
    assert trio.project(HEAD[None])[2].all()  # every camera sees the head
    boxes = _boxes(trio, HEAD)
    match = match_faces(trio, boxes, config)
    assert match.n_views == 3 and np.linalg.norm(match.position - HEAD) < 0.02
    # A false detection in camera 2 next to the true one: still the 3-view match.
    boxes[2] = np.vstack([np.array([[500, 50, 60, 60]], np.int32), boxes[2]])
    match = match_faces(trio, boxes, config)
    assert match.n_views == 3 and np.linalg.norm(match.position - HEAD) < 0.02
    # Camera 2 sees only the false face, camera 1 nothing: cameras 0 and 2 cannot agree...
    assert match_faces(trio, [boxes[0], None, boxes[2][:1]], config) is None
    # ...but with camera 1's real face the 2-view match of cameras 0 and 1 is found.
    match = match_faces(trio, [boxes[0], _boxes(trio, HEAD)[1], boxes[2][:1]], config)
    assert match.n_views == 2 and match.boxes[2] is None
    assert np.linalg.norm(match.position - HEAD) < 0.03


def test_measurement_covariance_is_long_along_the_rays(stereo):
    match = match_faces(stereo, _boxes(stereo, HEAD), FaceSearchConfig())
    cov = match.covariance(centre_std=0.05, floor_std=0.0)
    values, vectors = np.linalg.eigh(cov)
    assert values[-1] > 20 * values[0]
    assert abs(vectors[2, -1]) > 0.95  # the long axis is depth
    np.testing.assert_allclose(match.covariance(0.0, 0.01), 1e-4 * np.eye(3))


def test_config_from_params_takes_same_named_fields():
    @dataclass
    class Params:
        min_neighbors: int = 7
        smoothing: bool = False

    config = FaceSearchConfig.from_params(Params())
    assert config.min_neighbors == 7 and config.scale_factor == 1.1


def test_normalised_widths_undo_lens_distortion():
    K = np.array([[F, 0, 319.5], [0, F, 239.5], [0, 0, 1]])
    lens = Camera(K, np.array([-0.3, 0.1, 0.0, 0.0, 0.0]), 640, 480)
    # A 0.2 m wide face 1 m away near the image corner: project its two edges.
    edges = np.array([[-0.45, -0.3, 1.0], [-0.25, -0.3, 1.0]])
    uv, _ = lens.project(edges)
    w = uv[1, 0] - uv[0, 0]
    box = np.array([[uv[0, 0] + 0.5, uv[0, 1] - (w - 1) / 2, w, w]])
    assert w < 0.9 * F * 0.2  # the lens shrinks the face there
    np.testing.assert_allclose(normalised_widths(lens, box), [0.2], rtol=0.02)
    plain = Camera(K, np.zeros(5), 640, 480)
    np.testing.assert_allclose(normalised_widths(plain, np.array([[10, 10, 50, 50]])), [0.1])


def test_candidates_are_every_consistent_place_best_first(stereo):
    other = np.array([-0.4, 0.0, 2.0])
    a, b = _boxes(stereo, HEAD), _boxes(stereo, other)
    boxes = [np.vstack([a[0], b[0]]), np.vstack([b[1], a[1]])]
    config = FaceSearchConfig()
    found = match_candidates(stereo, boxes, config, limit=4)
    # Two people; the two cross pairings are inconsistent (wrong size or off the epipolar line).
    assert len(found) == 2
    near = [[np.linalg.norm(m.position - person) < 0.03 for m in found] for person in (HEAD, other)]
    assert sorted(map(sorted, near)) == [[False, True], [False, True]] and near[0] != near[1]
    assert found[0].cost <= found[1].cost
    assert len(match_candidates(stereo, boxes, config, limit=1)) == 1
    assert match_candidates(stereo, [a[0], None], config, limit=4) == []
