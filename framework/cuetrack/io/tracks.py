"""Tracker output: ``tracks.csv``, one row per input frame.

Header ``frame,t,x,y,z,vx,vy,vz,r,state,n_eff`` plus any extra columns; metres in left-camera
coordinates; ``nan`` where a number is missing (before initialisation, after a loss). The reader
also takes files of other tools with just ``frame,t,x,y,z`` and empty cells for missing values.
"""

from __future__ import annotations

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

TRACK_COLUMNS = ("frame", "t", "x", "y", "z", "vx", "vy", "vz", "r", "state", "n_eff")
REQUIRED_COLUMNS = ("frame", "t", "x", "y", "z")
#: Columns that hold text, not numbers.
TEXT_COLUMNS = frozenset({"state"})


class TracksWriter:
    """Write ``tracks.csv`` row by row; every row is flushed, so an interrupted run leaves a
    readable file.

    Use as a context manager::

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
        Refuse (DataError) to replace a file that exists when the writer opens, even one that
        appeared after the caller checked (two runs sharing a run folder).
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
        self.n_rows = 0

    def open(self) -> TracksWriter:
        try:
            self._handle = self.path.open(
                "x" if self.exclusive else "w", newline="", encoding="utf-8"
            )
        except FileExistsError:
            raise DataError("exists; not overwritten", path=self.path) from None
        except OSError as exc:
            raise DataError(f"cannot be written: {exc.strerror}", path=self.path) from None
        self._writer = csv.writer(self._handle, lineterminator="\n")
        self._writer.writerow([*TRACK_COLUMNS, *self.extra_columns])
        self._handle.flush()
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
        self._writer.writerow(cells)
        self._handle.flush()  # type: ignore[union-attr]
        self.n_rows += 1

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None
            self._writer = None

    def __enter__(self) -> TracksWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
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
