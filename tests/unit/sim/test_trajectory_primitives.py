"""Keyframe interpolation and ray-primitive intersection against closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.sim.primitives import Primitive, frame_axes, intersect, segment_capsule, surface
from cuetrack.sim.schema import Keyframe
from cuetrack.sim.trajectory import Trajectory


def _keys(*rows):
    return [Keyframe(t=t, x=x, z=z, yaw=yaw) for t, x, z, yaw in rows]


def test_pchip_passes_keyframes_without_overshoot_and_holds_outside():
    traj = Trajectory(_keys((0, 0, 2, 0), (1, 1, 2, 90), (2, 1.2, 3, 90), (3, 0, 3, 0)))
    at_keys = traj.at(np.array([0.0, 1.0, 2.0, 3.0]))
    np.testing.assert_allclose(at_keys[:, 0], [0, 1, 1.2, 0], atol=1e-12)
    np.testing.assert_allclose(np.rad2deg(at_keys[:, 3]), [0, 90, 90, 0], atol=1e-9)
    dense = traj.at(np.linspace(0, 3, 301))
    assert dense[:, 0].max() <= 1.2 + 1e-12 and dense[:, 0].min() >= -1e-12  # monotone pieces
    assert np.all(np.abs(np.rad2deg(dense[:, 3])) <= 90 + 1e-9)
    np.testing.assert_allclose(traj.at(-5.0), traj.at(0.0))
    np.testing.assert_allclose(traj.at(9.0), traj.at(3.0))


def test_linear_interpolation_has_constant_velocity_between_keyframes():
    traj = Trajectory(_keys((0, 0, 2, 0), (1, 2, 2, 0), (2, 0, 2, 0)), interpolation="linear")
    np.testing.assert_allclose(traj.velocity(0.5), [2, 0, 0], atol=1e-9)
    np.testing.assert_allclose(traj.velocity(1.5), [-2, 0, 0], atol=1e-9)


def test_gait_phase_grows_with_distance_walked_and_is_still_when_standing():
    walking = Trajectory(_keys((0, 0, 2, 0), (2, 2.6, 2, 0)), interpolation="linear")
    phase1, amp1 = walking.gait(1.0)
    phase2, _ = walking.gait(2.0)
    assert phase2 == pytest.approx(2 * phase1, rel=0.02) and amp1 == 1.0
    assert Trajectory(_keys((0, 0, 2, 0))).gait(1.0) == (0.0, 0.0)


def _rays(origin, targets):
    d = np.asarray(targets, float) - origin
    return (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)


def test_ellipsoid_hit_distance_and_normal():
    prim = Primitive(
        "ellipsoid", np.array([0.0, 0.0, 5.0]), np.eye(3), np.array([1.0, 2.0, 0.5]), None, 1
    )
    origin = np.zeros(3)
    dirs = _rays(origin, [[0, 0, 5], [0, 1.9, 5], [1.2, 0, 5]])
    t, rays = intersect(prim, origin, dirs)
    assert t[0] == pytest.approx(4.5, abs=1e-5)  # front of the 0.5 semi-axis
    assert np.isfinite(t[1]) and np.isinf(t[2])
    _, _, normal = surface(prim, type(rays)(rays.origin, rays.dirs[:1]), t[:1], dirs[:1])
    np.testing.assert_allclose(normal[0], [0, 0, -1], atol=1e-5)


def test_capsule_cylinder_and_caps():
    # Vertical capsule (local y = scene y) from y = -1 to y = 1 with radius 0.2, at z = 3.
    prim = segment_capsule(
        np.array([0, -1.0, 3]), np.array([0, 1.0, 3]), 0.2, None, 1, right=np.array([1.0, 0, 0])
    )
    origin = np.zeros(3)
    dirs = np.array([[0, 0, 1], [0, 0, 1], [0, 0, 1]], np.float32)
    origins = [np.array([0.0, 0.5, 0]), np.array([0.0, 1.1, 0]), np.array([0.0, 1.25, 0])]
    expected = [2.8, 3 - np.sqrt(0.2**2 - 0.1**2), np.inf]
    for o, e in zip(origins, expected):
        t, _ = intersect(prim, o, dirs[:1])
        assert t[0] == pytest.approx(e, abs=1e-5)
    # A ray along the axis enters through the cap.
    t, _ = intersect(prim, np.array([0, -3.0, 3]), np.array([[0, 1, 0]], np.float32))
    assert t[0] == pytest.approx(3 - 1 - 0.2, abs=1e-5)
    del origin


def test_box_and_rect():
    axes = frame_axes(np.array([1.0, 0, 0]), np.array([0, -1.0, 0]))
    box = Primitive("box", np.array([0.0, 0, 4]), axes, np.array([0.5, 1.0, 0.25]), None, 1)
    origin = np.zeros(3)
    dirs = _rays(origin, [[0, 0, 4], [0.49 * 3.75 / 4, 0, 3.75], [0.6, 0, 3.75]])
    t, _ = intersect(box, origin, dirs)
    assert t[0] == pytest.approx(3.75, abs=1e-5)
    assert np.isfinite(t[1]) and np.isinf(t[2])
    rect = Primitive("rect", np.array([0.0, 0, 2]), axes, np.array([0.3, 0.3, 1.0]), None, 1)
    t, _ = intersect(rect, origin, _rays(origin, [[0.1, 0.1, 2], [0.5, 0, 2]]))
    assert t[0] == pytest.approx(np.sqrt(4.02), abs=1e-5) and np.isinf(t[1])


def test_frame_axes_is_a_rotation():
    axes = frame_axes(np.array([1.0, 0.2, 0.3]), np.array([0.1, -1.0, 0.0]))
    np.testing.assert_allclose(axes.T @ axes, np.eye(3), atol=1e-12)
    assert np.linalg.det(axes) == pytest.approx(1.0)


def test_shipped_face_asset_is_the_documented_crop_of_the_public_domain_photo(
    shared_data, tmp_path
):
    import cv2

    from cuetrack.sim.textures import _asset_path, make_face_asset

    remade = make_face_asset(shared_data / "faces" / "astronaut.png", tmp_path / "face.png")
    shipped = cv2.imread(str(_asset_path("face.png")), cv2.IMREAD_COLOR)
    assert shipped.shape == remade.shape == (132, 110, 3)
    assert np.abs(shipped.astype(int) - remade.astype(int)).max() <= 1
    assert (_asset_path("NOTICE.txt")).read_text().count("public domain") >= 1
