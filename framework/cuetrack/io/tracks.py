"""Tracker output: ``tracks.csv``, one row per input frame.

Header ``frame,t,x,y,z,vx,vy,vz,r,state,n_eff`` plus any extra columns; metres in left-camera
coordinates; ``nan`` where a number is missing (before initialisation, after a loss). The reader
also takes files of other tools with just ``frame,t,x,y,z`` and empty cells for missing values.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from cuetrack.errors import DataError
from cuetrack.interfaces import Estimate
from cuetrack.io._csv import format_number, parse_float, parse_int, read_table
from cuetrack.io.atomic import commit, discard, partial_file, write_error

TRACK_COLUMNS = ("frame", "t", "x", "y", "z", "vx", "vy", "vz", "r", "state", "n_eff")
REQUIRED_COLUMNS = ("frame", "t", "x", "y", "z")
#: Columns that hold text, not numbers.
TEXT_COLUMNS = frozenset({"state"})


class TracksWriter:
    """Write ``tracks.csv`` row by row, beside the target under a temporary name, and rename it
    into place when the run is complete.

    Rows go to ``<name>.partial-XXXXXXXX`` (:mod:`cuetrack.io.atomic`), every row flushed;
    :meth:`commit` renames that file to ``path``. So an earlier file at ``path`` is replaced
    only by a complete one: a run killed or interrupted leaves it as it was, and the rows so far
    under the ``.partial-`` name (:attr:`partial_path`).

    Use as a context manager (a block that ends normally commits)::

        with TracksWriter(out / "tracks.csv", extra_columns=["likelihood"]) as tracks:
            for frame in source:
                tracks.write(frame.index, frame.timestamp, tracker.step(frame))

    Parameters
    ----------
    path : path-like
        The file (created or replaced).
    extra_columns : sequence of str
        Columns after the standard ones, filled from ``Estimate.extra[name]`` (``nan`` if absent).
    exclusive : bool
        Refuse (DataError) to replace a file that exists when the writer commits, even one that
        appeared after the caller checked (two runs sharing a run folder).

    Attributes
    ----------
    partial_path : Path or None
        The temporary file while rows are written (and after :meth:`close` without commit).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        extra_columns: Sequence[str] = (),
        *,
        exclusive: bool = False,
    ) -> None:
        self.path = Path(path)
        self.exclusive = bool(exclusive)
        self.extra_columns = tuple(str(c) for c in extra_columns)
        clash = [c for c in self.extra_columns if c in TRACK_COLUMNS]
        if clash or len(set(self.extra_columns)) != len(self.extra_columns):
            raise ValueError(f"extra columns repeat a column: {list(self.extra_columns)}")
        self._handle: IO[str] | None = None
        self._writer: Any = None  # a csv.writer
        self.partial_path: Path | None = None
        self.n_rows = 0

    def open(self) -> TracksWriter:
        if self.exclusive and self.path.exists():
            raise DataError("exists; not overwritten", path=self.path)
        self.partial_path = partial_file(self.path)
        try:
            self._handle = self.partial_path.open("w", newline="", encoding="utf-8")
            self._writer = csv.writer(self._handle, lineterminator="\n")
            self._writer.writerow([*TRACK_COLUMNS, *self.extra_columns])
            self._handle.flush()
        except OSError as exc:
            self.close()
            raise write_error(exc, self.path) from None
        return self

    def write(self, frame_index: int, timestamp: float, estimate: Estimate) -> None:
        """Append the row of one frame."""
        if self._writer is None or self._handle is None:
            self.open()
        position = np.asarray(estimate.position, dtype=np.float64).reshape(3)
        velocity = np.asarray(estimate.velocity, dtype=np.float64).reshape(3)
        numbers = [timestamp, *position, *velocity, estimate.radius]
        cells = [str(int(frame_index)), *(format_number(v) for v in numbers)]
        cells += [str(estimate.state), format_number(estimate.n_eff)]
        cells += [format_number(estimate.extra.get(c, math.nan)) for c in self.extra_columns]
        try:
            self._writer.writerow(cells)
            self._handle.flush()  # type: ignore[union-attr]
        except OSError as exc:
            raise write_error(exc, self.path) from None
        self.n_rows += 1

    def commit(self) -> Path:
        """Finish the file (the header alone if no row was written) and rename it to ``path``."""
        if self._handle is None:
            self.open()
        assert self._handle is not None and self.partial_path is not None
        try:
            self._handle.flush()
            os.fsync(self._handle.fileno())
            self._handle.close()
        except OSError as exc:
            raise write_error(exc, self.path) from None
        finally:
            self._handle = None
            self._writer = None
        try:
            commit(self.partial_path, self.path, overwrite=not self.exclusive)
        except DataError:
            discard(self.partial_path)
            self.partial_path = None
            raise
        self.partial_path = None
        return self.path

    def close(self) -> None:
        """Close without committing: the rows so far stay in :attr:`partial_path` (a file
        without rows is removed). Nothing to do after :meth:`commit`."""
        if self._handle is not None:
            with contextlib.suppress(OSError):
                self._handle.close()
            self._handle = None
            self._writer = None
        if self.partial_path is not None and self.n_rows == 0:
            discard(self.partial_path)
            self.partial_path = None

    def __enter__(self) -> TracksWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.close()


def read_tracks(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a ``tracks.csv``.

    Returns
    -------
    dict of column -> (F,) array
        ``frame`` int64; ``state`` str; every other column float64 (empty cell or ``nan`` = NaN);
        an extra column that is not numeric is returned as str. Columns keep the header's order.

    Raises
    ------
    DataError
        Missing/empty file, no ``frame,t,x,y,z`` columns, a non-integer frame, a malformed number
        in a standard numeric column; naming the file and line.
    """
    path = Path(path)
    header, rows = read_table(path, required=REQUIRED_COLUMNS)
    columns: dict[str, np.ndarray] = {}
    for name in header:
        cells = [(line, row[name]) for line, row in rows]
        if name == "frame":
            columns[name] = np.array(
                [parse_int(c, path, line, name) for line, c in cells], dtype=np.int64
            )
        elif name in TEXT_COLUMNS:
            columns[name] = np.array([c for _, c in cells], dtype=str)
        elif name in TRACK_COLUMNS:
            columns[name] = np.array(
                [_number(c, path, line, name) for line, c in cells], dtype=np.float64
            )
        else:
            try:
                columns[name] = np.array(
                    [math.nan if c == "" else float(c) for _, c in cells], dtype=np.float64
                )
            except ValueError:
                columns[name] = np.array([c for _, c in cells], dtype=str)
    return columns


def _number(cell: str, path: Path, line: int, column: str) -> float:
    # Infinity is a malformed estimate, but NaN / empty is "no estimate".
    return parse_float(cell, path, line, column, allow_missing=True)
