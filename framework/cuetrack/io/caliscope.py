"""caliscope recordings: ``camera_array.toml`` calibrations and synchronised videos.

A caliscope session (https://github.com/mprib/caliscope) holds::

    <session>/camera_array.toml             [cameras.N]: matrix, distortions, size, rotation,
                                            translation (world -> camera: x_cam = R X + t, metres)
    <session>/calibration/extrinsic/cam_N.mp4
    <session>/calibration/extrinsic/timestamps.csv   sync_index,cam_id[,frame_index],frame_time

Frame ``i`` of ``cam_N.mp4`` is the ``i``-th ``sync_index`` of camera ``N`` in ``timestamps.csv``
(in increasing order). For a pair (a, b) in this project's convention (a = left = reference):
``R_ab = R_b R_a^T``, ``T_ab = t_b - R_ab t_a``.

A camera mounted sideways has ``rotation_count`` quarter turns (caliscope's display orientation:
1 = its frames are shown turned clockwise, -1 counter-clockwise); its ``matrix``, ``distortions``,
``rotation`` and ``translation`` describe the raw video frames. :func:`upright_camera` turns such
a calibration into the one of the upright frames (:func:`upright_image`), so that a frontal-face
detector sees upright faces; the importer writes upright frames with that calibration.

:func:`caliscope_rig` reads the calibration (the ``caliscope`` calibration loader plugin wraps it);
:func:`import_caliscope` converts two cameras of a recording into a sequence folder.
"""

from __future__ import annotations

import math
import os
import tomllib
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from cuetrack.errors import DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io._csv import parse_float, parse_int, read_table
from cuetrack.io.calibration import (
    DISTORTION_LENGTHS,
    check_camera_ids,
    check_intrinsics,
    check_rotation,
)
from cuetrack.io.sequence import SequenceWarning
from cuetrack.io.sequence_writer import SequenceWriter
from cuetrack.io.timestamps import check_timestamps

CAMERA_ARRAY_FILE = "camera_array.toml"
TIMESTAMPS_FILE = "timestamps.csv"
#: Where the videos and their timestamps are looked for, relative to the session folder.
VIDEO_FOLDERS = ("calibration/extrinsic", "calibration/intrinsic", ".")


@dataclass(frozen=True, eq=False)
class CaliscopeCamera:
    """One ``[cameras.N]`` table of ``camera_array.toml``.

    Attributes
    ----------
    cam_id : int
    camera : Camera
        Intrinsics and image size.
    rotation : (3, 3) float64 or None
        World -> camera rotation (None if the camera has no extrinsics yet).
    translation : (3,) float64 or None
        World -> camera translation, metres.
    ignore : bool
        caliscope's ``ignore`` flag.
    rotation_count : int
        Quarter turns (clockwise positive) that make the raw frames upright; 0 for a camera
        mounted upright. The other attributes describe the raw frames.
    """

    cam_id: int
    camera: Camera
    rotation: np.ndarray | None
    translation: np.ndarray | None
    ignore: bool = False
    rotation_count: int = 0


def camera_array_path(path: str | os.PathLike[str]) -> Path:
    """``camera_array.toml`` itself, or the one inside the folder ``path``."""
    path = Path(path)
    return path / CAMERA_ARRAY_FILE if path.is_dir() else path


def read_camera_array(path: str | os.PathLike[str]) -> dict[int, CaliscopeCamera]:
    """Read every camera of a ``camera_array.toml`` (or of the session folder holding one).

    Raises
    ------
    DataError
        Missing or unparsable file, no ``[cameras.N]`` tables, a missing key, a wrong shape,
        NaN/inf, bad intrinsics or a rotation that is not one; naming the file and key.
    """
    path = camera_array_path(path)
    if not path.is_file():
        raise DataError("file not found", path=path)
    try:
        with path.open("rb") as handle:
            document = tomllib.load(handle)
    except tomllib.TOMLDecodeError as exc:
        raise DataError(f"cannot be parsed as TOML: {exc}", path=path) from None
    except OSError as exc:
        raise DataError(f"cannot be read: {exc.strerror}", path=path) from None
    tables = document.get("cameras")
    if not isinstance(tables, dict) or not tables:
        raise DataError("has no [cameras.N] tables", path=path)
    cameras = {}
    for key, table in tables.items():
        try:
            cam_id = int(key)
        except ValueError:
            raise DataError(
                f"table 'cameras.{key}': camera ids must be integers", path=path
            ) from None
        if not isinstance(table, dict):
            raise DataError(f"'cameras.{key}' must be a table", path=path)
        cameras[cam_id] = _read_camera(table, f"cameras.{key}", cam_id, path)
    return dict(sorted(cameras.items()))


def _array(
    table: dict, where: str, key: str, path: Path, shapes: Sequence[tuple[int, ...]]
) -> np.ndarray:
    if key not in table:
        raise DataError(f"missing key '{where}.{key}'", path=path)
    try:
        value = np.asarray(table[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise DataError(f"key '{where}.{key}' must be an array of numbers", path=path) from None
    if value.shape not in shapes:
        want = " or ".join("x".join(map(str, s)) for s in shapes)
        got = "x".join(map(str, value.shape)) or "a scalar"
        raise DataError(f"key '{where}.{key}' must be {want}, got {got}", path=path)
    if not np.all(np.isfinite(value)):
        raise DataError(f"key '{where}.{key}' contains NaN or infinite values", path=path)
    return value


def _read_camera(table: dict, where: str, cam_id: int, path: Path) -> CaliscopeCamera:
    K = _array(table, where, "matrix", path, [(3, 3)])
    check_intrinsics(K, f"{where}.matrix", path)
    D = _array(table, where, "distortions", path, [(n,) for n in DISTORTION_LENGTHS])
    size = _array(table, where, "size", path, [(2,)])
    if np.any(size <= 0) or np.any(size != np.round(size)):
        raise DataError(
            f"key '{where}.size' must be two positive integers, got {table['size']}", path=path
        )
    width, height = (int(v) for v in size)
    rotation = translation = None
    if table.get("rotation") is not None or table.get("translation") is not None:
        rotation = _array(table, where, "rotation", path, [(3, 3), (3,)])
        if rotation.shape == (3,):  # older caliscope versions store a Rodrigues vector
            rotation = cv2.Rodrigues(rotation)[0]
        check_rotation(rotation, f"{where}.rotation", path)
        translation = _array(table, where, "translation", path, [(3,), (3, 1)]).reshape(3)
    turns = table.get("rotation_count", 0)
    if isinstance(turns, bool) or not isinstance(turns, int | float) or turns != int(turns):
        raise DataError(
            f"key '{where}.rotation_count' must be an integer, got {turns!r}", path=path
        )
    return CaliscopeCamera(
        cam_id=cam_id,
        camera=Camera(K, D, width, height),
        rotation=rotation,
        translation=translation,
        ignore=bool(table.get("ignore", False)),
        rotation_count=int(turns),
    )


# One clockwise quarter turn of the image: camera coordinates (x, y, z) -> (-y, x, z).
_QUARTER_TURN = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _quarter_turn(camera: Camera) -> Camera:
    """The camera of its frames turned a quarter clockwise (``cv2.ROTATE_90_CLOCKWISE``).

    Pixel ``(u, v)`` of a ``W x H`` frame lands at ``(H - 1 - v, u)`` (pixel centres are
    integers) and camera coordinates become ``(x', y', z') = (-y, x, z)``: so ``fx' = fy``,
    ``fy' = fx``, ``cx' = H - 1 - cy``, ``cy' = cx``. Radial terms depend on ``x^2 + y^2`` only and
    stay; the tangential pair becomes ``p1' = p2``, ``p2' = -p1`` and the thin-prism terms
    ``s1' = -s3``, ``s2' = -s4``, ``s3' = s1``, ``s4' = s2`` (OpenCV's model written in the new
    coordinates).
    """
    K, D = camera.K, camera.D.copy()
    K_new = np.array(
        [[K[1, 1], 0.0, camera.height - 1 - K[1, 2]], [0.0, K[0, 0], K[0, 2]], [0.0, 0.0, 1.0]]
    )
    if D.size >= 4:
        D[2], D[3] = camera.D[3], -camera.D[2]
    if D.size >= 12:
        D[8], D[9], D[10], D[11] = -camera.D[10], -camera.D[11], camera.D[8], camera.D[9]
    return Camera(K_new, D, camera.height, camera.width)


def upright_camera(cam: CaliscopeCamera, path: Path | None = None) -> CaliscopeCamera:
    """The calibration of ``cam``'s frames turned upright (``rotation_count`` quarter turns).

    Intrinsics as :func:`_quarter_turn`, applied ``rotation_count mod 4`` times; the extrinsics
    follow the camera coordinates: ``R' = Q R``, ``t' = Q t`` with ``Q`` the quarter turn's
    rotation. A camera with ``rotation_count == 0`` is returned as it is.

    Raises
    ------
    DataError
        A skewed ``matrix`` or a tilted-sensor model (``tau_x``, ``tau_y``), which a quarter turn
        does not map onto OpenCV's model.
    """
    turns = cam.rotation_count % 4
    if turns == 0:
        return cam if cam.rotation_count == 0 else replace(cam, rotation_count=0)
    where = f"cameras.{cam.cam_id}"
    if cam.camera.K[0, 1] != 0:
        raise DataError(
            f"'{where}': rotation_count {cam.rotation_count} with a skewed matrix is not supported",
            path=path,
        )
    if cam.camera.D.size > 12 and np.any(cam.camera.D[12:]):
        raise DataError(
            f"'{where}': rotation_count {cam.rotation_count} with a tilted-sensor distortion "
            "model is not supported",
            path=path,
        )
    camera, rotation, translation = cam.camera, cam.rotation, cam.translation
    for _ in range(turns):
        camera = _quarter_turn(camera)
        if rotation is not None and translation is not None:
            rotation, translation = _QUARTER_TURN @ rotation, _QUARTER_TURN @ translation
    return CaliscopeCamera(cam.cam_id, camera, rotation, translation, cam.ignore, 0)


#: cv2.rotate codes of 1, 2 and 3 clockwise quarter turns.
_ROTATE_CODES = {1: cv2.ROTATE_90_CLOCKWISE, 2: cv2.ROTATE_180, 3: cv2.ROTATE_90_COUNTERCLOCKWISE}


def upright_image(image: np.ndarray, rotation_count: int) -> np.ndarray:
    """A raw frame ``(H, W, ...)`` turned upright by ``rotation_count`` clockwise quarter turns."""
    turns = rotation_count % 4
    return image if turns == 0 else cv2.rotate(image, _ROTATE_CODES[turns])


def caliscope_rig(
    path: str | os.PathLike[str], cameras: Sequence[int] | None = None, *, upright: bool = False
) -> Rig:
    """The rig of ``cameras`` (caliscope ``cam_id`` values) referenced to the first of them.

    Parameters
    ----------
    path : path-like
        ``camera_array.toml`` or the session folder that holds it.
    cameras : sequence of int, optional
        Default: every camera not marked ``ignore = true``, by increasing id.
    upright : bool
        The calibration of the frames turned upright (:func:`upright_camera`; what
        :func:`import_caliscope` writes). False: of the raw frames, as the file has it.

    Raises
    ------
    DataError
        An unknown id (the message lists the available ones), a camera without extrinsics, or
        any error of :func:`read_camera_array`.
    """
    path = camera_array_path(path)
    table = read_camera_array(path)
    ids = list(table)
    if cameras is None:
        cameras = [i for i in ids if not table[i].ignore]
        if not cameras:
            raise DataError("every camera is marked ignore = true", path=path)
    chosen = [table[i] for i in check_camera_ids(cameras, ids, path)]
    if upright:
        chosen = [upright_camera(cam, path) for cam in chosen]
    for cam in chosen:
        if cam.rotation is None or cam.translation is None:
            raise DataError(
                f"camera {cam.cam_id} has no extrinsics (rotation, translation)", path=path
            )
    R_a, t_a = chosen[0].rotation, chosen[0].translation
    rotations = np.stack([cam.rotation @ R_a.T for cam in chosen])  # R_ab = R_b R_a^T  # type: ignore[union-attr]
    translations = np.stack(
        [cam.translation - R_ab @ t_a for cam, R_ab in zip(chosen, rotations)]
    )  # T_ab = t_b - R_ab t_a
    rotations[0], translations[0] = np.eye(3), np.zeros(3)  # exactly, not to rounding
    return Rig(tuple(cam.camera for cam in chosen), rotations, translations)


# ----------------------------------------------------------------------------------------------
# recordings


@dataclass(frozen=True)
class CameraFrames:
    """One camera's rows of caliscope's ``timestamps.csv``, in video-frame order.

    Attributes
    ----------
    sync_index : (n,) int64
        Increasing; position ``i`` is frame ``i`` of the camera's video.
    frame_time : (n,) float64
        Seconds (caliscope's clock).
    """

    sync_index: np.ndarray
    frame_time: np.ndarray


def read_caliscope_timestamps(path: str | os.PathLike[str]) -> dict[int, CameraFrames]:
    """Read caliscope's ``timestamps.csv`` (``sync_index,cam_id[,frame_index],frame_time``)."""
    path = Path(path)
    _, rows = read_table(path, required=("sync_index", "cam_id", "frame_time"))
    if not rows:
        raise DataError("has a header but no rows", path=path)
    per_camera: dict[int, list[tuple[int, float, int]]] = {}
    for line, row in rows:
        sync = parse_int(row["sync_index"], path, line, "sync_index")
        cam = parse_int(row["cam_id"], path, line, "cam_id")
        time = parse_float(row["frame_time"], path, line, "frame_time")
        per_camera.setdefault(cam, []).append((sync, time, line))
    result = {}
    for cam, entries in sorted(per_camera.items()):
        entries.sort()
        syncs = np.array([e[0] for e in entries], dtype=np.int64)
        repeated = np.flatnonzero(np.diff(syncs) == 0)
        if repeated.size:
            e = entries[repeated[0] + 1]
            raise DataError(f"line {e[2]}: camera {cam} has sync_index {e[0]} twice", path=path)
        result[cam] = CameraFrames(syncs, np.array([e[1] for e in entries]))
    return result


def find_video_folder(session_dir: str | os.PathLike[str]) -> Path:
    """The folder of the session's videos and ``timestamps.csv`` (see :data:`VIDEO_FOLDERS`)."""
    session_dir = Path(session_dir)
    for relative in VIDEO_FOLDERS:
        folder = (session_dir / relative).resolve()
        if (folder / TIMESTAMPS_FILE).is_file() and any(folder.glob("cam_*.*")):
            return folder
    raise DataError(
        f"no videos: expected cam_N.mp4 and {TIMESTAMPS_FILE} in "
        f"{' or '.join(VIDEO_FOLDERS[:-1])} or the session folder",
        path=session_dir,
    )


def video_file(folder: Path, cam: int) -> Path:
    """The video ``cam_N.*`` of camera ``cam`` in the session's video folder."""
    videos = sorted(p for p in folder.glob(f"cam_{cam}.*") if p.is_file())
    if not videos:
        raise DataError(f"missing video cam_{cam}.mp4", path=folder)
    return videos[0]


@dataclass(frozen=True)
class ImportResult:
    """What :func:`import_caliscope` wrote."""

    out_dir: Path
    cams: tuple[int, int]
    n_frames: int
    sync_indices: np.ndarray  # (F,) int64, the caliscope sync index of every frame written
    fps: float
    #: One line per camera whose ChArUco board is found only in flipped frames (else empty).
    notes: tuple[str, ...] = ()


def import_caliscope(
    session_dir: str | os.PathLike[str],
    cams: Sequence[int],
    out_dir: str | os.PathLike[str],
    *,
    max_frames: int | None = None,
    every: int = 1,
    overwrite: bool = False,
    png_compression: int = 1,
    upright: bool = True,
) -> ImportResult:
    """Convert two cameras of a caliscope recording into a sequence folder.

    Camera 0 (left) of the sequence is ``cams[0]``. Frames are the sync indices where both
    cameras have a frame (every ``every``-th of them, at most ``max_frames``); ``t`` is the
    ``frame_time`` of ``cams[0]`` relative to the first frame written. Frames of a camera mounted
    sideways (``rotation_count``) are written upright, with the calibration transformed to match
    (:func:`upright_camera`). Everything is validated before ``out_dir`` is touched.

    Parameters
    ----------
    session_dir : path-like
        The caliscope session (holds ``camera_array.toml``).
    cams : (2,) int
        caliscope camera ids, left then right.
    out_dir : path-like
        The sequence folder to create (refused if non-empty unless ``overwrite``).
    max_frames : int, optional
    every : int
        Keep one synchronised frame in ``every``.
    png_compression : int
        0..9; 1 keeps the import fast at little cost in size.
    upright : bool
        Turn sideways cameras' frames upright (False: raw frames and calibration as recorded).

    Returns
    -------
    ImportResult
    """
    session_dir = Path(session_dir)
    if not session_dir.is_dir():
        raise DataError("caliscope session folder not found", path=session_dir)
    cams = tuple(int(c) for c in cams)
    if len(cams) != 2:
        raise DataError(f"need two camera ids (left, right), got {list(cams)}", path=session_dir)
    if every < 1 or (max_frames is not None and max_frames < 1):
        raise DataError(
            f"every and max_frames must be >= 1, got {every}, {max_frames}", path=session_dir
        )
    rig = caliscope_rig(session_dir, cams, upright=upright)
    table = read_camera_array(session_dir)
    turns = [table[c].rotation_count if upright else 0 for c in cams]
    video_folder = find_video_folder(session_dir)
    stamps_path = video_folder / TIMESTAMPS_FILE
    stamps = read_caliscope_timestamps(stamps_path)
    for cam in cams:
        if cam not in stamps:
            raise DataError(
                f"no rows for camera {cam}; cameras: {', '.join(map(str, stamps))}",
                path=stamps_path,
            )
    every_frame = np.intersect1d(stamps[cams[0]].sync_index, stamps[cams[1]].sync_index)
    common = every_frame[::every][:max_frames]
    if common.size == 0:
        raise DataError(f"cameras {cams[0]} and {cams[1]} share no sync_index", path=stamps_path)
    # Video frame of each kept sync index, per camera (frame i = i-th sync index of the camera).
    positions = [np.searchsorted(stamps[c].sync_index, common) for c in cams]
    first_times = stamps[cams[0]].frame_time[positions[0]]
    times = first_times - first_times[0]
    # The recording's own frame rate is checked, not the rate after `every` thins it out.
    recorded = stamps[cams[0]].frame_time[np.searchsorted(stamps[cams[0]].sync_index, every_frame)]
    check_timestamps(recorded - recorded[0], f"{stamps_path} (frame_time of camera {cams[0]})")
    videos = [video_file(video_folder, c) for c in cams]
    for video, pos, cam in zip(videos, positions, cams):
        _check_video(video, table[cam].camera, int(pos[-1]) + 1, len(stamps[cam].sync_index))
    fps = float(1.0 / np.median(np.diff(times))) if len(times) > 1 else _video_fps(videos[0])

    description = (
        f"caliscope recording {session_dir.resolve()}: camera {cams[0]} (left), camera {cams[1]} "
        f"(right), sync_index {int(common[0])}..{int(common[-1])}"
        + (f" every {every}" if every > 1 else "")
        + "".join(
            f"; camera {c} turned upright ({n} quarter turns)" for c, n in zip(cams, turns) if n
        )
    )
    name = f"{session_dir.resolve().name}_cam{cams[0]}_cam{cams[1]}"
    written = 0
    with SequenceWriter(
        out_dir,
        rig,
        fps,
        name=name,
        description=description,
        overwrite=overwrite,
        png_compression=png_compression,
    ) as writer:
        streams = [_frames_at(v, p) for v, p in zip(videos, positions)]
        for k in range(len(common)):
            left, right = next(streams[0], None), next(streams[1], None)
            if left is None or right is None:
                ended = videos[0] if left is None else videos[1]
                warnings.warn(
                    f"{ended}: decoding stopped before frame {int(positions[0 if left is None else 1][k])}; "
                    f"the sequence ends after {k} frames",
                    SequenceWarning,
                    stacklevel=2,
                )
                break
            writer.write(
                k, (upright_image(left, turns[0]), upright_image(right, turns[1])), float(times[k])
            )
            written += 1
        for stream in streams:
            stream.close()  # type: ignore[attr-defined]
    notes = tuple(
        note
        for cam, video in zip(cams, videos)
        if (note := mirrored_board_note(session_dir, cam, video)) is not None
    )
    return ImportResult(Path(out_dir), (cams[0], cams[1]), written, common[:written], fps, notes)


#: Frames of a camera's video searched for the board when checking how it sees it.
BOARD_SAMPLES = 24


def board_seen_mirrored(video: Path, spec: object, samples: int = BOARD_SAMPLES) -> bool | None:
    """How ``video`` shows the ChArUco board ``spec``: True if its markers are found only in
    frames flipped left-right, False if found as they are, None if not found in ``samples``
    frames spread over the video."""
    from cuetrack.calib.charuco import CharucoCornerDetector

    detector = CharucoCornerDetector(spec)  # type: ignore[arg-type]
    capture = cv2.VideoCapture(str(video))
    try:
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        step = max(1, count // samples) if count > 0 else 1
        flipped = False
        for i in range(step * samples):
            if not capture.grab():
                break
            if i % step:
                continue
            ok, image = capture.retrieve()
            if not ok:
                continue
            if len(detector.detect(image)) >= 6:
                return False
            flipped = flipped or len(detector.detect_mirrored(image)) >= 6
    finally:
        capture.release()
    return True if flipped else None


def mirrored_board_note(session_dir: Path, cam: int, video: Path) -> str | None:
    """One line when camera ``cam`` finds the session's ChArUco board (``charuco.toml``) only in
    flipped frames; None otherwise (or without a board file).

    caliscope then un-mirrors the corners it finds, so its calibration is of the frames as
    recorded, which are imported as they are: right for a camera that sees the board from behind
    (a transparent or double-sided board), wrong for one whose images are mirrored, which
    ``cuetrack-calibrate inputs=[...]`` tells apart.
    """
    from cuetrack.calib.charuco import CharucoBoardSpec

    board_file = session_dir / "charuco.toml"
    if not board_file.is_file():
        return None
    if not board_seen_mirrored(video, CharucoBoardSpec.from_caliscope(board_file)):
        return None
    return (
        f"camera {cam}: the ChArUco board is found only in its frames flipped left-right; "
        "caliscope un-mirrors those corners, so it sees the board from behind and its frames "
        "are imported as recorded (if its images are mirrored instead, cuetrack-calibrate "
        "inputs=[...] says so)"
    )


def _check_video(video: Path, camera: Camera, needed: int, listed: int) -> None:
    capture = cv2.VideoCapture(str(video))
    try:
        if not capture.isOpened():
            raise DataError("cannot be opened as a video", path=video)
        width = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        capture.release()
    if (width, height) != (camera.width, camera.height):
        raise DataError(
            f"frames are {width}x{height} but {CAMERA_ARRAY_FILE} says "
            f"{camera.width}x{camera.height}",
            path=video,
        )
    if 0 < count < needed:
        raise DataError(
            f"has {count} frames but {TIMESTAMPS_FILE} lists {listed} for this camera", path=video
        )


def _video_fps(video: Path) -> float:
    capture = cv2.VideoCapture(str(video))
    try:
        fps = capture.get(cv2.CAP_PROP_FPS)
    finally:
        capture.release()
    return float(fps) if math.isfinite(fps) and fps > 0 else 30.0


def _frames_at(video: Path, positions: np.ndarray) -> Iterator[np.ndarray]:
    """Decode ``video`` once, yielding the frames at the increasing ``positions``."""
    capture = cv2.VideoCapture(str(video))
    try:
        current = 0
        for wanted in positions:
            while current < wanted:  # skipped frames: grab without converting
                if not capture.grab():
                    return
                current += 1
            ok, image = capture.read()
            if not ok:
                return
            current += 1
            yield image
    finally:
        capture.release()
