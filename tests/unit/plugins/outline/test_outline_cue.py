"""The outline cue: the gradient along the projected head ellipse peaks on a drawn head."""

from __future__ import annotations

import cv2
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
from cuetrack.vision import kernels

HEAD = np.array([0.05, -0.02, 2.0])
RADIUS = 0.1


def _rig() -> Rig:
    cam = Camera(np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]]), np.zeros(5), 640, 480)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def _cue(rig, **params):
    return BuildContext(PluginHost().registry, rig=rig).build("cue", "outline", params)


def _head_images(rig, width=0.95, aspect=1.2):
    """A dark elliptical head on a bright, mildly noisy background, in both cameras."""
    rng = np.random.default_rng(3)
    centres, radii, _ = rig.project(HEAD[None, :], np.array([RADIUS]))
    images = []
    for c in range(rig.n_cameras):
        image = np.clip(rng.normal(180, 4, (480, 640, 3)), 0, 255).astype(np.uint8)
        r = radii[c, 0]
        centre = (int(round(centres[c, 0, 0] * 16)), int(round(centres[c, 0, 1] * 16)))
        axes = (int(round(width * r * 16)), int(round(width * aspect * r * 16)))
        cv2.ellipse(image, centre, axes, 0, 0, 360, (60, 60, 60), -1, cv2.LINE_AA, shift=4)
        images.append(image)
    return tuple(images)


def _log_lik(cue, rig, images, positions, radius=RADIUS):
    states = make_states(np.asarray(positions, dtype=np.float64), radius=radius)
    frame = Frame(0, 0.0, images)
    return cue.log_likelihood(project_particles(rig, states, frame), frame)


def test_true_head_outscores_heads_shifted_by_a_third_of_its_radius():
    rig = _rig()
    cue = _cue(rig)
    images = _head_images(rig)
    shift = RADIUS / 3
    offsets = np.array([[0, 0, 0], [shift, 0, 0], [-shift, 0, 0], [0, shift, 0], [0, -shift, 0]])
    out = _log_lik(cue, rig, images, HEAD + offsets)
    assert np.all(out[0] > out[1:] + 1.0), out.round(2)
    # On the true outline the edge is normal to the ellipse all round: the score is near 1.
    assert out[0] > 2 * -cue.params.sharpness * 0.15, out[0]


def test_outline_measures_the_head_size():
    rig = _rig()
    cue = _cue(rig)
    images = _head_images(rig)
    out = [
        _log_lik(cue, rig, images, HEAD[None, :], radius=RADIUS * s)[0] for s in (0.75, 1.0, 1.3)
    ]
    assert out[1] > out[0] + 1.0 and out[1] > out[2] + 1.0, out


def test_flat_image_scores_near_the_worst_value():
    rig = _rig()
    cue = _cue(rig)
    flat = tuple(np.full((480, 640, 3), 128, np.uint8) for _ in range(2))
    out = _log_lik(cue, rig, flat, HEAD[None, :])
    assert out[0] == pytest.approx(2 * -cue.params.sharpness, abs=1e-6)


def test_unseen_particles_get_the_worst_value_and_everything_is_finite():
    rig = _rig()
    cue = _cue(rig)
    images = _head_images(rig)
    # Behind the cameras, far outside the images, and one camera without an image this frame.
    out = _log_lik(cue, rig, images, [[0.0, 0.0, -1.0], [5.0, 0.0, 2.0], HEAD])
    assert np.all(np.isfinite(out)) and out.dtype == np.float64
    assert out[0] == pytest.approx(-2 * cue.params.sharpness) and out[1] == pytest.approx(
        -2 * cue.params.sharpness
    )
    one = _log_lik(cue, rig, (images[0], None), [HEAD])
    both = _log_lik(cue, rig, images, [HEAD])
    assert one[0] < both[0] and one[0] > -2 * cue.params.sharpness


def test_the_outline_is_upright_in_the_rig_not_in_each_image():
    """The ellipse's long axis is the rig's mean down direction projected into each camera.

    Two cameras rolled 30 degrees against each other: each sees the head's vertical turned by
    15 degrees, in opposite senses (a person stands upright in the room, not in one image).
    """
    cam = Camera(np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]]), np.zeros(5), 640, 480)
    a = np.radians(30)
    roll = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    rig = Rig.stereo(cam, cam, roll, np.zeros(3))
    cue = _cue(rig)
    views = project_particles(
        rig, make_states(HEAD[None, :], radius=RADIUS), Frame(0, 0.0, (None, None))
    )
    top = np.argmin(cue.points[:, 1])  # the point straight above the centre, in head terms
    angles = []
    for c in range(2):
        u, v, normals = cue.outline(views, c)
        vector = np.array([u[0, top], v[0, top]]) - views.centres[c, 0]
        angles.append(np.degrees(np.arctan2(vector[0], -vector[1])))
        assert np.allclose(np.linalg.norm(normals[0], axis=1), 1.0)
    assert abs(angles[0]) == pytest.approx(15.0, abs=0.5) and angles[1] == pytest.approx(
        -angles[0], abs=0.5
    )


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("samples", 2, "samples = 2"),
        ("aspect", 0.0, "aspect = 0.0"),
        ("min_valid", 0.0, "min_valid = 0.0"),
        ("sharpness", -1.0, "sharpness = -1.0"),
    ],
)
def test_bad_parameters_are_one_line_config_errors(key, value, message):
    with pytest.raises(ConfigError, match=message) as info:
        _cue(_rig(), **{key: value})
    assert "\n" not in str(info.value)


def test_gradient_cache_equals_the_whole_image_gradient_whatever_was_asked_first():
    from cuetrack_plugins.outline.cue import GradientCache, image_gradient

    image = _head_images(_rig())[0]
    whole_x, whole_y = image_gradient(image, 1.0)
    cache = GradientCache(image, 1.0, margin=4)
    for y0, y1, x0, x1 in [
        (200, 260, 300, 360),
        (100, 140, 500, 620),
        (0, 480, 0, 10),
        (470, 480, 630, 640),
    ]:
        gx, gy, (oy, ox) = cache.covering(y0, y1, x0, x1)
        h, w = gx.shape
        assert oy <= y0 and ox <= x0 and oy + h >= y1 and ox + w >= x1
        np.testing.assert_allclose(gx, whole_x[oy : oy + h, ox : ox + w], atol=1e-4)
        np.testing.assert_allclose(gy, whole_y[oy : oy + h, ox : ox + w], atol=1e-4)


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed (optional extra 'fast')")
def test_compiled_log_likelihood_equals_the_numpy_path(monkeypatch):
    """The cue's fused compiled loops give the numpy path's values: particles on, near, out of
    view, behind a camera, and with NaN positions."""
    rig = _rig()
    cue = _cue(rig)
    images = _head_images(rig)
    rng = np.random.default_rng(5)
    positions = HEAD + rng.normal(0.0, 0.05, (300, 3))
    positions[:5, 0] = np.nan
    positions[5:10, 2] = -1.0  # behind the cameras
    positions[10:20, 0] += 3.0  # out of the images
    got = {}
    for enabled in (True, False):
        monkeypatch.setattr(kernels, "ENABLED", enabled)
        got[enabled] = _log_lik(cue, rig, images, positions)
    np.testing.assert_allclose(got[True], got[False], rtol=0, atol=1e-9)
    assert np.all(got[True][:10] == 2 * cue.unseen_log_lik)
    assert np.ptp(got[True][20:]) > 1.0  # the in-view particles are told apart
