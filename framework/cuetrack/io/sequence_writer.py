"""Writing a stereo sequence folder (the simulator, the caliscope importer, live recording)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from types import TracebackType

import cv2
import numpy as np

from cuetrack.errors import DataError
from cuetrack.geometry.rig import Rig
from cuetrack.io.atomic import (
    atomic_write_text,
    discard,
    partial_folder,
    replace_folder,
    write_error,
)
from cuetrack.io.calibration import CALIBRATION_FILE, validate_rig, write_calibration
from cuetrack.io.groundtruth import GROUNDTRUTH_FILE, groundtruth_csv
from cuetrack.io.sequence import CAMERA_NAMES
from cuetrack.io.sequence_meta import SEQUENCE_FILE, SequenceMeta, write_sequence_meta
from cuetrack.io.timestamps import TIMESTAMPS_FILE, timestamps_csv

# What a previous sequence in the folder may consist of (replaced by overwrite=True).
_SEQUENCE_ENTRIES = (
    *CAMERA_NAMES,
    CALIBRATION_FILE,
    SEQUENCE_FILE,
    TIMESTAMPS_FILE,
    GROUNDTRUTH_FILE,
    "visibility.csv",  # the simulator's sidecar
)


class SequenceWriter:
    """Write frames into a new sequence folder that :class:`~cuetrack.io.sequence.SequenceFolder`
    reads.

    Everything is written into a temporary folder beside ``path``
    (``<name>.partial-XXXXXXXX``, :mod:`cuetrack.io.atomic`): ``calibration.yml`` and
    ``sequence.yml`` when the writer is created, each image when it is given
    (``left/000000.png``, ...), ``timestamps.csv`` and ``groundtruth.csv`` on :meth:`close`,
    which then swaps the folder into place. An earlier sequence at ``path`` is replaced only by
    a complete one; a run killed before leaves it intact, and its own frames in the partial
    folder. A ``with`` block that ends by an exception leaves the partial folder (a readable
    sequence of the frames so far) and ``path`` untouched, unless ``commit_on_error`` (a live
    recording keeps what it recorded, whatever ends the session).

    Parameters
    ----------
    path : path-like
        Folder to create. An existing non-empty folder is refused unless ``overwrite``; then the
        previous sequence (left/, right/, calibration.yml, sequence.yml, timestamps.csv,
        groundtruth.csv, visibility.csv, videos) is replaced when the new one is complete, and
        any other file in the folder (a user's notes) is moved into the new folder.
    rig : Rig
        Two cameras (left = camera 0); images must have their sizes.
    fps : float
        Nominal frame rate, written to ``sequence.yml``.
    name, description : str, optional
        Written to ``sequence.yml``.
    overwrite : bool
    image_format : str
        File extension of the images: ``png`` (lossless, default), ``jpg``, ``bmp``, ...
    png_compression : int
        0 (fast, big) .. 9 (slow, small); OpenCV's default is 3.
    commit_on_error : bool
        Swap the partial folder into place also when the ``with`` block raises.

    Attributes
    ----------
    path : Path
        The target folder.
    folder : Path
        Where files are written now (the partial folder until :meth:`close`, then ``path``).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        rig: Rig,
        fps: float,
        name: str | None = None,
        description: str | None = None,
        *,
        overwrite: bool = False,
        image_format: str = "png",
        png_compression: int = 3,
        commit_on_error: bool = False,
    ) -> None:
        self.path = Path(path)
        if rig.n_cameras != 2:
            raise DataError(
                f"a sequence folder holds two cameras (left, right), the rig has {rig.n_cameras}",
                path=self.path,
            )
        validate_rig(rig, self.path / CALIBRATION_FILE)
        if not (math.isfinite(fps) and fps > 0):
            raise DataError(f"fps must be positive, got {fps}", path=self.path)
        self.rig = rig
        self.fps = float(fps)
        self._suffix = "." + image_format.lower().lstrip(".")
        self._params = (
            [cv2.IMWRITE_PNG_COMPRESSION, int(png_compression)] if self._suffix == ".png" else []
        )
        self.commit_on_error = bool(commit_on_error)
        self._check_target(overwrite)
        self.folder = partial_folder(self.path)
        try:
            for camera in CAMERA_NAMES:
                (self.folder / camera).mkdir()
            write_calibration(self.folder / CALIBRATION_FILE, rig)
            write_sequence_meta(
                self.folder / SEQUENCE_FILE, SequenceMeta(self.fps, name, description)
            )
        except BaseException:
            discard(self.folder)
            raise
        self._times: list[float] = []
        self._truth: dict[int, tuple[np.ndarray, float]] = {}
        self._closed = False
        self._pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="sequence-writer")
        self._pending: list[Future[None]] = []

    def _check_target(self, overwrite: bool) -> None:
        if self.path.exists() and not self.path.is_dir():
            raise DataError("exists and is not a folder", path=self.path)
        if self.path.is_dir() and any(self.path.iterdir()):
            if not overwrite:
                raise DataError(
                    "output folder exists and is not empty; choose another or overwrite it (overwrite=true)",
                    path=self.path,
                )
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise write_error(exc, self.path.parent) from None

    @property
    def n_frames(self) -> int:
        """Frames written so far."""
        return len(self._times)

    def write(self, frame_index: int, images: Sequence[np.ndarray], timestamp: float) -> None:
        """Write one stereo frame.

        Parameters
        ----------
        frame_index : int
            Must be :attr:`n_frames` (frames are positional: 0, 1, 2, ...).
        images : (left, right), each (H, W, 3) uint8 BGR or (H, W) uint8 grey
            Sizes must match the rig's cameras.
        timestamp : float
            Seconds; strictly increasing.
        """
        if self._closed:
            raise ValueError("SequenceWriter is closed")
        if frame_index != self.n_frames:
            raise ValueError(f"frame_index {frame_index}: expected {self.n_frames} (0, 1, 2, ...)")
        if len(images) != 2:
            raise ValueError(f"need 2 images (left, right), got {len(images)}")
        timestamp = float(timestamp)
        if not math.isfinite(timestamp) or (self._times and timestamp <= self._times[-1]):
            raise ValueError(
                f"frame {frame_index}: timestamp {timestamp} must be finite and after "
                f"{self._times[-1] if self._times else '-inf'}"
            )
        for image, name, camera in zip(images, CAMERA_NAMES, self.rig.cameras):
            if image is None:
                raise ValueError(f"frame {frame_index}: no {name} image")
            if image.shape[:2] != (camera.height, camera.width):
                raise ValueError(
                    f"frame {frame_index}: {name} image is {image.shape[1]}x{image.shape[0]}, "
                    f"the rig says {camera.width}x{camera.height}"
                )
        # Encoding runs on worker threads (cv2.imwrite releases the GIL): the cameras' images in
        # parallel and overlapping the caller's next frame. At most two frames are in flight, so
        # memory stays bounded.
        previous = self._pending
        self._pending = [
            self._pool.submit(
                self._write_image,
                self.folder / name / f"{frame_index:06d}{self._suffix}",
                np.ascontiguousarray(image),
            )
            for image, name in zip(images, CAMERA_NAMES)
        ]
        self._wait(previous)
        self._times.append(timestamp)

    def _write_image(self, target: Path, image: np.ndarray) -> None:
        try:
            ok, encoded = cv2.imencode(self._suffix, image, self._params)
        except cv2.error as exc:
            raise DataError(f"cannot be written: {exc}", path=target) from None
        if not ok:
            raise DataError("cannot be written", path=target)
        try:  # written here (not by cv2.imwrite) so that a full disk is an error, not a False
            target.write_bytes(encoded.tobytes())
        except OSError as exc:
            raise write_error(exc, target) from None

    def flush(self) -> None:
        """Wait until every image given so far is on disk (in :attr:`folder`)."""
        pending, self._pending = self._pending, []
        self._wait(pending)

    @staticmethod
    def _wait(futures: list[Future[None]]) -> None:
        for future in futures:
            future.result()  # re-raises a write error in the caller's thread

    def write_truth(
        self, frame: int, xyz: Sequence[float] | np.ndarray, r: float | None = None
    ) -> None:
        """Record the head's true centre ``xyz`` (3,) metres (left camera) and radius ``r``."""
        point = np.asarray(xyz, dtype=np.float64).reshape(3)
        radius = math.nan if r is None else float(r)
        if not np.all(np.isfinite(point)):
            raise ValueError(f"frame {frame}: ground truth must be finite, got {point}")
        if not math.isnan(radius) and radius <= 0:
            raise ValueError(f"frame {frame}: radius must be positive, got {radius}")
        self._truth[int(frame)] = (point, radius)

    def close(self, commit: bool = True) -> None:
        """Write ``timestamps.csv`` (and ``groundtruth.csv`` if any truth was given) and, with
        ``commit``, swap the folder into place at :attr:`path`. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._wait(self._pending)
        finally:
            self._pool.shutdown(wait=True)
            atomic_write_text(self.folder / TIMESTAMPS_FILE, timestamps_csv(self._times))
            # Truth of frames never written (an interrupted run) would not read back: drop it.
            frames = sorted(f for f in self._truth if 0 <= f < self.n_frames)
            if frames:
                xyz = np.array([self._truth[f][0] for f in frames])
                radii = np.array([self._truth[f][1] for f in frames])
                atomic_write_text(
                    self.folder / GROUNDTRUTH_FILE, groundtruth_csv(frames, xyz, radii)
                )
        if commit:
            self._carry_over_foreign_files()
            replace_folder(self.folder, self.path)
            self.folder = self.path

    def _carry_over_foreign_files(self) -> None:
        """Move what is not a sequence's in the old folder (a user's notes) into the new one, so
        the swap replaces the old sequence only."""
        if not self.path.is_dir():
            return
        for entry in sorted(self.path.iterdir()):
            if entry.name in _SEQUENCE_ENTRIES or entry.stem in CAMERA_NAMES:
                continue  # left.mp4, right.avi: the old sequence's videos
            try:
                os.rename(entry, self.folder / entry.name)
            except OSError as exc:
                raise write_error(exc, entry) from None

    def __enter__(self) -> SequenceWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close(commit=exc_type is None or self.commit_on_error)
