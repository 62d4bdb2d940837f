"""Calibration files: OpenCV FileStorage YAML (``calibration.yml``) and pluggable loaders.

The format (``/work/shared/formats.md``)::

    %YAML:1.0
    ---
    image_width: 640          # int, pixels (every camera)
    image_height: 480
    K1: !!opencv-matrix ...   # 3x3 intrinsics of the left camera
    K2: ...                   # 3x3 intrinsics of the right camera
    D1: ...                   # 1x4, 1x5, 1x8, 1x12 or 1x14 distortion (OpenCV order); kx1 is read too
    D2: ...
    R: ...                    # 3x3, left- to right-camera coordinates: p_right = R p_left + T
    T: ...                    # 3x1 metres (1x3 is read too)

Extension for rigs of more than two cameras (optional keys, ignored by stereo-only tools): camera
``n >= 3`` is ``Kn``, ``Dn``, ``Rn``, ``Tn`` (``K3``, ``D3``, ``R3``, ``T3``, ``K4``, ...), where
``Rn``, ``Tn`` map camera-1 (left, reference) coordinates to camera ``n``:
``p_n = Rn p_left + Tn``. Camera numbers must be consecutive. A camera whose image size differs
from camera 1's (a camera mounted sideways, its frames turned upright) has the optional keys
``image_widthN``, ``image_heightN`` (``image_width2`` ...); the others have camera 1's size.

:func:`cuetrack.config.rigs.load_rig` reads any calibration a registered loader understands (kind
``calibration_loader``): this OpenCV YAML (:class:`OpenCVYamlLoader`), caliscope's
``camera_array.toml`` (plugin ``caliscope``), third-party formats.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cuetrack.errors import DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig

#: Distortion vector lengths OpenCV understands.
DISTORTION_LENGTHS = (4, 5, 8, 12, 14)
#: Largest tolerated ``|R^T R - I|`` entry of a rotation matrix.
ORTHONORMAL_TOL = 1e-3
#: File name of the calibration inside a sequence folder.
CALIBRATION_FILE = "calibration.yml"


# ----------------------------------------------------------------------------------------------
# reading


def read_calibration(path: str | os.PathLike[str]) -> Rig:
    """Read an OpenCV-YAML calibration file into a :class:`Rig` (camera 0 = left).

    Parameters
    ----------
    path : path-like
        ``calibration.yml`` (or a sequence folder that contains one).

    Returns
    -------
    Rig
        Two cameras, or more with the ``K3``/``D3``/``R3``/``T3`` extension keys.

    Raises
    ------
    DataError
        Missing or unparsable file, missing key, wrong shape, NaN/inf, non-positive image size,
        singular K or ``K[2] != [0, 0, 1]``, R not a rotation; numbers no real rig has
        (:func:`check_rig_sanity`: T in millimetres, intrinsics of another image size, ...);
        one line naming the file and key.
    """
    path = Path(path)
    if path.is_dir() and (path / CALIBRATION_FILE).is_file():
        path = path / CALIBRATION_FILE
    storage = _open_storage(path)
    try:
        keys = _top_level_keys(storage, path)
        width = _read_size(storage, "image_width", path)
        height = _read_size(storage, "image_height", path)
        n_cameras = _count_cameras(keys, path)
        cameras, rotations, translations = [], [np.eye(3)], [np.zeros(3)]
        for number in range(1, n_cameras + 1):
            K = _read_matrix(storage, f"K{number}", path, shapes=[(3, 3)])
            D = _read_matrix(
                storage,
                f"D{number}",
                path,
                shapes=[(1, n) for n in DISTORTION_LENGTHS] + [(n, 1) for n in DISTORTION_LENGTHS],
            )
            check_intrinsics(K, f"K{number}", path)
            size = (width, height)
            if number >= 2 and f"image_width{number}" in keys:
                size = (
                    _read_size(storage, f"image_width{number}", path),
                    _read_size(storage, f"image_height{number}", path),
                )
            cameras.append(Camera(K, D.ravel(), *size))
            if number >= 2:
                r_key, t_key = ("R", "T") if number == 2 else (f"R{number}", f"T{number}")
                R = _read_matrix(storage, r_key, path, shapes=[(3, 3)])
                T = _read_matrix(storage, t_key, path, shapes=[(3, 1), (1, 3)])
                check_rotation(R, r_key, path)
                rotations.append(R)
                translations.append(T.ravel())
    finally:
        storage.release()
    rig = Rig(tuple(cameras), np.stack(rotations), np.stack(translations))
    check_rig_sanity(rig, path)
    return rig


def _open_storage(path: Path) -> cv2.FileStorage:
    if not path.exists():
        raise DataError("calibration file not found", path=path)
    if not path.is_file():
        raise DataError("is not a file (expected an OpenCV YAML calibration)", path=path)
    _check_yaml_syntax(path)
    try:
        storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        # The python binding wraps cv2.error in SystemError for FileStorage's constructor.
        raise DataError(
            f"cannot be parsed as OpenCV FileStorage YAML ('%YAML:1.0' header): {_cv_message(exc)}",
            path=path,
        ) from None
    if not storage.isOpened():
        raise DataError("cannot be opened as OpenCV FileStorage YAML", path=path)
    return storage


def _check_yaml_syntax(path: Path) -> None:
    """DataError naming the line unless a YAML calibration is well-formed YAML.

    OpenCV's YAML parser loops forever on some malformed text (``" t: d\\n3.5-"``, found by
    fuzzing OpenCV 4.x), so PyYAML's composer (syntax only: no tags resolved, no values built)
    reads the file first. Files in OpenCV's XML or JSON form are left to OpenCV.
    """
    import yaml  # PyYAML: a dependency of omegaconf

    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DataError(f"cannot be read: {exc.strerror}", path=path) from None
    # Undecodable bytes (a Latin-1 comment) are OpenCV's business, not a syntax error.
    lines = raw.decode("utf-8", errors="replace").lstrip("\ufeff").split("\n")
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        return  # empty: OpenCV's own "holds no keys" message is the clearer one
    head = lines[first].lstrip()
    if head.startswith(("<", "{")):
        return
    if head.startswith("%YAML"):
        lines[first] = ""  # OpenCV's "%YAML:1.0" is no directive PyYAML knows; keep line numbers
    try:
        for _ in yaml.compose_all("\n".join(lines), Loader=yaml.SafeLoader):
            pass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).strip().splitlines()[0]
        where = f"line {mark.line + 1}: " if mark is not None else ""
        raise DataError(
            f"cannot be parsed as OpenCV FileStorage YAML: {where}{problem}", path=path
        ) from None
    except RecursionError:
        raise DataError(
            "cannot be parsed as OpenCV FileStorage YAML: nested too deeply", path=path
        ) from None


def _cv_message(exc: BaseException) -> str:
    """The informative part of an OpenCV error: the text after ``error: (...)``."""
    inner = exc.__cause__ if isinstance(exc, SystemError) and exc.__cause__ else exc
    text = " ".join(str(inner).split())
    marker = "error: "
    return text.split(marker, 1)[1] if marker in text else text


def _top_level_keys(storage: cv2.FileStorage, path: Path) -> list[str]:
    root = storage.root()
    if not root.isMap():
        raise DataError("holds no keys (expected image_width, image_height, K1, ...)", path=path)
    try:
        return list(root.keys())
    except UnicodeDecodeError:
        raise DataError("has a key name that is not UTF-8 text", path=path) from None


def _node(storage: cv2.FileStorage, key: str, path: Path) -> cv2.FileNode:
    node = storage.getNode(key)
    if node.empty() or node.isNone():
        raise DataError(f"missing key '{key}'", path=path)
    return node


def _read_size(storage: cv2.FileStorage, key: str, path: Path) -> int:
    node = _node(storage, key, path)
    if not (node.isInt() or node.isReal()):
        raise DataError(f"key '{key}' must be an integer number of pixels", path=path)
    value = node.real()
    if not np.isfinite(value) or value != int(value):
        raise DataError(f"key '{key}' must be an integer number of pixels, got {value}", path=path)
    if value <= 0:
        raise DataError(f"key '{key}' must be positive, got {int(value)}", path=path)
    return int(value)


def _read_matrix(
    storage: cv2.FileStorage, key: str, path: Path, shapes: Sequence[tuple[int, int]]
) -> np.ndarray:
    node = _node(storage, key, path)
    try:
        matrix = node.mat() if node.isMap() else None
    except cv2.error:
        raise DataError(f"key '{key}' is a malformed !!opencv-matrix", path=path) from None
    if matrix is None:
        raise DataError(f"key '{key}' must be an !!opencv-matrix", path=path)
    matrix = np.asarray(matrix, dtype=np.float64)
    if matrix.ndim == 1:
        matrix = matrix.reshape(-1, 1)  # a column written with one channel per element
    if matrix.ndim != 2 or matrix.shape not in shapes:
        got = "x".join(str(n) for n in matrix.shape)
        raise DataError(f"key '{key}' must be a {_describe(shapes)} matrix, got {got}", path=path)
    if not np.all(np.isfinite(matrix)):
        raise DataError(f"key '{key}' contains NaN or infinite values", path=path)
    return matrix


def _describe(shapes: Sequence[tuple[int, int]]) -> str:
    # Only the first five: the transposed variants of D are accepted but not advertised.
    return " or ".join(f"{r}x{c}" for r, c in shapes[:5])


def _count_cameras(keys: list[str], path: Path) -> int:
    numbers = sorted(int(k[1:]) for k in keys if k.startswith("K") and k[1:].isdigit())
    n_cameras = 2
    for expected, number in enumerate([n for n in numbers if n >= 3], start=3):
        if number != expected:
            raise DataError(
                f"key 'K{number}' found but 'K{expected}' is missing (camera numbers must be "
                f"consecutive)",
                path=path,
            )
        n_cameras = number
    return n_cameras


def check_intrinsics(K: np.ndarray, key: str, path: object) -> None:
    """DataError naming ``path`` and ``key`` unless ``K`` (3, 3) is a valid intrinsic matrix."""
    if not np.allclose(K[2], [0.0, 0.0, 1.0], atol=1e-9):
        raise DataError(
            f"key '{key}' must have last row [0, 0, 1], got {np.array2string(K[2], separator=', ')}",
            path=path,
        )
    if abs(np.linalg.det(K)) < 1e-12:
        raise DataError(f"key '{key}' is singular (fx * fy = 0)", path=path)
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise DataError(
            f"key '{key}' must have positive focal lengths, got fx={K[0, 0]:g}, fy={K[1, 1]:g}",
            path=path,
        )


def check_rotation(R: np.ndarray, key: str, path: object) -> None:
    """DataError naming ``path`` and ``key`` unless ``R`` (3, 3) is a rotation (within 1e-3)."""
    deviation = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if deviation > ORTHONORMAL_TOL:
        raise DataError(
            f"key '{key}' is not a rotation: |R^T R - I| = {deviation:.3g} > {ORTHONORMAL_TOL:g}",
            path=path,
        )
    det = float(np.linalg.det(R))
    if det < 0:
        raise DataError(f"key '{key}' is a reflection, not a rotation (det = {det:.3g})", path=path)


# ----------------------------------------------------------------------------------------------
# sanity: numbers that are valid matrices but cannot be this rig (a unit or a size mistake)

#: Plausible distance between two cameras of a rig (metres): 2 cm to 5 m.
BASELINE_RANGE = (0.02, 5.0)
#: The principal point must lie within this fraction of the image size from its centre.
PRINCIPAL_POINT_OFF_CENTRE = 0.3
#: Plausible horizontal field of view (degrees) and pixel aspect fx / fy.
FOV_RANGE = (3.0, 175.0)
ASPECT_RANGE = (0.5, 2.0)
#: Depths (metres) in front of camera 1 searched for a point that another camera sees too.
OVERLAP_DEPTHS = (0.2, 20.0)


def check_rig_sanity(rig: Rig, path: object) -> None:
    """DataError naming ``path``, the key and the likely mistake when ``rig`` cannot be a real
    rig: a baseline outside 2 cm - 5 m (T in millimetres?), a principal point outside the image
    or far from its centre (intrinsics of another image size?), an implausible focal length,
    distortion that does not map the image one-to-one, cameras whose views cannot overlap."""
    for index, camera in enumerate(rig.cameras):
        _check_camera_fits_image(camera, f"K{index + 1}", f"D{index + 1}", path)
    low, high = BASELINE_RANGE
    for index in range(1, rig.n_cameras):
        t_key = _extrinsic_keys(index + 1)[1]
        baseline = float(np.linalg.norm(rig.T[index]))
        if baseline > high:
            raise DataError(
                f"key '{t_key}': baseline |T| = {baseline:.4g} m, more than {high:g} m: is T in "
                f"millimetres? it must be in metres",
                path=path,
            )
        if baseline < low:
            raise DataError(
                f"key '{t_key}': baseline |T| = {baseline:.4g} m, less than {low * 100:g} cm: "
                f"is T in metres (not kilometres or scaled)? a stereo rig needs its cameras apart",
                path=path,
            )
        if not _views_overlap(rig, index):
            raise DataError(
                f"key '{_extrinsic_keys(index + 1)[0]}': cameras 1 and {index + 1} see nothing in "
                f"common between {OVERLAP_DEPTHS[0]:g} and {OVERLAP_DEPTHS[1]:g} m in front of "
                f"both: is a camera turned away (R wrong, or R given the other way round)?",
                path=path,
            )


def _check_camera_fits_image(camera: Camera, k_key: str, d_key: str, path: object) -> None:
    K, width, height = camera.K, camera.width, camera.height
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    size = f"{width}x{height}"
    if not (0 <= cx <= width and 0 <= cy <= height):
        raise DataError(
            f"key '{k_key}': principal point ({cx:.1f}, {cy:.1f}) lies outside the {size} "
            f"image: intrinsics for another image size?",
            path=path,
        )
    off = PRINCIPAL_POINT_OFF_CENTRE
    if abs(cx - width / 2) > off * width or abs(cy - height / 2) > off * height:
        raise DataError(
            f"key '{k_key}': principal point ({cx:.1f}, {cy:.1f}) is far from the centre of the "
            f"{size} image ({width / 2:g}, {height / 2:g}): intrinsics for another image size "
            f"(e.g. {2 * width}x{2 * height})?",
            path=path,
        )
    fov = float(np.degrees(2 * np.arctan(width / (2 * fx))))
    if not FOV_RANGE[0] <= fov <= FOV_RANGE[1]:
        raise DataError(
            f"key '{k_key}': fx = {fx:.4g} px gives a {fov:.3g} degree field of view on the "
            f"{size} image: intrinsics for another image size, or not in pixels?",
            path=path,
        )
    if not ASPECT_RANGE[0] <= fx / fy <= ASPECT_RANGE[1]:
        raise DataError(
            f"key '{k_key}': fx / fy = {fx / fy:.3g}: pixels are not that far from square",
            path=path,
        )
    # The lens model must map the whole image one-to-one: the distorted radius reached where
    # the model bends back must cover the image's farthest corner.
    limit = camera.max_radius
    if np.isfinite(limit):
        corners = np.array([[0, 0], [width, 0], [0, height], [width, height]], dtype=np.float64)
        normalised = (corners - [cx, cy]) / [fx, fy]
        corner_radius = float(np.max(np.hypot(normalised[:, 0], normalised[:, 1])))
        reached = _distorted_radius(camera.D, limit)
        if reached < corner_radius:
            raise DataError(
                f"key '{d_key}': the distortion does not invert within the image (the lens "
                f"model folds back {100 * reached / corner_radius:.0f} % of the way to the "
                f"corners): absurd coefficients, or coefficients of another camera model?",
                path=path,
            )


def _distorted_radius(D: np.ndarray, r: float) -> float:
    """Normalised radius after radial distortion of the undistorted radius ``r``."""
    k = np.zeros(8)
    k[: min(8, D.size)] = D[:8]
    r2 = r * r
    num = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]))
    den = 1 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]))
    return float(r * num / den)


def _views_overlap(rig: Rig, index: int) -> bool:
    """Some point in front of camera 1 and inside its image is inside camera ``index``'s image
    and in front of it (pinhole: distortion does not decide whether views overlap)."""
    camera = rig.cameras[0]
    u, v = np.meshgrid(np.linspace(0, camera.width, 17), np.linspace(0, camera.height, 13))
    rays = np.linalg.inv(camera.K) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
    depths = np.geomspace(*OVERLAP_DEPTHS, 25)
    points = (rays[:, :, None] * depths[None, None, :]).reshape(3, -1)  # z = depth
    other = rig.cameras[index]
    in_other = rig.R[index] @ points + rig.T[index].reshape(3, 1)
    z = in_other[2]
    front = z > 0.05
    if not np.any(front):
        return False
    pixels = other.K @ (in_other[:, front] / z[front])
    inside = (
        (pixels[0] >= 0)
        & (pixels[0] <= other.width)
        & (pixels[1] >= 0)
        & (pixels[1] <= other.height)
    )
    return bool(np.any(inside))


# ----------------------------------------------------------------------------------------------
# writing


def validate_rig(rig: Rig, path: str | os.PathLike[str] | None = None) -> None:
    """Check that ``rig`` can be written as ``calibration.yml``.

    Raises
    ------
    DataError
        The same checks :func:`read_calibration` applies.
    """
    where = Path(path) if path is not None else "rig"
    if rig.n_cameras < 2:
        raise DataError(f"a calibration needs at least 2 cameras, got {rig.n_cameras}", path=where)
    width, height = rig.cameras[0].width, rig.cameras[0].height
    for index, camera in enumerate(rig.cameras):
        number = index + 1
        if camera.width <= 0 or camera.height <= 0:
            raise DataError(
                f"camera {number}: image size must be positive, got {camera.width}x{camera.height}",
                path=where,
            )
        if camera.D.size not in DISTORTION_LENGTHS:
            raise DataError(
                f"key 'D{number}' must have {', '.join(map(str, DISTORTION_LENGTHS))} "
                f"coefficients, got {camera.D.size}",
                path=where,
            )
        for key, values in ((f"K{number}", camera.K), (f"D{number}", camera.D)):
            if not np.all(np.isfinite(values)):
                raise DataError(f"key '{key}' contains NaN or infinite values", path=where)
        check_intrinsics(camera.K, f"K{number}", where)
    if width <= 0 or height <= 0:
        raise DataError(f"image size must be positive, got {width}x{height}", path=where)
    for index in range(1, rig.n_cameras):
        r_key, t_key = _extrinsic_keys(index + 1)
        if not (np.all(np.isfinite(rig.R[index])) and np.all(np.isfinite(rig.T[index]))):
            raise DataError(
                f"key '{r_key}' or '{t_key}' contains NaN or infinite values", path=where
            )
        check_rotation(rig.R[index], r_key, where)
    check_rig_sanity(rig, where)


def _extrinsic_keys(number: int) -> tuple[str, str]:
    return ("R", "T") if number == 2 else (f"R{number}", f"T{number}")


def write_calibration(path: str | os.PathLike[str], rig: Rig) -> None:
    """Write ``rig`` as an OpenCV-YAML ``calibration.yml`` that :func:`read_calibration` reads back.

    The rig is validated first (:func:`validate_rig`) and re-referenced to its camera 0 if its
    ``R[0], T[0]`` are not the identity. The file is written to a temporary name in the same
    folder and renamed, so ``path`` is never left half-written.
    """
    path = Path(path)
    validate_rig(rig, path)
    if not (np.allclose(rig.R[0], np.eye(3)) and np.allclose(rig.T[0], 0.0)):
        rig = rig.subset(range(rig.n_cameras))
    from cuetrack.io.atomic import atomic_path

    # FileStorage picks the format from the extension: keep ".yml" on the temporary name.
    try:
        with atomic_path(path, suffix=".yml") as tmp:
            storage = cv2.FileStorage(
                str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML
            )
            try:
                storage.write("image_width", int(rig.cameras[0].width))
                storage.write("image_height", int(rig.cameras[0].height))
                for index, camera in enumerate(rig.cameras):
                    number = index + 1
                    storage.write(f"K{number}", np.asarray(camera.K, dtype=np.float64))
                    storage.write(
                        f"D{number}", np.asarray(camera.D, dtype=np.float64).reshape(1, -1)
                    )
                    first = rig.cameras[0]
                    if (camera.width, camera.height) != (first.width, first.height):
                        storage.write(f"image_width{number}", int(camera.width))
                        storage.write(f"image_height{number}", int(camera.height))
                for index in range(1, rig.n_cameras):
                    r_key, t_key = _extrinsic_keys(index + 1)
                    storage.write(r_key, np.asarray(rig.R[index], dtype=np.float64))
                    storage.write(t_key, np.asarray(rig.T[index], dtype=np.float64).reshape(3, 1))
            finally:
                storage.release()
    except (cv2.error, SystemError) as exc:
        raise DataError(f"cannot be written: {exc}", path=path) from None


# ----------------------------------------------------------------------------------------------
# loaders


def check_camera_ids(cameras: Sequence[int], ids: Sequence[int], path: Any) -> list[int]:
    """Validate a camera selection against the available ``ids``; returns it as a list.

    An empty selection, an unknown id (the message lists the available ones) or a repeated id is
    a one-line DataError naming ``path``.
    """
    ids = list(ids)
    wanted = [int(c) for c in cameras]
    if not wanted:
        raise DataError("no cameras selected", path=path)
    unknown = [c for c in wanted if c not in ids]
    if unknown:
        raise DataError(
            f"unknown camera id {unknown[0]}; available ids: {', '.join(map(str, ids))}",
            path=path,
        )
    if len(set(wanted)) != len(wanted):
        raise DataError(f"camera ids repeat in {wanted}", path=path)
    return wanted


def select_cameras(rig: Rig, cameras: Sequence[int] | None, ids: Sequence[int], path: Any) -> Rig:
    """The sub-rig of the cameras ``cameras`` (ids), referenced to the first of them.

    ``ids`` are the ids of ``rig``'s cameras in order; ``cameras=None`` keeps the whole rig.
    """
    if cameras is None:
        return rig
    wanted = check_camera_ids(cameras, ids, path)
    ids = list(ids)
    return rig.subset([ids.index(c) for c in wanted])


class OpenCVYamlLoader:
    """Calibration loader for OpenCV FileStorage YAML (``calibration.yml``).

    Registered by the core as calibration loader ``opencv_yaml``. Camera ids are 0-based
    positions: 0 = ``K1`` (left), 1 = ``K2`` (right), 2 = ``K3``, ...
    """

    SUFFIXES = (".yml", ".yaml")

    @classmethod
    def from_params(cls, params: Any = None, context: Any = None) -> OpenCVYamlLoader:
        """Registry factory ``factory(params, context)`` (no parameters)."""
        return cls()

    def can_load(self, path: str | os.PathLike[str]) -> bool:
        path = Path(path)
        if path.is_dir():
            return (path / CALIBRATION_FILE).is_file()
        if path.suffix.lower() in self.SUFFIXES:
            return True
        try:
            with path.open("rb") as handle:
                return handle.read(6) == b"%YAML:"
        except OSError:
            return False

    def load(self, path: str | os.PathLike[str], cameras: Sequence[int] | None = None) -> Rig:
        path = Path(path)
        if path.is_dir():
            path = path / CALIBRATION_FILE
        rig = read_calibration(path)
        return select_cameras(rig, cameras, range(rig.n_cameras), path)
