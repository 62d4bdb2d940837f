"""Stereo image pairs for calibration: two glob patterns of image files, or two videos.

Pairs are matched by position: the i-th file of the sorted left glob with the i-th file of the
sorted right glob (as in a sequence folder, see formats.md), or frame i of the left video with
frame i of the right video. Every problem is a one-line :class:`~cuetrack.errors.DataError`.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from cuetrack.errors import ConfigError, DataError

# Suffixes read as single images; any other existing file is opened as a video.
IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".pbm", ".webp", ".jp2"}
)

ImageInput = str | os.PathLike[str] | Sequence[np.ndarray]


@dataclass(frozen=True)
class StereoPair:
    """One left/right view pair, in grey.

    Attributes
    ----------
    label : str
        Names the pair in reports: ``"left01.jpg|right01.jpg"`` or ``"frame 30"``.
    left, right : (H, W) uint8
        Grey images.
    left_name, right_name : str
        Where each image came from (file path, or ``"video.mp4 frame 30"``), for errors.
    """

    label: str
    left: np.ndarray
    right: np.ndarray
    left_name: str
    right_name: str


def to_grey(image: np.ndarray) -> np.ndarray:
    """``(H, W) uint8`` grey version of an ``(H, W)`` or ``(H, W, 3|4)`` BGR(A) image."""
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 3:
        code = cv2.COLOR_BGRA2GRAY if image.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        image = cv2.cvtColor(image, code)
    if image.ndim != 2:
        raise DataError(f"expected a grey or BGR image, got an array of shape {image.shape}")
    if image.dtype != np.uint8:
        # Chessboard detection wants 8 bits; scale other depths to the full 0..255 range.
        image = cv2.normalize(image, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)  # type: ignore[call-overload]
    return image


def describe(source: ImageInput) -> str:
    """How errors and reports name an input: the pattern or path, or "the given images"."""
    if isinstance(source, (str, os.PathLike)):
        return os.fspath(source)
    return "the given images"


@dataclass(frozen=True)
class _Stream:
    """One side's frames: a sorted file list, a video, or in-memory arrays."""

    side: str
    description: str
    files: tuple[str, ...] | None = None
    video: str | None = None
    arrays: Sequence[np.ndarray] | None = None

    @property
    def known_count(self) -> int | None:
        """Number of frames when known without decoding (files and arrays)."""
        if self.files is not None:
            return len(self.files)
        if self.arrays is not None:
            return len(self.arrays)
        return None

    def sample(self, every: int) -> Iterator[tuple[str, str, np.ndarray | None]]:
        """Every frame as ``(short label, full name, image)``; image None unless ``i % every == 0``."""
        if self.files is not None:
            for i, name in enumerate(self.files):
                image = None
                if i % every == 0:
                    image = cv2.imread(name, cv2.IMREAD_GRAYSCALE)
                    if image is None:
                        raise DataError("cannot read this image file", path=name)
                yield Path(name).name, name, image
        elif self.arrays is not None:
            for i, array in enumerate(self.arrays):
                image = to_grey(array) if i % every == 0 else None
                yield f"{self.side} image {i}", f"{self.side} image {i}", image
        else:
            assert self.video is not None
            capture = cv2.VideoCapture(self.video)
            if not capture.isOpened():
                raise DataError("cannot open this video file", path=self.video)
            try:
                i = 0
                while True:
                    if i % every == 0:
                        ok, frame = capture.read()
                        image = to_grey(frame) if ok else None
                    else:
                        ok, image = capture.grab(), None  # grab: skip without converting
                    if not ok:
                        return
                    yield f"frame {i}", f"{self.video} frame {i}", image
                    i += 1
            finally:
                capture.release()


def _open(source: ImageInput, side: str) -> _Stream:
    """Resolve one side's input (glob, image file, video file or arrays) without decoding."""
    if not isinstance(source, (str, os.PathLike)):
        return _Stream(side, describe(source), arrays=source)
    text = os.fspath(source)
    if glob.has_magic(text):
        files = tuple(sorted(p for p in glob.glob(text) if os.path.isfile(p)))
        if not files:
            raise DataError(f"{side} pattern {text} matches no files")
        return _Stream(side, text, files=files)
    path = Path(text)
    if path.is_dir():
        raise DataError(
            f"{side} {text} is a folder; give a glob such as {path / '*.png'} or a video file"
        )
    if not path.is_file():
        raise DataError(f"{side} {text} does not exist")
    if path.suffix.lower() in IMAGE_SUFFIXES:
        return _Stream(side, text, files=(text,))
    return _Stream(side, text, video=text)


def _noun(stream: _Stream) -> str:
    return "frames" if stream.video is not None else "images"


def _count_mismatch(left: _Stream, n_left: int, right: _Stream, n_right: int) -> str:
    """``"left has 13 images, right has 12 (L vs R)"``."""
    noun = "" if _noun(left) == _noun(right) else f" {_noun(right)}"
    return (
        f"left has {n_left} {_noun(left)}, right has {n_right}{noun} "
        f"({left.description} vs {right.description})"
    )


def stereo_pairs(left: ImageInput, right: ImageInput, every: int = 1) -> Iterator[StereoPair]:
    """Yield every ``every``-th left/right pair, checking counts and image sizes.

    Parameters
    ----------
    left, right : str, path-like, or sequence of (H, W[, 3]) uint8 arrays
        A glob pattern of image files (sorted by name), one image or video file, or images.
    every : int
        Keep pairs ``0, every, 2 * every, ...`` (sampling a video; 1 keeps all).

    Yields
    ------
    StereoPair

    Raises
    ------
    DataError
        A pattern that matches nothing, a missing or unreadable file, different numbers of left
        and right frames ("left has 13 images, right has 12"), or images of different sizes.
    ConfigError
        ``every`` below 1.
    """
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ConfigError(f"every must be a whole number >= 1, got {every!r}")
    left_stream, right_stream = _open(left, "left"), _open(right, "right")
    n_left, n_right = left_stream.known_count, right_stream.known_count
    if n_left is not None and n_right is not None and n_left != n_right:
        raise DataError(_count_mismatch(left_stream, n_left, right_stream, n_right))
    reference: tuple[tuple[int, int], str] | None = None
    lefts, rights = left_stream.sample(every), right_stream.sample(every)
    count = 0
    while True:
        a, b = next(lefts, None), next(rights, None)
        if a is None or b is None:
            if a is not None or b is not None:
                # Only videos get here: file and array counts were compared up front.
                n_a = count + (a is not None) + sum(1 for _ in lefts)
                n_b = count + (b is not None) + sum(1 for _ in rights)
                raise DataError(_count_mismatch(left_stream, n_a, right_stream, n_b))
            return
        count += 1
        (left_label, left_name, left_image), (right_label, right_name, right_image) = a, b
        if left_image is None or right_image is None:
            continue
        for name, image in ((left_name, left_image), (right_name, right_image)):
            size = (image.shape[1], image.shape[0])
            if reference is None:
                reference = (size, name)
            elif size != reference[0]:
                (w, h), first = reference
                raise DataError(
                    f"image is {size[0]}x{size[1]} but {first} is {w}x{h}; "
                    "both cameras must have one image size",
                    path=name,
                )
        label = left_label if left_label == right_label else f"{left_label}|{right_label}"
        yield StereoPair(label, left_image, right_image, left_name, right_name)


def frame_sets(
    inputs: Sequence[ImageInput], every: int = 1
) -> Iterator[tuple[str, list[np.ndarray]]]:
    """Yield every ``every``-th set of synchronised frames of ``inputs`` (one per camera).

    Each input is what :func:`stereo_pairs` takes for one side; frame ``i`` of every input is one
    moment. Yields ``(label, [grey (H, W) uint8 per camera])``, labels ``"frame 30"`` (videos) or
    the first camera's file name.

    Raises
    ------
    DataError
        As :func:`stereo_pairs`: a pattern matching nothing, a missing or unreadable file, or
        inputs with different numbers of frames (naming the first two that differ).
    ConfigError
        ``every`` below 1.
    """
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ConfigError(f"every must be a whole number >= 1, got {every!r}")
    streams = [_open(source, f"camera {i}") for i, source in enumerate(inputs)]

    def mismatch(a: int, n_a: int, b: int, n_b: int) -> str:
        return (
            f"camera {a} has {n_a} {_noun(streams[a])}, camera {b} has {n_b} "
            f"({streams[a].description} vs {streams[b].description})"
        )

    counts = [s.known_count for s in streams]
    for c, count in enumerate(counts[1:], start=1):
        if counts[0] is not None and count is not None and count != counts[0]:
            raise DataError(mismatch(0, counts[0], c, count))
    samples = [s.sample(every) for s in streams]
    done = 0
    while True:
        items = [next(sample, None) for sample in samples]
        ended = [item is None for item in items]
        if any(ended):
            if not all(ended):
                short = ended.index(True)
                long = ended.index(False)
                n_long = done + 1 + sum(1 for _ in samples[long])
                raise DataError(mismatch(short, done, long, n_long))
            return
        done += 1
        images = [item[2] for item in items if item is not None]
        if len(images) < len(items) or any(image is None for image in images):
            continue
        label = items[0][0] if items[0] is not None else f"frame {done - 1}"
        yield label, [image for image in images if image is not None]
