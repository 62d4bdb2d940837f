"""``record=DIR``: save what a source delivers as a sequence folder, while it is being tracked.

The recording is a normal sequence folder (``calibration.yml``, ``left/``, ``right/``,
``sequence.yml``, ``timestamps.csv`` with times relative to the first frame), so a live session
can be replayed and evaluated with ``sequence=DIR``. It is closed, and readable, however the
session ends: the end of the videos, a camera failing, an error or Ctrl-C.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from cuetrack.errors import DataError
from cuetrack.interfaces import Frame, Source
from cuetrack.io.sequence_writer import SequenceWriter

log = logging.getLogger(__name__)

#: Frame rate written to sequence.yml when the source has none.
DEFAULT_FPS = 30.0
# Fast PNG: the writer encodes in worker threads, but a live tracker should not wait for zlib.
_PNG_COMPRESSION = 1


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """Hold back Ctrl-C until the block is done, then raise KeyboardInterrupt.

    A frame's images and its timestamp are written in one ``SequenceWriter.write``; an
    interrupt half-way would leave more images than timestamps (a folder that does not read
    back). Only Python's default SIGINT handler in the main thread is replaced; elsewhere the
    block runs as it is.
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    received: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        if received:
            raise KeyboardInterrupt


class RecordingSource:
    """Wrap ``source`` so that every frame it yields is also written to the folder ``path``.

    Attributes of the wrapped source (``rig``, ``fps``, ``dropped_frames``, ``groundtruth``,
    ...) are those of this one.

    Parameters
    ----------
    source : Source
        Two cameras (the sequence-folder format holds left and right).
    path : path-like
        Folder to write; refused (one-line DataError, before anything is written) if it exists
        and is not empty, unless ``overwrite``.
    overwrite : bool
    max_frames : int, optional
        Stop after this many frames, so that a run limited by ``max_frames`` records exactly
        the frames it tracked.

    Attributes
    ----------
    path : Path
    recorded_frames : int
        Frames written by the current (or last) iteration.
    """

    def __init__(
        self,
        source: Source,
        path: str | os.PathLike[str],
        *,
        overwrite: bool = False,
        max_frames: int | None = None,
    ) -> None:
        self.source = source
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise DataError("record: exists and is not a folder", path=self.path)
        if self.path.is_dir() and any(self.path.iterdir()) and not overwrite:
            raise DataError(
                "record: folder exists and is not empty; choose another record= or pass "
                "overwrite=true",
                path=self.path,
            )
        if source.rig.n_cameras != 2:
            raise DataError(
                f"record: a sequence folder holds two cameras, the source has {source.rig.n_cameras}",
                path=self.path,
            )
        self.overwrite = bool(overwrite)
        self.max_frames = None if max_frames is None else int(max_frames)
        self.rig = source.rig
        self.name = source.name
        self.recorded_frames = 0

    def __getattr__(self, name: str) -> Any:
        # Only called for attributes this wrapper lacks: forward to the wrapped source. Not
        # dunders: hasattr(wrapper, "__len__") must not claim what len(wrapper) cannot do.
        if name == "source" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.source, name)

    def __repr__(self) -> str:
        return f"RecordingSource({self.source!r}, {str(self.path)!r})"

    def __iter__(self) -> Iterator[Frame]:
        self.recorded_frames = 0
        writer: SequenceWriter | None = None
        start = 0.0
        delivered = 0
        try:
            for frame in self.source:
                if self.max_frames is not None and delivered >= self.max_frames:
                    return
                delivered += 1
                if any(image is None for image in frame.images):
                    log.warning("record: frame %d lacks an image; not recorded", frame.index)
                    yield frame
                    continue
                if writer is None:  # created with the first frame: no empty sequence folders
                    writer = self._writer()
                    start = frame.timestamp
                with sigint_deferred():
                    writer.write(writer.n_frames, frame.images, frame.timestamp - start)  # type: ignore[arg-type]
                self.recorded_frames += 1
                yield frame
        finally:
            if writer is not None:
                with sigint_deferred():
                    writer.close()

    def _writer(self) -> SequenceWriter:
        fps = getattr(self.source, "fps", None) or DEFAULT_FPS
        return SequenceWriter(
            self.path,
            self.rig,
            float(fps),
            name=self.name,
            description=f"recorded by cuetrack-track from {self.name}",
            overwrite=self.overwrite,
            png_compression=_PNG_COMPRESSION,
        )
