"""The example edge cue's own pieces (the Cue contract itself is tests/contract)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack import ConfigError, Frame, ParticleViews

edge = pytest.importorskip("cuetrack_edge_cue.cue", reason="pip install ./tests/example_plugin")
EdgeCueParams = pytest.importorskip("cuetrack_edge_cue.params").EdgeCueParams


def whole_image_gradient(image: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32)
    if sigma > 0:
        k = 2 * int(np.ceil(3 * sigma)) + 1
        grey = cv2.GaussianBlur(grey, (k, k), sigma)
    return (
        cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3, scale=0.125),
        cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3, scale=0.125),
    )


def disk_image(centre=(70.0, 50.0), radius=20.0, size=(100, 150)) -> np.ndarray:
    image = np.full((*size, 3), 60, np.uint8)
    cv2.circle(
        image, (int(centre[0]), int(centre[1])), int(radius), (200, 200, 200), -1, cv2.LINE_AA
    )
    return image


def views_of(
    centres: np.ndarray, radii: np.ndarray, visible: np.ndarray | None = None
) -> ParticleViews:
    n = centres.shape[0]
    vis = np.ones((1, n), bool) if visible is None else visible
    return ParticleViews(
        np.zeros((n, 7)), centres[None].astype(float), radii[None].astype(float), vis
    )


@pytest.mark.parametrize("sigma", [0.0, 1.0, 2.5])
def test_tiles_equal_the_whole_image_gradient(rng, sigma):
    image = rng.integers(0, 256, (101, 133, 3), dtype=np.uint8)
    field = edge.GradientField(image, sigma)
    # Ask for scattered small regions first, then everything: each tile is exact when it is made.
    for x, y in rng.integers(0, 100, (5, 2)):
        field.ensure(x, y, x + 3, y + 3)
    partial = field.done.copy()
    field.ensure(0, 0, 132, 100)
    assert partial.any() and not partial.all() and field.done.all()
    gx, gy = whole_image_gradient(image, sigma)
    np.testing.assert_allclose(field.gradient[..., 0], gx, atol=1e-4)
    np.testing.assert_allclose(field.gradient[..., 1], gy, atol=1e-4)


def test_only_the_region_of_the_particles_is_computed():
    cue = edge.EdgeOutlineCue(EdgeCueParams())
    frame = Frame(0, 0.0, (np.zeros((480, 640, 3), np.uint8),))
    cue.log_likelihood(views_of(np.array([[100.0, 100.0]]), np.array([10.0])), frame)
    field = edge.gradient_field(frame, 0, EdgeCueParams().blur_sigma_px)
    assert 0 < field.done.sum() <= 4  # one 32 px tile, or the few the circle straddles


def test_the_true_outline_scores_highest():
    cue = edge.EdgeOutlineCue(EdgeCueParams())
    frame = Frame(0, 0.0, (disk_image(),))
    centres = np.array([[70.0, 50.0], [70.0, 50.0], [70.0, 50.0], [90.0, 50.0], [22.0, 50.0]])
    radii = np.array([20.0, 12.0, 28.0, 20.0, 20.0])
    scores = cue.camera_scores(views_of(centres, radii), frame, 0)
    assert scores[0] > 0.9  # a strong edge all around, normal to the circle
    assert np.all(scores[0] > scores[1:])
    assert scores[4] < 0.05  # flat background


def test_unseen_particles_and_missing_images_score_zero():
    cue = edge.EdgeOutlineCue(EdgeCueParams(gain=3.0))
    centres = np.array([[70.0, 50.0], [np.nan, np.nan], [70.0, 50.0]])
    radii = np.array([20.0, np.nan, 20.0])
    visible = np.array([[True, False, False]])
    out = cue.log_likelihood(views_of(centres, radii, visible), Frame(0, 0.0, (disk_image(),)))
    assert out[0] > 2.7 and out[1] == 0.0 and out[2] == 0.0
    out = cue.log_likelihood(views_of(centres, radii, visible), Frame(0, 0.0, (None,)))
    np.testing.assert_array_equal(out, 0.0)


def test_a_circle_half_outside_the_image_scores_its_inside_half():
    cue = edge.EdgeOutlineCue(EdgeCueParams())
    frame = Frame(0, 0.0, (disk_image(centre=(5.0, 50.0)),))
    scores = cue.camera_scores(views_of(np.array([[5.0, 50.0]]), np.array([20.0])), frame, 0)
    assert 0.3 < scores[0] < 0.6


@pytest.mark.parametrize(
    "key, value",
    [
        ("gain", -1.0),
        ("samples", 2),
        ("radius_scale", 0.0),
        ("edge_scale", 0.0),
        ("blur_sigma_px", -1.0),
    ],
)
def test_bad_parameters_name_the_key(key, value):
    params = EdgeCueParams(**{key: value})
    with pytest.raises(ConfigError, match=rf"^tracker\.cue_params\.edge\.{key} = ") as err:
        edge.validate(params, "tracker.cue_params.edge")
    assert "\n" not in str(err.value)
