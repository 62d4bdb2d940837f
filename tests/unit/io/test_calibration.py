"""calibration.yml: round trips, every validation error, atomic writes, pluggable loaders."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.config.rigs import load_rig
from cuetrack.errors import DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io.calibration import (
    OpenCVYamlLoader,
    read_calibration,
    validate_rig,
    write_calibration,
)
from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.host import PluginHost


def assert_same_rig(a: Rig, b: Rig) -> None:
    assert a.n_cameras == b.n_cameras
    for ca, cb in zip(a.cameras, b.cameras):
        np.testing.assert_array_equal(ca.K, cb.K)
        np.testing.assert_array_equal(ca.D, cb.D)
        assert (ca.width, ca.height) == (cb.width, cb.height)
    np.testing.assert_allclose(a.R, b.R, atol=1e-15)
    np.testing.assert_allclose(a.T, b.T, atol=1e-15)


def write_keys(path: Path, **keys: object) -> Path:
    """A FileStorage YAML with exactly ``keys`` (matrices as arrays, sizes as ints)."""
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
    for key, value in keys.items():
        storage.write(key, value)
    storage.release()
    return path


def valid_keys(rig: Rig) -> dict[str, object]:
    return {
        "image_width": rig.cameras[0].width,
        "image_height": rig.cameras[0].height,
        "K1": rig.cameras[0].K,
        "K2": rig.cameras[1].K,
        "D1": rig.cameras[0].D.reshape(1, -1),
        "D2": rig.cameras[1].D.reshape(1, -1),
        "R": rig.R[1],
        "T": rig.T[1].reshape(3, 1),
    }


def test_round_trip_is_exact(tmp_path, rig):
    path = tmp_path / "calibration.yml"
    write_calibration(path, rig)
    assert path.read_text().startswith("%YAML:1.0")
    assert_same_rig(read_calibration(path), rig)


def test_reads_a_file_written_by_plain_filestorage(tmp_path, rig):
    path = write_keys(tmp_path / "calibration.yml", **valid_keys(rig))
    assert_same_rig(read_calibration(path), rig)


@pytest.mark.parametrize("n_coefficients", [4, 8, 12, 14])
def test_distortion_lengths_round_trip(tmp_path, rig, n_coefficients):
    cams = [
        Camera(c.K, np.linspace(0.001, 0.01, n_coefficients), c.width, c.height)
        for c in rig.cameras
    ]
    other = Rig(tuple(cams), rig.R, rig.T)
    write_calibration(tmp_path / "c.yml", other)
    assert read_calibration(tmp_path / "c.yml").cameras[1].D.shape == (n_coefficients,)


def test_column_vectors_of_other_tools_are_read(tmp_path, rig):
    keys = valid_keys(rig) | {"D1": rig.cameras[0].D.reshape(-1, 1), "T": rig.T[1].reshape(1, 3)}
    got = read_calibration(write_keys(tmp_path / "c.yml", **keys))
    assert_same_rig(got, rig)


def test_more_cameras_round_trip_with_extension_keys(tmp_path, rig):
    R3, _ = cv2.Rodrigues(np.array([0.0, 0.3, 0.0]))
    cameras = (*rig.cameras, rig.cameras[0])
    four = Rig(
        (*cameras, rig.cameras[1]),
        np.stack([*rig.R, R3, R3.T]),
        np.stack([*rig.T, [0.1, 0.0, 0.0], [0.0, 0.2, 0.0]]),
    )
    path = tmp_path / "c.yml"
    write_calibration(path, four)
    text = path.read_text()
    assert all(key in text for key in ("K3:", "D3:", "R3:", "T3:", "K4:", "T4:"))
    assert_same_rig(read_calibration(path), four)


def test_write_re_references_a_rig_not_in_camera_0_coordinates(tmp_path, rig):
    R0, _ = cv2.Rodrigues(np.array([0.1, 0.2, 0.3]))
    world = Rig(
        rig.cameras,
        np.stack([R0, rig.R[1] @ R0]),
        np.stack([[0.0, 0.0, 1.0], rig.R[1] @ [0.0, 0.0, 1.0] + rig.T[1]]),
    )
    write_calibration(tmp_path / "c.yml", world)
    got = read_calibration(tmp_path / "c.yml")
    np.testing.assert_allclose(got.R[1], rig.R[1], atol=1e-12)
    np.testing.assert_allclose(got.T[1], rig.T[1], atol=1e-12)


# --- errors ---------------------------------------------------------------------------------


def test_missing_file(tmp_path):
    with pytest.raises(DataError, match=r"calibration.yml: calibration file not found"):
        read_calibration(tmp_path / "calibration.yml")


@pytest.mark.parametrize(
    "text",
    [
        "%YAML:1.0\nK1: !!opencv-matrix\n  rows: 3\n  cols: [\n",
        "",
        "image_width: 640\n",  # plain YAML without OpenCV's header
        "\x00\x01 binary",
    ],
    ids=["broken", "empty", "no-header", "binary"],
)
def test_unparsable_file(tmp_path, text):
    path = tmp_path / "calibration.yml"
    path.write_text(text)
    with pytest.raises(
        DataError, match=r"calibration.yml: cannot be parsed as OpenCV FileStorage"
    ) as err:
        read_calibration(path)
    assert "\n" not in str(err.value)


def test_header_only_file(tmp_path):
    path = tmp_path / "calibration.yml"
    path.write_text("%YAML:1.0\n")
    with pytest.raises(DataError, match="calibration.yml: holds no keys"):
        read_calibration(path)


@pytest.mark.parametrize("key", ["image_width", "image_height", "K1", "K2", "D1", "D2", "R", "T"])
def test_missing_key(tmp_path, rig, key):
    keys = valid_keys(rig)
    del keys[key]
    path = write_keys(tmp_path / "calibration.yml", **keys)
    with pytest.raises(DataError, match=rf"calibration.yml: missing key '{key}'$"):
        read_calibration(path)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("K2", np.ones((3, 2)), "key 'K2' must be a 3x3 matrix, got 3x2"),
        (
            "D1",
            np.zeros((1, 6)),
            "key 'D1' must be a 1x4 or 1x5 or 1x8 or 1x12 or 1x14 matrix, got 1x6",
        ),
        ("R", np.eye(2), "key 'R' must be a 3x3 matrix, got 2x2"),
        ("T", np.zeros((2, 1)), "key 'T' must be a 3x1 or 1x3 matrix, got 2x1"),
        ("K1", "not a matrix", "key 'K1' must be an !!opencv-matrix"),
    ],
)
def test_wrong_shape(tmp_path, rig, key, value, message):
    path = write_keys(tmp_path / "calibration.yml", **(valid_keys(rig) | {key: value}))
    with pytest.raises(DataError, match=f"calibration.yml: {message}"):
        read_calibration(path)


@pytest.mark.parametrize(
    ("key", "bad"), [("K1", np.nan), ("T", np.inf), ("D2", -np.inf), ("R", np.nan)]
)
def test_non_finite_values(tmp_path, rig, key, bad):
    keys = valid_keys(rig)
    value = np.array(keys[key], dtype=np.float64)
    value.flat[0] = bad
    path = write_keys(tmp_path / "calibration.yml", **(keys | {key: value}))
    with pytest.raises(DataError, match=f"calibration.yml: key '{key}' contains NaN or infinite"):
        read_calibration(path)


@pytest.mark.parametrize(("key", "value"), [("image_width", 0), ("image_height", -480)])
def test_non_positive_image_size(tmp_path, rig, key, value):
    path = write_keys(tmp_path / "calibration.yml", **(valid_keys(rig) | {key: value}))
    with pytest.raises(DataError, match=f"calibration.yml: key '{key}' must be positive"):
        read_calibration(path)


def test_fractional_image_size(tmp_path, rig):
    path = write_keys(tmp_path / "calibration.yml", **(valid_keys(rig) | {"image_width": 640.5}))
    with pytest.raises(DataError, match="key 'image_width' must be an integer"):
        read_calibration(path)


def test_singular_K(tmp_path, rig):
    K = rig.cameras[1].K.copy()
    K[0, 0] = 0.0
    path = write_keys(tmp_path / "calibration.yml", **(valid_keys(rig) | {"K2": K}))
    with pytest.raises(DataError, match="calibration.yml: key 'K2' is singular"):
        read_calibration(path)


def test_K_last_row(tmp_path, rig):
    K = rig.cameras[0].K.copy()
    K[2] = [0.0, 0.0, 2.0]
    path = write_keys(tmp_path / "calibration.yml", **(valid_keys(rig) | {"K1": K}))
    with pytest.raises(
        DataError, match=r"calibration.yml: key 'K1' must have last row \[0, 0, 1\]"
    ):
        read_calibration(path)


def test_negative_focal_length(tmp_path, rig):
    K = rig.cameras[0].K.copy()
    K[1, 1] = -K[1, 1]
    path = write_keys(tmp_path / "calibration.yml", **(valid_keys(rig) | {"K1": K}))
    with pytest.raises(DataError, match="key 'K1' must have positive focal lengths"):
        read_calibration(path)


def test_R_not_orthonormal(tmp_path, rig):
    path = write_keys(tmp_path / "calibration.yml", **(valid_keys(rig) | {"R": rig.R[1] * 1.01}))
    with pytest.raises(
        DataError, match=r"calibration.yml: key 'R' is not a rotation: \|R\^T R - I\|"
    ):
        read_calibration(path)


def test_R_reflection(tmp_path, rig):
    path = write_keys(
        tmp_path / "calibration.yml", **(valid_keys(rig) | {"R": np.diag([1.0, 1.0, -1.0])})
    )
    with pytest.raises(DataError, match="calibration.yml: key 'R' is a reflection"):
        read_calibration(path)


def test_extension_keys_must_be_consecutive(tmp_path, rig):
    keys = valid_keys(rig) | {
        "K4": rig.cameras[0].K,
        "D4": np.zeros((1, 5)),
        "R4": np.eye(3),
        "T4": np.zeros((3, 1)),
    }
    path = write_keys(tmp_path / "calibration.yml", **keys)
    with pytest.raises(DataError, match="key 'K4' found but 'K3' is missing"):
        read_calibration(path)


def test_extension_camera_needs_all_its_keys(tmp_path, rig):
    keys = valid_keys(rig) | {"K3": rig.cameras[0].K, "D3": np.zeros((1, 5)), "R3": np.eye(3)}
    path = write_keys(tmp_path / "calibration.yml", **keys)
    with pytest.raises(DataError, match="missing key 'T3'"):
        read_calibration(path)


def test_write_validates_and_leaves_existing_file_untouched(tmp_path, rig):
    path = tmp_path / "calibration.yml"
    write_calibration(path, rig)
    before = path.read_bytes()
    bad = Rig(rig.cameras, np.stack([np.eye(3), rig.R[1] * 2.0]), rig.T)
    with pytest.raises(DataError, match="calibration.yml: key 'R' is not a rotation"):
        write_calibration(path, bad)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["calibration.yml"]  # no temporary left


def test_a_camera_of_another_size_has_its_own_size_keys(tmp_path, rig):
    """A camera turned upright (portrait beside landscape): optional image_width2/height2."""
    turned = Camera(rig.cameras[1].K, rig.cameras[1].D, 48, 64)
    path = tmp_path / "c.yml"
    write_calibration(path, Rig.stereo(rig.cameras[0], turned, rig.R[1], rig.T[1]))
    text = path.read_text()
    assert "image_width2: 48" in text and "image_height2: 64" in text
    back = read_calibration(path)
    assert [(c.width, c.height) for c in back.cameras] == [(64, 48), (48, 64)]
    write_calibration(path, rig)  # same sizes: the standard keys only
    assert "image_width2" not in path.read_text()


def test_validate_rig_rejects_bad_distortion_length(rig):
    odd = Camera(rig.cameras[1].K, np.zeros(3), 64, 48)
    with pytest.raises(DataError, match="key 'D2' must have 4, 5, 8, 12, 14 coefficients, got 3"):
        validate_rig(Rig.stereo(rig.cameras[0], odd, rig.R[1], rig.T[1]))


def test_write_to_missing_folder_is_one_line(tmp_path, rig):
    with pytest.raises(DataError, match="cannot be written") as err:
        write_calibration(tmp_path / "nowhere" / "c.yml", rig)
    assert "\n" not in str(err.value)


# --- loaders ----------------------------------------------------------------------------------


class _CorePlugin:
    """The core's registration of the OpenCV-YAML loader (as builtin_plugin does it)."""

    @hookimpl
    def cuetrack_register_calibration_loaders(self, register):
        register("opencv_yaml", lambda params, context: OpenCVYamlLoader())


@pytest.fixture
def registry():
    from cuetrack_plugins.caliscope import plugin as caliscope_plugin

    host = PluginHost(
        load_entry_points=False, extra=[("core", _CorePlugin()), ("caliscope", caliscope_plugin)]
    )
    return host.registry


def test_load_rig_reads_yaml_and_sequence_folders(tmp_path, rig, registry):
    write_calibration(tmp_path / "calibration.yml", rig)
    assert_same_rig(load_rig(tmp_path / "calibration.yml", registry=registry), rig)
    assert_same_rig(load_rig(tmp_path, registry=registry), rig)


def test_load_rig_selects_and_re_references_cameras(tmp_path, rig, registry):
    write_calibration(tmp_path / "calibration.yml", rig)
    swapped = load_rig(tmp_path / "calibration.yml", cameras=[1, 0], registry=registry)
    np.testing.assert_allclose(swapped.R[1], rig.R[1].T, atol=1e-12)
    np.testing.assert_allclose(swapped.T[1], -rig.R[1].T @ rig.T[1], atol=1e-12)


def test_load_rig_unknown_camera_lists_available(tmp_path, rig, registry):
    write_calibration(tmp_path / "calibration.yml", rig)
    with pytest.raises(
        DataError, match="calibration.yml: unknown camera id 5; available ids: 0, 1$"
    ):
        load_rig(tmp_path / "calibration.yml", cameras=[0, 5], registry=registry)


def test_load_rig_without_a_loader(tmp_path, registry):
    path = tmp_path / "calib.json5"
    path.write_text("{}")
    with pytest.raises(
        DataError,
        match=r"calib.json5: no calibration loader can read this \(loaders tried: caliscope, opencv_yaml\)",
    ):
        load_rig(path, registry=registry)


def test_load_rig_missing_path(tmp_path, registry):
    with pytest.raises(DataError, match="nothing.yml: calibration not found"):
        load_rig(tmp_path / "nothing.yml", registry=registry)


def test_load_rig_with_installed_plugins(tmp_path, rig):
    write_calibration(tmp_path / "calibration.yml", rig)
    assert_same_rig(load_rig(tmp_path / "calibration.yml"), rig)
