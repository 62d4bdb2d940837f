"""The skin cue (Eq. 15): registration, parameters, likelihood on a real face, unseen particles."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from cuetrack.config.build import BuildContext
from cuetrack.errors import ConfigError, DataError
from cuetrack.interfaces import Cue, Frame, ParticleViews, TargetInfo
from cuetrack.plugin_host import PluginHost
from cuetrack.vision.skin_model import SkinModel
from cuetrack_plugins.skin.cue import SkinColourCue, build_skin_cue
from cuetrack_plugins.skin.params import SkinCueParams


def views_at(
    centres: np.ndarray, radii: np.ndarray, visible: np.ndarray | None = None
) -> ParticleViews:
    """Views from per-camera centres (C, N, 2) and radii (C, N)."""
    n = centres.shape[1]
    vis = np.ones(radii.shape, bool) if visible is None else visible
    return ParticleViews(np.zeros((n, 7)), centres, radii, vis)


def random_views(rng, n_cams, n, width=640, height=480):
    centres = rng.uniform([-50, -50], [width + 50, height + 50], (n_cams, n, 2))
    radii = rng.uniform(5, 60, (n_cams, n))
    visible = (
        (centres[..., 0] >= 0)
        & (centres[..., 0] < width)
        & (centres[..., 1] >= 0)
        & (centres[..., 1] < height)
    )
    centres[0, 0] = np.nan  # behind the camera
    radii[0, 0] = np.nan
    visible[0, 0] = False
    return views_at(centres, radii, visible)


@pytest.fixture(scope="module")
def host() -> PluginHost:
    return PluginHost()


def test_registered_with_its_schema(host):
    spec = host.registry.get("cue", "skin")
    assert spec.schema is SkinCueParams
    cue = BuildContext(host.registry).build("cue", "skin", {"mode": "centre"})
    assert (
        isinstance(cue, SkinColourCue)
        and isinstance(cue, Cue)
        and cue.mode == "centre"
        and cue.name == "skin"
    )


def test_unknown_mode_names_key_and_value(host):
    with pytest.raises(ConfigError) as err:
        BuildContext(host.registry).build(
            "cue", "skin", {"mode": "ring"}, path="tracker.cue_params.skin"
        )
    assert "tracker.cue_params.skin.mode" in str(err.value) and "'ring'" in str(err.value)


@pytest.mark.parametrize(
    "field, value",
    [
        ("disk_samples", 0),
        ("floor", 0.0),
        ("weight", -1.0),
        ("disk_scale", 0.0),
        ("face_drop", 2.0),
    ],
)
def test_bad_values_are_config_errors(field, value):
    with pytest.raises(ConfigError, match=field):
        build_skin_cue(SkinCueParams(**{field: value}))


def test_model_path_and_missing_model_file(tmp_path, rng):
    path = tmp_path / "mine.npz"
    SkinModel.from_pixels(rng.integers(0, 256, (50, 3), dtype=np.uint8), 10, 8).save(path)
    assert build_skin_cue(SkinCueParams(model=str(path))).model.n_h == 10
    with pytest.raises(DataError) as err:
        build_skin_cue(SkinCueParams(model=str(tmp_path / "absent.npz")))
    assert "absent.npz" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("mode", ["disk", "centre"])
def test_face_scores_higher_than_background(astronaut, mode):
    image, (x, y, w, h) = astronaut
    frame = Frame(0, 0.0, (image, image))
    centre, radius = np.array([x + w / 2, y + h / 2]), w / 2
    background = np.array(
        [[60.0, 60.0], [450.0, 80.0], [256.0, 480.0], [480.0, 300.0]]
    )  # sky, suit, flag
    centres = np.concatenate([centre[None], background])[None].repeat(2, axis=0)
    cue = build_skin_cue(SkinCueParams(mode=mode))
    ll = cue.log_likelihood(views_at(centres, np.full((2, 5), radius)), frame)
    assert np.all(ll[0] > ll[1:] + 2.0)  # more than e^2 per camera pair


def test_disk_mode_is_smoother_than_the_centre_pixel(astronaut, rng):
    image, (x, y, w, h) = astronaut
    frame = Frame(0, 0.0, (image,))
    centres = np.array([x + w / 2, y + h / 2]) + rng.normal(0, 0.15 * w / 2, (200, 2))
    views = views_at(centres[None], np.full((1, 200), w / 2))
    spread = {
        m: build_skin_cue(SkinCueParams(mode=m)).log_likelihood(views, frame).std()
        for m in ("disk", "centre")
    }
    assert spread["disk"] < 0.5 * spread["centre"]


def test_centre_mode_is_the_pixel_at_the_projected_centre(rng):
    image = rng.integers(0, 256, (40, 50, 3), dtype=np.uint8)
    cue = build_skin_cue(SkinCueParams(mode="centre", floor=1e-6))
    centres = np.array([[[10.4, 20.6], [0.0, 0.0], [49.0, 39.0]]])
    ll = cue.log_likelihood(views_at(centres, np.full((1, 3), 9.0)), Frame(0, 0.0, (image,)))
    prob = cue.model.probability_image(image)
    expected = np.log(np.maximum([prob[21, 10], prob[0, 0], prob[39, 49]], 1e-6))
    np.testing.assert_allclose(ll, expected, rtol=1e-6)


def test_face_drop_samples_below_the_projected_centre(rng):
    image = rng.integers(0, 256, (60, 60, 3), dtype=np.uint8)
    radii = np.full((1, 5), 10.0)
    centres = rng.uniform(15, 35, (1, 5, 2))
    frame = Frame(0, 0.0, (image,))
    dropped = build_skin_cue(SkinCueParams(face_drop=0.5)).log_likelihood(
        views_at(centres, radii), frame
    )
    # The same as sampling half a projected radius (5 px) lower without the drop.
    lower = centres + np.array([0.0, 5.0])
    plain = build_skin_cue(SkinCueParams()).log_likelihood(views_at(lower, radii), frame)
    np.testing.assert_allclose(dropped, plain)
    assert not np.allclose(
        dropped, build_skin_cue(SkinCueParams()).log_likelihood(views_at(centres, radii), frame)
    )


def test_weight_scales_the_log_likelihood(rng):
    image = rng.integers(0, 256, (40, 50, 3), dtype=np.uint8)
    views = views_at(rng.uniform(0, 40, (1, 20, 2)), np.full((1, 20), 5.0))
    frame = Frame(0, 0.0, (image,))
    one = build_skin_cue(SkinCueParams()).log_likelihood(views, frame)
    half = build_skin_cue(SkinCueParams(weight=0.5)).log_likelihood(views, frame)
    np.testing.assert_allclose(half, 0.5 * one)


@pytest.mark.parametrize("n_cams, n", [(2, 1), (2, 400), (3, 400), (3, 1)])
def test_shapes_and_unseen_particles_are_finite(rng, n_cams, n):
    images = tuple(
        rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(n_cams - 1)
    ) + (None,)
    frame = Frame(0, 0.0, images)  # the last camera has no image this frame
    views = random_views(rng, n_cams, n)
    cue = build_skin_cue(SkinCueParams())
    cue.start(frame, views, TargetInfo(np.zeros(3), 0.1, [None] * n_cams))
    ll = cue.log_likelihood(views, frame)
    assert ll.shape == (n,) and ll.dtype == np.float64 and np.all(np.isfinite(ll))
    # a particle no camera sees gets the worst value in each camera: never a reward
    nobody = views_at(
        np.full((n_cams, 1, 2), np.nan), np.full((n_cams, 1), np.nan), np.zeros((n_cams, 1), bool)
    )
    assert cue.log_likelihood(nobody, frame)[0] == pytest.approx(n_cams * math.log(1e-4))
    assert np.all(ll >= n_cams * math.log(1e-4) - 1e-9)


def test_skin_probability_uses_every_camera(rng):
    skin_bgr = cv2.cvtColor(np.full((1, 1, 3), (10, 120, 200), np.uint8), cv2.COLOR_HSV2BGR)[0, 0]
    skin = np.tile(skin_bgr, (30, 40, 1))
    grey = np.full((30, 40, 3), 128, np.uint8)
    views = views_at(np.full((2, 1, 2), 15.0), np.full((2, 1), 5.0))
    cue = build_skin_cue(SkinCueParams())
    both = cue.log_likelihood(views, Frame(0, 0.0, (skin, skin)))[0]
    one = cue.log_likelihood(views, Frame(0, 0.0, (skin, grey)))[0]
    assert both > one > 2 * math.log(1e-4)
