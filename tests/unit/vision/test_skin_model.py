"""The hue-saturation skin model (Eq. 15): training, files, lookups."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.interfaces import Frame
from cuetrack.vision.skin_model import SkinModel, frame_skin_probability, read_uci_file
from cuetrack_plugins.skin.default_model import default_skin_model


def _uci(shared_data):
    return shared_data / "uci_skin_segmentation" / "Skin_NonSkin.txt"


def test_uci_half_split_accuracy_above_098(shared_data, rng):
    pixels, labels = read_uci_file(_uci(shared_data))
    assert pixels.shape == (245057, 3) and int((labels == 1).sum()) == 50859
    order = rng.permutation(labels.size)
    train, test = order[: labels.size // 2], order[labels.size // 2 :]
    model = SkinModel.from_pixels(pixels[train][labels[train] == 1])
    predicted = model.classify_pixels(pixels[test])
    accuracy = np.mean(predicted == (labels[test] == 1))
    assert accuracy > 0.98


def test_shipped_model_loads_without_shared_data():
    model = default_skin_model()
    assert model.histogram.shape == (30, 32)
    assert model.histogram.sum() == pytest.approx(1.0)
    assert "UCI" in model.provenance and "CC BY 4.0" in model.provenance
    assert default_skin_model() is model  # loaded once


def test_shipped_model_is_the_one_the_uci_data_trains(shared_data):
    trained = SkinModel.from_uci_file(_uci(shared_data))
    np.testing.assert_allclose(default_skin_model().histogram, trained.histogram, atol=1e-12)


def test_from_pixels_counts_hue_saturation_bins_and_ignores_value():
    hsv = np.array([[[10, 200, 255]], [[10, 200, 40]], [[100, 10, 200]]], np.uint8)
    bgr = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR).reshape(-1, 3)
    back = cv2.cvtColor(bgr.reshape(-1, 1, 3), cv2.COLOR_BGR2HSV).reshape(-1, 3).astype(int)
    model = SkinModel.from_pixels(bgr, 30, 32)
    expected = np.zeros((30, 32))
    for h, s, _ in back:
        expected[h * 30 // 180, s * 32 // 256] += 1 / 3
    np.testing.assert_allclose(model.histogram, expected)


def test_probability_image_is_a_per_pixel_lookup(rng):
    model = default_skin_model()
    bgr = rng.integers(0, 256, (9, 11, 3), dtype=np.uint8)
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV).astype(int)
    expected = model.histogram[hsv[..., 0] * 30 // 180, hsv[..., 1] * 32 // 256]
    prob = model.probability_image(bgr)
    assert prob.dtype == np.float32 and prob.shape == (9, 11)
    np.testing.assert_allclose(prob, expected, rtol=1e-6)
    np.testing.assert_array_equal(model.skin_mask(bgr), prob >= 0.006)
    frame = Frame(0, 0.0, (bgr,))
    assert frame_skin_probability(frame, 0, model) is frame_skin_probability(frame, 0, model)


def test_from_images_uses_the_masked_pixels(rng):
    image = rng.integers(0, 256, (10, 12, 3), dtype=np.uint8)
    mask = np.zeros((10, 12), np.uint8)
    mask[2:6, 3:9] = 255
    from_images = SkinModel.from_images([image], [mask])
    from_pixels = SkinModel.from_pixels(image[mask > 0])
    np.testing.assert_array_equal(from_images.histogram, from_pixels.histogram)


def test_save_load_round_trip(tmp_path, rng):
    model = SkinModel.from_pixels(
        rng.integers(0, 256, (500, 3), dtype=np.uint8), 12, 16, provenance="test pixels"
    )
    path = tmp_path / "model.npz"
    model.save(path)
    loaded = SkinModel.load(path)
    np.testing.assert_array_equal(loaded.histogram, model.histogram)
    assert loaded.provenance == "test pixels" and (loaded.n_h, loaded.n_s) == (12, 16)


def _write(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def _good(**override):
    hist = np.full((30, 32), 1 / 960)
    arrays = dict(histogram=hist, n_h=30, n_s=32, format_version=1, provenance="x")
    arrays.update(override)
    return arrays


@pytest.mark.parametrize(
    "name, arrays, message",
    [
        ("wrong_shape.npz", _good(histogram=np.full((30, 16), 1 / 480)), "shape"),
        ("wrong_keys.npz", {"hist": np.ones(3)}, "missing key"),
        (
            "negative.npz",
            _good(histogram=np.full((30, 32), 1 / 960) * np.where(np.arange(32) == 0, -1, 1)),
            "negative",
        ),
        ("nan.npz", _good(histogram=np.full((30, 32), np.nan)), "NaN"),
        ("unnormalised.npz", _good(histogram=np.ones((30, 32))), "not normalised"),
        ("version.npz", _good(format_version=7), "format_version"),
    ],
)
def test_bad_model_files_are_one_line_errors_naming_the_file(tmp_path, name, arrays, message):
    path = _write(tmp_path / name, **arrays)
    with pytest.raises(DataError, match=message) as err:
        SkinModel.load(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_missing_and_non_npz_files_are_one_line_errors(tmp_path):
    np.save(tmp_path / "array.npy", np.ones((30, 32)))
    for path in (tmp_path / "absent.npz", tmp_path / "text.npz", tmp_path / "array.npy"):
        if path.name == "text.npz":
            path.write_text("not a zip")
        with pytest.raises(DataError) as err:
            SkinModel.load(path)
        assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_bad_uci_files_are_one_line_errors(tmp_path):
    bad = tmp_path / "skin.txt"
    bad.write_text("1 2 3 1\n4 5 6 9\n")
    with pytest.raises(DataError, match="labels") as err:
        SkinModel.from_uci_file(bad)
    assert str(bad) in str(err.value)
    bad.write_text("1 2 3\n")
    with pytest.raises(DataError, match="4 columns"):
        read_uci_file(bad)
    with pytest.raises(DataError, match="not found"):
        read_uci_file(tmp_path / "absent.txt")
