"""Where the stereo cue samples the head: on a plane through its centre, or on its visible sphere."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.config.build import BuildContext
from cuetrack.errors import ConfigError
from cuetrack.filtering.particle_filter import project_particles
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame
from cuetrack.plugin_host import PluginHost
from cuetrack.state import make_states


def _wide_rig() -> Rig:
    """Two cameras 0.6 m apart, the second turned towards (0.1, 0, 1): 32 degrees apart there."""
    cam = Camera(
        np.array([[900.0, 0, 639.5], [0, 900.0, 359.5], [0, 0, 1]]), np.zeros(5), 1280, 720
    )
    a = np.arctan2(0.5, 1.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    centre = np.array([0.6, 0.0, 0.0])
    return Rig.stereo(cam, cam, R, -R @ centre)


def _cue(rig, **params):
    return BuildContext(PluginHost().registry, rig=rig).build(
        "cue", "stereo", {"torso": False, **params}
    )


def _sample_pixels(cue, rig, head, radius):
    states = make_states(head[None, :], radius=radius)
    views = project_particles(rig, states, Frame(0, 0.0, (None, None)))
    return [cue.sample_pixels(views, c)[0] for c in range(rig.n_cameras)]  # (S, 2) per camera


def test_sphere_samples_are_the_same_surface_points_in_both_cameras():
    rig = _wide_rig()
    head, radius = np.array([0.1, 0.0, 1.0]), 0.1
    cue = _cue(rig, surface="sphere")
    # The 3D points the samples stand for: the head's camera-facing hemisphere.
    right, down, towards = cue._frame_axes
    o = cue.offsets.astype(np.float64)
    points = head + radius * (o[:, :1] * right + o[:, 1:2] * down + o[:, 2:3] * towards)
    assert np.allclose(np.linalg.norm(points - head, axis=1), radius)
    sampled = _sample_pixels(cue, rig, head, radius)
    for c in range(2):
        exact, _ = rig.cameras[c].project(rig.to_camera(points, c))
        # Linearised at the head centre: the perspective within a head 1 m away (its front 10 %
        # nearer) puts the samples up to 4 % of the head's 180-pixel image off the projection.
        assert np.max(np.linalg.norm(sampled[c] - exact, axis=1)) < 0.05 * 180
    # On the centre's plane instead (the plane surface), the same image-plane offsets are other
    # points of the head in each view: the two cameras disagree by up to tens of pixels.
    flat = head + radius * (o[:, :1] * right + o[:, 1:2] * down)
    shift = [rig.cameras[c].project(rig.to_camera(flat, c))[0] - sampled[c] for c in range(2)]
    assert np.max(np.linalg.norm(shift[1] - shift[0], axis=1)) > 10


def test_unknown_surface_is_a_config_error():
    with pytest.raises(ConfigError, match="surface = 'cube'"):
        _cue(_wide_rig(), surface="cube")


def test_auto_surface_is_the_sphere_for_cameras_far_apart_only():
    from cuetrack_plugins.stereo.cue import largest_view_angle

    wide = _wide_rig()
    assert 25 < largest_view_angle(wide) < 28  # the second camera turned by atan(0.5)
    assert _cue(wide).surface == "sphere"
    cam = wide.cameras[0]
    parallel = Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))
    assert largest_view_angle(parallel) == 0.0 and _cue(parallel).surface == "plane"
    assert _cue(parallel).offsets.shape[1] == 2 and _cue(wide).offsets.shape[1] == 3
    assert _cue(parallel, surface="sphere").surface == "sphere"
    assert _cue(wide, sphere_above_deg=30.0).surface == "plane"
