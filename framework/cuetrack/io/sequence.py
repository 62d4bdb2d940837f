"""Stereo sequences on disk: a folder in the format of ``/work/shared/formats.md``.

::

    <sequence>/
      calibration.yml     required (cuetrack.io.calibration)
      left/  right/       images, any format cv2.imread reads, sorted by name, paired by position
                          when both folders hold the same names, else by file name
                          (or two videos left.<ext>, right.<ext>)
      sequence.yml        optional: fps, name, description
      timestamps.csv      optional: frame,t (else t = frame / fps)
      groundtruth.csv     optional: frame,x,y,z[,r]

:class:`SequenceFolder` validates all of this except the pixels when it is created (before a
caller writes any output) and then streams one frame at a time. :func:`check_sequence` also reads
every image.
"""

from __future__ import annotations

import logging
import os
import re
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from cuetrack.errors import DataError, SequenceWarning
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame
from cuetrack.io.calibration import CALIBRATION_FILE, read_calibration
from cuetrack.io.groundtruth import GROUNDTRUTH_FILE, GroundTruth, read_groundtruth
from cuetrack.io.limits import check_image_pixels, image_size_from_header
from cuetrack.io.sequence_meta import SEQUENCE_FILE, SequenceMeta, read_sequence_meta
from cuetrack.io.timestamps import TIMESTAMPS_FILE, frame_times, read_timestamps

log = logging.getLogger(__name__)

__all__ = ["CAMERA_NAMES", "DEFAULT_FPS", "SequenceFolder", "SequenceWarning", "check_sequence"]

#: Camera folder (or video stem) names, in rig order.
CAMERA_NAMES = ("left", "right")
#: File extensions taken as images in left/ and right/ (what cv2.imread decodes); others are
#: ignored, so notes or thumbnails in the folders do not break pairing.
IMAGE_SUFFIXES = frozenset(
    ".png .jpg .jpeg .jpe .bmp .dib .tif .tiff .webp .pbm .pgm .ppm .pxm .pnm .sr .ras .exr "
    ".hdr .pic .jp2 .avif".split()
)
#: Frame rate assumed when neither sequence.yml, a video nor timestamps.csv gives one.
DEFAULT_FPS = 30.0
# Raw pixel coordinates (what the calibration refers to): never rotate by EXIF orientation.
_IMREAD_FLAGS = cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION
# How many leading frames to try when looking for a readable first image to check its size.
_FIRST_READABLE_TRIES = 10


def read_image(path: Path) -> np.ndarray | None:
    """``(H, W, 3) uint8 BGR`` image (grey and 16-bit images converted), or None if unreadable.

    An image whose header announces more than :data:`~cuetrack.io.limits.MAX_IMAGE_PIXELS` is
    not decoded (None).
    """
    try:
        check_image_pixels(path)
    except DataError:
        return None
    try:
        image = cv2.imread(str(path), _IMREAD_FLAGS)
    except cv2.error:
        return None
    if image is None or image.size == 0:
        return None
    if image.ndim == 2:  # defensive: IMREAD_COLOR already gives three channels
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    return image


# ----------------------------------------------------------------------------------------------
# one camera's stream: an image folder or a video


class _ImageFolder:
    """The sorted image files of ``left/`` or ``right/``.

    :attr:`paths` is the frame order; :func:`_pair_by_name` may insert ``None`` where the other
    camera has a frame this one lacks. :attr:`expected_size` (the calibrated ``(width,
    height)``) lets an image of another size be refused from its header, before decoding.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.label = f"{folder.name}/"
        self.files = sorted(
            (
                p
                for p in folder.iterdir()
                if p.suffix.lower() in IMAGE_SUFFIXES and not p.name.startswith(".") and p.is_file()
            ),
            key=lambda p: p.name,
        )
        self.paths: list[Path | None] = list(self.files)
        self.n_frames = len(self.files)
        self.fps: float | None = None
        self.expected_size: tuple[int, int] | None = None

    def _header_size(self, path: Path) -> tuple[int, int] | None:
        """The size in the header of ``path`` when it is not the calibrated one (the image is
        then not decoded: a small file may decode into gigabytes); else None."""
        size = image_size_from_header(path)
        if size is not None and self.expected_size is not None and size != self.expected_size:
            return size
        return None

    def first_image(self) -> tuple[np.ndarray | None, Path | None, tuple[int, int] | None]:
        """``(image, path, header size)`` of the first readable image of the first few; the
        header size is given (and the image None) when it is not the calibrated size."""
        for path in self.files[:_FIRST_READABLE_TRIES]:
            size = self._header_size(path)
            if size is not None:
                return None, path, size
            image = read_image(path)
            if image is not None:
                return image, path, None
        return None, self.files[0] if self.files else None, None

    def frames(self) -> Iterator[tuple[np.ndarray | None, str, tuple[int, int] | None]]:
        """Yield ``(image or None, where, header size)`` per frame; ``where`` is the file's path
        (empty for a frame this camera lacks, which :class:`SequenceFolder` warned about once);
        the header size as in :meth:`first_image`."""
        for path in self.paths:
            if path is None:
                yield None, "", None
                continue
            size = self._header_size(path)
            yield (read_image(path) if size is None else None), str(path), size


class _Video:
    """A video ``left.<ext>`` or ``right.<ext>``, decoded sequentially."""

    def __init__(self, file: Path) -> None:
        self.file = file
        self.label = file.name
        capture = self._open()
        try:
            fps = capture.get(cv2.CAP_PROP_FPS)
            self.fps = float(fps) if np.isfinite(fps) and fps > 0 else None
            count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
            if count <= 0:  # some containers do not say: count by decoding
                count = 0
                while capture.grab():
                    count += 1
            self.n_frames = count
        finally:
            capture.release()

    def _open(self) -> cv2.VideoCapture:
        capture = cv2.VideoCapture(str(self.file))
        if not capture.isOpened():
            raise DataError("cannot be opened as a video", path=self.file)
        return capture

    def first_image(self) -> tuple[np.ndarray | None, Path | None, tuple[int, int] | None]:
        capture = self._open()
        try:
            ok, image = capture.read()
        finally:
            capture.release()
        return (image if ok else None), self.file, None

    def frames(self) -> Iterator[tuple[np.ndarray | None, str, tuple[int, int] | None]]:
        """Yield ``(image, where, None)`` per decoded frame; stops where decoding stops."""
        capture = self._open()
        try:
            index = 0
            while True:
                ok, image = capture.read()
                if not ok:
                    return
                if image.ndim == 2:
                    image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
                yield image, f"{self.file} (frame {index})", None
                index += 1
        finally:
            capture.release()


def _find_stream(folder: Path, name: str) -> _ImageFolder | _Video:
    directory = folder / name
    if directory.is_dir():
        stream = _ImageFolder(directory)
        if stream.n_frames == 0:
            raise DataError(
                f"holds no images ({', '.join(sorted(IMAGE_SUFFIXES)[:6])}, ...)", path=directory
            )
        return stream
    videos = sorted(p for p in folder.glob(f"{name}.*") if p.is_file())
    if len(videos) > 1:
        raise DataError(
            f"more than one {name} video: {', '.join(p.name for p in videos)}", path=folder
        )
    if not videos:
        raise DataError(f"missing folder '{name}/' (or a video '{name}.<ext>')", path=folder)
    video = _Video(videos[0])
    if video.n_frames == 0:
        raise DataError("holds no frames", path=videos[0])
    return video


# ----------------------------------------------------------------------------------------------
# the sequence


@dataclass(frozen=True)
class _Layout:
    """What opening a folder found (shared by SequenceFolder and check_sequence)."""

    path: Path
    rig: Rig
    streams: tuple[_ImageFolder | _Video, _ImageFolder | _Video]
    n_frames: int
    counts_differ: bool  # two videos of different length (the sequence ends at the shorter)
    meta: SequenceMeta
    fps: float
    timestamps: np.ndarray
    groundtruth: GroundTruth | None
    grey_images: tuple[tuple[str, str], ...] = ()  # (label, first image) of grey cameras
    unpaired: tuple[str, ...] = ()  # frames one camera lacks (paired by name), described


def _open_layout(path: Path) -> _Layout:
    if not path.exists():
        raise DataError("sequence folder not found", path=path)
    if not path.is_dir():
        raise DataError("is not a folder (a sequence is a folder)", path=path)
    calibration = path / CALIBRATION_FILE
    if not calibration.is_file():
        raise DataError(f"missing {CALIBRATION_FILE}", path=path)
    rig = read_calibration(calibration)
    if rig.n_cameras > 2:
        log.info(
            "%s: %d cameras calibrated; the sequence uses cameras 1 and 2",
            calibration,
            rig.n_cameras,
        )
        rig = rig.subset([0, 1])
    streams = (_find_stream(path, CAMERA_NAMES[0]), _find_stream(path, CAMERA_NAMES[1]))
    for stream, camera in zip(streams, rig.cameras):
        if isinstance(stream, _ImageFolder):
            stream.expected_size = (camera.width, camera.height)
    unpaired: tuple[str, ...] = ()
    if isinstance(streams[0], _ImageFolder) and isinstance(streams[1], _ImageFolder):
        unpaired = _pair_by_name(streams[0], streams[1], path)
    counts = [s.n_frames for s in streams]
    both_videos = all(isinstance(s, _Video) for s in streams)
    if counts[0] != counts[1] and not both_videos:
        raise DataError(
            f"{streams[0].label} has {counts[0]} frames but {streams[1].label} has {counts[1]} "
            f"(frames pair by position)",
            path=path,
        )
    n_frames = min(counts)
    grey = tuple(
        (stream.label, where)
        for stream, camera in zip(streams, rig.cameras)
        if (where := _check_first_image(stream, camera, path)) is not None
    )

    meta = (
        read_sequence_meta(path / SEQUENCE_FILE)
        if (path / SEQUENCE_FILE).is_file()
        else SequenceMeta()
    )
    timestamps_path = path / TIMESTAMPS_FILE
    times = read_timestamps(timestamps_path) if timestamps_path.is_file() else None
    if times is not None:
        longest = max(counts) if both_videos else n_frames
        if not (n_frames <= len(times) <= longest):
            raise DataError(
                f"has {len(times)} rows but the sequence has {n_frames} frames",
                path=timestamps_path,
            )
        times = times[:n_frames]
    video_fps = next((s.fps for s in streams if s.fps is not None), None)
    if meta.fps is not None:
        fps = meta.fps
    elif video_fps is not None:
        fps = video_fps
    elif times is not None and len(times) > 1:
        fps = float(1.0 / np.median(np.diff(times)))
    else:
        fps = DEFAULT_FPS
        if times is None:
            log.warning(
                "%s: no fps in %s and no %s; assuming %g fps",
                path,
                SEQUENCE_FILE,
                TIMESTAMPS_FILE,
                fps,
            )
    if times is None:
        times = frame_times(n_frames, fps)

    truth_path = path / GROUNDTRUTH_FILE
    truth = read_groundtruth(truth_path) if truth_path.is_file() else None
    if truth is not None and len(truth) and truth.frames[-1] >= n_frames:
        raise DataError(
            f"frame {int(truth.frames[-1])} is beyond the sequence's {n_frames} frames",
            path=truth_path,
        )
    return _Layout(
        path,
        rig,
        streams,
        n_frames,
        counts[0] != counts[1],
        meta,
        fps,
        times,
        truth,
        grey,
        unpaired,
    )


def _frame_keys(files: list[Path]) -> list[str]:
    return [p.stem for p in files]


def _number_keys(files: list[Path]) -> list[str] | None:
    """The last group of digits of each name (``L_0012.png`` -> ``12``), if every name has one
    and they are unique."""
    keys = []
    for p in files:
        digits = re.findall(r"\d+", p.stem)
        if not digits:
            return None
        keys.append(str(int(digits[-1])))
    return keys if len(set(keys)) == len(keys) else None


def _pair_by_name(left: _ImageFolder, right: _ImageFolder, path: Path) -> tuple[str, ...]:
    """Pair the two folders' images by file name when their names differ.

    Same names (the usual case): position and name agree, nothing changes. Otherwise, when the
    names (or, failing that, the numbers in them: ``L_0012.png`` with ``R_0012.png``) overlap,
    frames are the union of the names in sorted order and a camera lacking a frame gets
    ``None`` there. Returns one description per camera lacking frames (empty when nothing was
    missing); the streams' ``paths`` and ``n_frames`` are updated.
    """
    keys_l, keys_r = _frame_keys(left.files), _frame_keys(right.files)
    if keys_l == keys_r:
        return ()
    if not set(keys_l) & set(keys_r):
        numbers_l, numbers_r = _number_keys(left.files), _number_keys(right.files)
        if numbers_l is None or numbers_r is None or numbers_l == numbers_r:
            return ()  # no names in common: pair by position (formats.md)
        if not set(numbers_l) & set(numbers_r):
            return ()
        keys_l, keys_r = numbers_l, numbers_r
    if len(set(keys_l)) != len(keys_l) or len(set(keys_r)) != len(keys_r):
        return ()  # the same stem twice (000001.png and 000001.jpg): leave it to position
    by_l, by_r = dict(zip(keys_l, left.files)), dict(zip(keys_r, right.files))
    order = {k: i for i, k in enumerate(sorted(set(keys_l) | set(keys_r), key=_natural))}
    keys = sorted(order, key=order.__getitem__)
    left.paths = [by_l.get(k) for k in keys]
    right.paths = [by_r.get(k) for k in keys]
    left.n_frames = right.n_frames = len(keys)
    notes = []
    for stream, other in ((left, right), (right, left)):
        lacking = [
            (i, other_path.name)
            for i, (mine, other_path) in enumerate(zip(stream.paths, other.paths))
            if mine is None and other_path is not None
        ]
        if lacking:
            names = ", ".join(f"{name} (frame {i})" for i, name in lacking[:5])
            more = f" and {len(lacking) - 5} more" if len(lacking) > 5 else ""
            notes.append(f"{stream.label} lacks {names}{more}")
    return tuple(notes)


def _natural(key: str) -> tuple[int, int | str]:
    return (0, int(key)) if key.isdigit() else (1, key)


def _check_first_image(stream: _ImageFolder | _Video, camera: Camera, folder: Path) -> str | None:
    """DataError unless the first image reads and has the calibrated size; returns its path
    if it is grey (three equal channels once read as BGR), else None."""
    image, where, header_size = stream.first_image()
    if image is not None:
        header_size = (image.shape[1], image.shape[0])
    if header_size is None:
        raise DataError("cannot be read as an image (first frame)", path=where)
    width, height = header_size
    if image is None or (width, height) != (camera.width, camera.height):
        raise DataError(
            f"image is {width}x{height} but {CALIBRATION_FILE} says {camera.width}x{camera.height}",
            path=where,
        )
    grey = np.array_equal(image[..., 0], image[..., 1]) and np.array_equal(
        image[..., 1], image[..., 2]
    )
    return str(where) if grey else None


class SequenceFolder:
    """A stereo sequence folder as a :class:`cuetrack.interfaces.Source`.

    Everything but the pixels is validated here (a one-line :class:`DataError` for a missing
    folder, ``calibration.yml``, ``left/`` or ``right/``, empty folders, different frame counts,
    a first image whose size differs from the calibration, bad ``sequence.yml``,
    ``timestamps.csv`` or ``groundtruth.csv``). Iteration then reads one frame at a time: memory
    does not grow with the length of the sequence.

    During iteration an unreadable image (or one of the wrong size) becomes ``None`` in its
    :class:`Frame` with a :class:`SequenceWarning` naming the file, and counts in
    :attr:`skipped_images`. Two videos of different length: a warning, and the sequence ends with
    the shorter. Grey images (a camera's first image has three equal channels): a warning, since
    colour cues see no hue in them.

    Parameters
    ----------
    path : path-like
        The sequence folder.

    Attributes
    ----------
    path : Path
    rig : Rig
        Two cameras from ``calibration.yml``; camera 0 = left.
    name : str
        ``name`` from ``sequence.yml``, else the folder's name.
    description : str
    fps : float
        ``sequence.yml``, else the video's, else from ``timestamps.csv``, else :data:`DEFAULT_FPS`.
    timestamps : (F,) float64
        Frame times in seconds.
    groundtruth : GroundTruth or None
    skipped_images : int
        Images replaced by None during the current (or last) iteration.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        layout = _open_layout(Path(path))
        self._layout = layout
        self.path = layout.path
        self.rig = layout.rig
        self.name = layout.meta.name or layout.path.name
        self.description = layout.meta.description or ""
        self.fps = layout.fps
        self.timestamps = layout.timestamps
        self.groundtruth = layout.groundtruth
        self.skipped_images = 0
        if layout.counts_differ:
            a, b = layout.streams
            warnings.warn(
                f"{self.path}: {a.label} has {a.n_frames} frames but {b.label} has {b.n_frames}; "
                f"the sequence ends after {layout.n_frames}",
                SequenceWarning,
                stacklevel=2,
            )
        if layout.unpaired:  # the folders' names differ: paired by name, not by position
            warnings.warn(
                f"{self.path}: left/ and right/ hold different frames, paired by file name: "
                f"{'; '.join(layout.unpaired)}; those frames have one camera",
                SequenceWarning,
                stacklevel=2,
            )
        if layout.grey_images:  # one warning for the sequence, naming the first grey image
            labels = " and ".join(label for label, _ in layout.grey_images)
            warnings.warn(
                f"{layout.grey_images[0][1]}: grey images (no colour) in {labels}; colour cues "
                f"such as skin and body see no hue there",
                SequenceWarning,
                stacklevel=2,
            )

    @property
    def is_video(self) -> bool:
        """The cameras are videos (``left.<ext>``), not image folders."""
        return isinstance(self._layout.streams[0], _Video)

    def __len__(self) -> int:
        return self._layout.n_frames

    def __repr__(self) -> str:
        return f"SequenceFolder({str(self.path)!r}, frames={len(self)}, fps={self.fps:g})"

    def __iter__(self) -> Iterator[Frame]:
        self.skipped_images = 0
        readers = [stream.frames() for stream in self._layout.streams]
        try:
            for index in range(len(self)):
                images: list[np.ndarray | None] = []
                for reader, camera, stream in zip(readers, self.rig.cameras, self._layout.streams):
                    item = next(reader, None)
                    if item is None:  # a video decoded fewer frames than it announced
                        warnings.warn(
                            f"{self.path}: {stream.label} ends after {index} frames "
                            f"(expected {len(self)}); the sequence ends there",
                            SequenceWarning,
                            stacklevel=2,
                        )
                        return
                    image, where, header_size = item
                    if image is None and not where:
                        images.append(None)  # a frame this camera lacks (warned once)
                    else:
                        images.append(self._usable(image, where, camera, header_size))
                yield Frame(index, float(self.timestamps[index]), tuple(images))
        finally:
            for reader in readers:
                reader.close()  # type: ignore[attr-defined]

    def _usable(
        self,
        image: np.ndarray | None,
        where: str,
        camera: Camera,
        header_size: tuple[int, int] | None = None,
    ) -> np.ndarray | None:
        size = header_size if image is None else (image.shape[1], image.shape[0])
        if size is None:
            problem = "cannot be read as an image"
        elif size != (camera.width, camera.height):
            problem = f"is {size[0]}x{size[1]}, calibration says {camera.width}x{camera.height}"
        else:
            return image
        self.skipped_images += 1
        warnings.warn(
            f"{where}: {problem}; using no image for this camera",
            SequenceWarning,
            stacklevel=3,
        )
        return None


def check_sequence(path: str | os.PathLike[str]) -> None:
    """Fully validate a sequence folder: also read every image and check its size.

    Raises
    ------
    DataError
        The first problem found (everything :class:`SequenceFolder` checks, plus an unreadable
        image, an image of the wrong size, or videos of different lengths), naming the file.
    """
    layout = _open_layout(Path(path))
    if layout.counts_differ:
        a, b = layout.streams
        raise DataError(
            f"{a.label} has {a.n_frames} frames but {b.label} has {b.n_frames}", path=layout.path
        )
    for stream, camera in zip(layout.streams, layout.rig.cameras):
        count = 0
        for image, where, header_size in stream.frames():
            if image is None and not where:
                raise DataError(f"{stream.label} lacks frame {count}", path=layout.path)
            if image is not None:
                header_size = (image.shape[1], image.shape[0])
            if header_size is None:
                raise DataError("cannot be read as an image", path=where)
            width, height = header_size
            if image is None or (width, height) != (camera.width, camera.height):
                raise DataError(
                    f"image is {width}x{height} but {CALIBRATION_FILE} says "
                    f"{camera.width}x{camera.height}",
                    path=where,
                )
            count += 1
        if count != layout.n_frames:
            raise DataError(
                f"decodes {count} frames but announces {layout.n_frames}",
                path=stream.file if isinstance(stream, _Video) else stream.folder,
            )
