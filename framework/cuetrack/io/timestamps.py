"""Frame times of a sequence: ``timestamps.csv`` (header ``frame,t``), else ``t = frame / fps``.

``timestamps.csv`` has one row per frame, in order, ``frame`` = 0, 1, 2, ... and ``t`` in seconds,
strictly increasing (the tracker's ``dt`` comes from it and must be positive).
"""

from __future__ import annotations

import io
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cuetrack.errors import DataError, SequenceWarning
from cuetrack.io._csv import atomic_write_text, format_number, parse_float, parse_int, read_table

TIMESTAMPS_FILE = "timestamps.csv"


def read_timestamps(path: str | os.PathLike[str]) -> np.ndarray:
    """Read ``timestamps.csv``.

    Returns
    -------
    (F,) float64
        ``t[k]`` is the time of frame ``k`` in seconds.

    Raises
    ------
    DataError
        Missing/empty file or column, a row out of order, a duplicate frame, a non-finite time, or
        a time not after the previous frame's: naming the file and the first offending line.
    """
    path = Path(path)
    _, rows = read_table(path, required=("frame", "t"))
    if not rows:
        raise DataError("has a header but no rows", path=path)
    times = np.empty(len(rows))
    seen: dict[int, int] = {}
    for k, (line, row) in enumerate(rows):
        frame = parse_int(row["frame"], path, line, "frame")
        if frame in seen:
            raise DataError(
                f"line {line}: duplicate frame {frame} (first on line {seen[frame]})", path=path
            )
        seen[frame] = line
        if frame != k:
            raise DataError(
                f"line {line}: expected frame {k}, got {frame} (one row per frame, in order, "
                f"from 0)",
                path=path,
            )
        times[k] = parse_float(row["t"], path, line, "t")
        if k > 0 and times[k] <= times[k - 1]:
            kind = "duplicate" if times[k] == times[k - 1] else "non-monotonic"
            raise DataError(
                f"line {line} (frame {k}): {kind} timestamp t={row['t']}, not after "
                f"t={format_number(times[k - 1])} of frame {k - 1}",
                path=path,
            )
    check_frame_rate(times, path)
    return times


#: Frame rates (frames per second) of real recordings; outside, a warning names the likely unit.
FPS_PLAUSIBLE = (1.0, 500.0)
#: Outside these rates the times cannot be seconds (milliseconds give 0.03 fps at 30 fps).
FPS_POSSIBLE = (0.1, 5000.0)


def check_frame_rate(times: Sequence[float] | np.ndarray, path: str | os.PathLike[str]) -> None:
    """Check the median step of ``times`` (seconds) against plausible frame rates.

    Below 0.1 fps (a median step over 10 s) or above 5000 fps the times cannot be seconds:
    DataError ("milliseconds?"). Between that and 1-500 fps (a time-lapse, a high-speed camera)
    the data may still be right: a :class:`~cuetrack.errors.SequenceWarning`.
    """
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    if times.size < 2:
        return
    step = float(np.median(np.diff(times)))
    if not step > 0:
        return  # the order checks report it
    fps = 1.0 / step
    if FPS_PLAUSIBLE[0] <= fps <= FPS_PLAUSIBLE[1]:
        return
    slow = fps < FPS_PLAUSIBLE[0]
    hint = (
        "are the times in milliseconds? t must be in seconds"
        if slow
        else "are the times in minutes or hours? t must be in seconds"
    )
    text = (
        f"median step between frames is {step:.4g} s ({fps:.3g} fps, "
        f"{'below' if slow else 'above'} {FPS_PLAUSIBLE[0 if slow else 1]:g} fps): {hint}"
    )
    if not FPS_POSSIBLE[0] <= fps <= FPS_POSSIBLE[1]:
        raise DataError(text, path=path)
    warnings.warn(f"{path}: {text}", SequenceWarning, stacklevel=3)


def check_timestamps(times: Sequence[float] | np.ndarray, path: str | os.PathLike[str]) -> None:
    """Raise DataError (naming ``path`` and the first bad frame) unless ``times`` is finite and
    strictly increasing."""
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    finite = np.isfinite(times)
    if not np.all(finite):
        k = int(np.argmin(finite))
        raise DataError(f"frame {k}: timestamp {times[k]} is not finite", path=path)
    steps = np.diff(times)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise DataError(
            f"frame {k}: timestamp {format_number(times[k])} is not after "
            f"{format_number(times[k - 1])} of frame {k - 1}",
            path=path,
        )
    check_frame_rate(times, path)


def timestamps_csv(times: Sequence[float] | np.ndarray) -> str:
    """The text of a ``timestamps.csv`` for frames ``0 .. len(times) - 1``."""
    out = io.StringIO()
    out.write("frame,t\n")
    for k, t in enumerate(np.asarray(times, dtype=np.float64).reshape(-1)):
        out.write(f"{k},{format_number(t)}\n")
    return out.getvalue()


def write_timestamps(path: str | os.PathLike[str], times: Sequence[float] | np.ndarray) -> None:
    """Write ``timestamps.csv`` atomically; ``times`` must be finite and strictly increasing."""
    check_timestamps(times, path)
    atomic_write_text(path, timestamps_csv(times))


def frame_times(n_frames: int, fps: float) -> np.ndarray:
    """``(F,) float64`` ``t = frame / fps`` (sequences without ``timestamps.csv``)."""
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    return np.arange(n_frames, dtype=np.float64) / float(fps)
