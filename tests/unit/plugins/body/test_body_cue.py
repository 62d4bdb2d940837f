"""The body-histogram cue (Eqs. 16-18): target capture, likelihood peak, unseen particles, adaptation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cuetrack.config.build import BuildContext
from cuetrack.errors import ConfigError
from cuetrack.interfaces import Cue, Estimate, Frame, ParticleViews, TargetInfo
from cuetrack.plugin_host import PluginHost
from cuetrack.vision.colour import bhattacharyya_distance, hsv_bin_image, region_histograms
from cuetrack_plugins.body.cue import BodyHistogramCue, build_body_cue
from cuetrack_plugins.body.params import BodyCueParams


def views_at(centres, radii, visible=None) -> ParticleViews:
    n = centres.shape[1]
    vis = np.ones(radii.shape, bool) if visible is None else visible
    return ParticleViews(np.zeros((n, 7)), centres, radii, vis)


def head_of(box):
    x, y, w, h = box
    return np.array([x + w / 2, y + h / 2]), w / 2


def target_info(boxes):
    return TargetInfo(np.zeros(3), 0.1, list(boxes))


def test_registered_with_its_schema_and_validated():
    registry = PluginHost().registry
    assert registry.get("cue", "body").schema is BodyCueParams
    cue = BuildContext(registry).build("cue", "body", {"sigma2": 0.2})
    assert (
        isinstance(cue, BodyHistogramCue)
        and isinstance(cue, Cue)
        and cue.sigma2 == 0.2
        and cue.n_bins == 970
    )
    with pytest.raises(ConfigError) as err:
        BuildContext(registry).build(
            "cue", "body", {"sigma2": -1.0}, path="tracker.cue_params.body"
        )
    assert "tracker.cue_params.body.sigma2" in str(err.value) and "-1.0" in str(err.value)


@pytest.mark.parametrize(
    "field, value", [("adapt_rate", 1.5), ("samples_per_side", 0), ("n_h", 181), ("v_min", 2.0)]
)
def test_bad_values_are_config_errors(field, value):
    with pytest.raises(ConfigError, match=field):
        build_body_cue(BodyCueParams(**{field: value}))


def test_target_is_the_torso_square_below_the_face_box(astronaut):
    image, box = astronaut
    cue = build_body_cue(BodyCueParams())
    frame = Frame(0, 0.0, (image,))
    cue.start(frame, views_at(np.zeros((1, 1, 2)), np.ones((1, 1))), target_info([box]))
    centre, radius = head_of(box)
    bins = hsv_bin_image(image, 30, 32, 10)
    expected, valid = region_histograms(
        bins, (centre + [0, 2 * radius])[None], np.array([radius]), 970, 12
    )
    assert valid[0]
    np.testing.assert_allclose(cue.targets[0], expected[0], atol=1e-12)


def test_likelihood_peaks_at_the_target_region(astronaut):
    image, box = astronaut
    frame = Frame(0, 0.0, (image, image))
    centre, radius = head_of(box)
    cue = build_body_cue(BodyCueParams())
    cue.start(frame, views_at(np.zeros((2, 1, 2)), np.ones((2, 1))), target_info([box, box]))
    shifts = np.array(
        [[0, 0]]
        + [
            [d * sx, d * sy]
            for d in (0.5, 1.0, 2.0)
            for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1))
        ]
    )
    centres = (centre + shifts * radius)[None].repeat(2, axis=0)
    ll = cue.log_likelihood(views_at(centres, np.full((2, len(shifts)), radius)), frame)
    assert np.argmax(ll) == 0
    at_target = 2 * (-0.5 * math.log(2 * math.pi * 0.12))  # D = 0 in both cameras
    assert ll[0] == pytest.approx(at_target, abs=1e-9)
    assert np.all(ll[1:] < ll[0] - 0.2)
    assert ll[-4:].max() < ll[1:5].min()  # further away is worse


def test_camera_without_box_takes_the_mean_projection(astronaut, rng):
    image, box = astronaut
    centre, radius = head_of(box)
    frame = Frame(0, 0.0, (image, image))
    centres = np.stack([np.zeros((50, 2)), centre + rng.normal(0, 2, (50, 2))])
    radii = np.stack([np.ones(50), np.full(50, radius)])
    cue = build_body_cue(BodyCueParams())
    cue.start(frame, views_at(centres, radii), target_info([box, None]))
    assert float(bhattacharyya_distance(cue.targets[1], cue.targets[0])) < 0.2


def test_camera_without_image_at_start_captures_later(astronaut):
    image, box = astronaut
    centre, radius = head_of(box)
    cue = build_body_cue(BodyCueParams())
    views = views_at(centre[None, None].repeat(2, axis=0), np.full((2, 1), radius))
    cue.start(Frame(0, 0.0, (image, None)), views, target_info([box, None]))
    assert cue.targets[0] is not None and cue.targets[1] is None
    ll = cue.log_likelihood(views, Frame(1, 0.1, (image, image)))
    assert cue.targets[1] is not None and np.isfinite(ll).all()


@pytest.mark.parametrize("n_cams, n", [(2, 1), (2, 400), (3, 400), (3, 1)])
def test_shapes_and_unseen_particles_are_finite(rng, n_cams, n):
    images = tuple(
        rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(n_cams - 1)
    ) + (None,)
    frame = Frame(0, 0.0, images)
    cue = build_body_cue(BodyCueParams())
    cue.start(
        frame,
        views_at(np.full((n_cams, 1, 2), 300.0), np.full((n_cams, 1), 30.0)),
        target_info([None] * n_cams),
    )
    centres = rng.uniform(-100, 700, (n_cams, n, 2))
    radii = rng.uniform(3, 80, (n_cams, n))
    visible = rng.random((n_cams, n)) < 0.7
    centres[0, 0], radii[0, 0], visible[0, 0] = np.nan, np.nan, False
    ll = cue.log_likelihood(views_at(centres, radii, visible), frame)
    assert ll.shape == (n,) and ll.dtype == np.float64 and np.all(np.isfinite(ll))
    assert np.all(ll >= n_cams * cue.unseen_log_lik - 1e-9)
    # a visible head whose torso square lies entirely below the image is unseen there
    below = views_at(np.full((n_cams, 1, 2), [300.0, 470.0]), np.full((n_cams, 1), 100.0))
    below.centres[:, 0, 1] = 479.0
    below.radii[:] = 5.0  # square centred at v = 489, half side 5: outside
    assert cue.log_likelihood(below, frame)[0] == pytest.approx(n_cams * cue.unseen_log_lik)


def test_unseen_value_is_the_worst_distance():
    cue = build_body_cue(BodyCueParams(sigma2=0.12))
    assert cue.unseen_log_lik == pytest.approx(-1 / 0.24 - 0.5 * math.log(2 * math.pi * 0.12))
    assert cue.unseen_log_lik == pytest.approx(float(cue.log_likelihood_of_distance(np.array(1.0))))


def _two_colour_image(top_bgr, bottom_bgr):
    image = np.zeros((200, 200, 3), np.uint8)
    image[:100] = top_bgr
    image[100:] = bottom_bgr
    return image


def test_adaptation_follows_a_good_match_only():
    box = np.array([80, 20, 40, 40])  # torso square: centre (100, 80), half side 20
    start_image = _two_colour_image((0, 0, 200), (0, 0, 200))
    est_views = views_at(np.array([[[100.0, 40.0]]]), np.array([[20.0]]))
    estimate = Estimate(position=np.zeros(3))

    frozen = build_body_cue(BodyCueParams())
    frozen.start(Frame(0, 0.0, (start_image,)), est_views, target_info([box]))
    before = frozen.targets[0].copy()
    frozen.end_step(
        Frame(1, 0.1, (_two_colour_image((0, 0, 200), (200, 0, 0)),)), est_views, estimate
    )
    np.testing.assert_array_equal(frozen.targets[0], before)  # adapt_rate = 0: off

    cue = build_body_cue(BodyCueParams(adapt_rate=0.1, adapt_max_distance=0.9))
    cue.start(Frame(0, 0.0, (start_image,)), est_views, target_info([box]))
    half_changed = _two_colour_image(
        (0, 0, 200), (200, 0, 0)
    )  # the square's bottom half turns blue
    cue.end_step(Frame(1, 0.1, (half_changed,)), est_views, estimate)
    observed, _ = region_histograms(
        hsv_bin_image(half_changed, 30, 32, 10),
        np.array([[100.0, 80.0]]),
        np.array([20.0]),
        970,
        12,
    )
    np.testing.assert_allclose(cue.targets[0], 0.9 * before + 0.1 * observed[0], atol=1e-12)

    strict = build_body_cue(BodyCueParams(adapt_rate=0.1, adapt_max_distance=0.3))
    strict.start(Frame(0, 0.0, (start_image,)), est_views, target_info([box]))
    strict.end_step(Frame(1, 0.1, (half_changed,)), est_views, estimate)  # D = 0.54: poor match
    np.testing.assert_array_equal(strict.targets[0], before)


def test_full_image_and_per_sample_binning_agree(rng):
    image = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    cue = build_body_cue(BodyCueParams())
    cue.start(
        Frame(0, 0.0, (image,)),
        views_at(np.array([[[40.0, 20.0]]]), np.array([[8.0]])),
        target_info([None]),
    )
    centres = rng.uniform(0, 80, (1, 400, 2))
    radii = rng.uniform(2, 20, (1, 400))
    many = cue.log_likelihood(
        views_at(centres, radii), Frame(1, 0.0, (image,))
    )  # bins the whole image
    frame = Frame(2, 0.0, (image,))
    few = np.concatenate(
        [
            cue.log_likelihood(views_at(centres[:, i : i + 1], radii[:, i : i + 1]), frame)
            for i in range(0, 400, 37)
        ]
    )
    assert ("hsv_bins", 0, 30, 32, 10, 0.1, 0.2) not in frame.cache  # bins only the samples
    np.testing.assert_allclose(few, many[::37], atol=1e-12)
