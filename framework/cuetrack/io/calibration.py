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

:func:`load_rig` reads any calibration a registered loader understands (kind
``calibration_loader``): this OpenCV YAML (:class:`OpenCVYamlLoader`), caliscope's
``camera_array.toml`` (plugin ``caliscope``), third-party formats.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from cuetrack.errors import DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig

if TYPE_CHECKING:  # pragma: no cover
    from cuetrack.plugin_host.registry import Registry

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
        singular K or ``K[2] != [0, 0, 1]``, R not a rotation; one line naming the file and key.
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
    return Rig(tuple(cameras), np.stack(rotations), np.stack(translations))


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
    # FileStorage picks the format from the extension: keep ".yml" on the temporary name.
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.yml")
    try:
        storage = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
        try:
            storage.write("image_width", int(rig.cameras[0].width))
            storage.write("image_height", int(rig.cameras[0].height))
            for index, camera in enumerate(rig.cameras):
                number = index + 1
                storage.write(f"K{number}", np.asarray(camera.K, dtype=np.float64))
                storage.write(f"D{number}", np.asarray(camera.D, dtype=np.float64).reshape(1, -1))
                if (camera.width, camera.height) != (rig.cameras[0].width, rig.cameras[0].height):
                    storage.write(f"image_width{number}", int(camera.width))
                    storage.write(f"image_height{number}", int(camera.height))
            for index in range(1, rig.n_cameras):
                r_key, t_key = _extrinsic_keys(index + 1)
                storage.write(r_key, np.asarray(rig.R[index], dtype=np.float64))
                storage.write(t_key, np.asarray(rig.T[index], dtype=np.float64).reshape(3, 1))
        finally:
            storage.release()
        os.replace(tmp, path)
    except (cv2.error, SystemError, OSError) as exc:
        raise DataError(f"cannot be written: {exc}", path=path) from None
    finally:
        if tmp.exists():
            tmp.unlink()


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


def load_rig(
    path: str | os.PathLike[str],
    cameras: Sequence[int] | None = None,
    registry: Registry | None = None,
) -> Rig:
    """Read a calibration in any format a registered ``calibration_loader`` understands.

    Loaders are tried in the registry's order (by name); the first whose ``can_load(path)`` is
    true loads it.

    Parameters
    ----------
    path : path-like
        A calibration file or a folder holding one (a sequence folder, a caliscope session).
    cameras : sequence of int, optional
        Camera ids to keep, the first becomes the reference camera; default all.
    registry : Registry, optional
        Default: the registry of the installed plugins (:func:`cuetrack.plugin_host.host.default_host`).
    """
    from cuetrack.config.build import BuildContext

    path = Path(path)
    if not path.exists():
        raise DataError("calibration not found", path=path)
    if registry is None:
        from cuetrack.plugin_host.host import default_host

        registry = default_host().registry
    context = BuildContext(registry=registry)
    specs = registry.specs("calibration_loader")
    for spec in specs:
        loader = spec.factory(spec.schema(), context)
        if loader.can_load(path):
            return loader.load(path, list(cameras) if cameras is not None else None)
    tried = ", ".join(spec.name for spec in specs) or "none registered"
    raise DataError(f"no calibration loader can read this (loaders tried: {tried})", path=path)
