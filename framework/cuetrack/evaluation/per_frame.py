"""Per-frame data of a finished job for plots and tracker-vs-tracker tables.

A job's track is its ``tracks.csv``; its ground truth is the ``groundtruth.csv`` of the sequence
folder named in its metrics.json (``sequence_path``), when that folder still exists.

Where the head cannot be seen: frames without a ground-truth row (the head does not exist) are
*absent*. Visibility is optional: ``visible*`` columns in groundtruth.csv or in a sidecar
``visibility.csv`` (the simulator writes ``visible_left,visible_right``: the fraction of the
head's pixels visible in each camera; 0/1 flags work the same). The head is hidden in a camera
when its value is below :data:`HIDDEN_BELOW`; a frame is *hidden* when the head is hidden in every
camera and *partly hidden* when in some but not all. Without visibility, only absent frames are
known.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cuetrack.errors import CuetrackError
from cuetrack.evaluation.metrics import position_errors
from cuetrack.io.groundtruth import GROUNDTRUTH_FILE, GroundTruth, read_groundtruth

log = logging.getLogger(__name__)

VISIBILITY_FILE = "visibility.csv"
#: A camera sees less than this fraction of the head: it is hidden there.
HIDDEN_BELOW = 0.25


@dataclass(frozen=True)
class JobFrames:
    """One job's per-frame arrays, aligned on its track's frames.

    Attributes
    ----------
    frames : (F,) int64
    t : (F,) float64 seconds
    xyz : (F, 3) float64, NaN where there is no estimate
    truth : (F, 3) float64 or None (NaN where the head is absent)
    hidden : (F,) bool or None
        The head is hidden in every camera (None: the sequence says nothing about visibility).
    partly_hidden : (F,) bool or None
        Hidden in some cameras but not all.
    """

    frames: np.ndarray
    t: np.ndarray
    xyz: np.ndarray
    truth: np.ndarray | None = None
    hidden: np.ndarray | None = None
    partly_hidden: np.ndarray | None = None

    @property
    def absent(self) -> np.ndarray | None:
        """``(F,) bool``: no ground-truth row (None without ground truth)."""
        if self.truth is None:
            return None
        return ~np.all(np.isfinite(self.truth), axis=1)

    def errors_cm(self) -> np.ndarray | None:
        """``(F,)`` 3D error in cm (NaN: no estimate or no truth), None without ground truth."""
        if self.truth is None:
            return None
        return position_errors(self.xyz, self.truth) * 100.0


def parse_flag(cell: str) -> float:
    """A visibility cell as a number: ``true``/``yes`` 1, ``false``/``no`` 0, empty or bad NaN."""
    text = cell.strip().lower()
    if text in ("", "nan"):
        return math.nan
    if text in ("true", "yes"):
        return 1.0
    if text in ("false", "no"):
        return 0.0
    try:
        return float(text)
    except ValueError:
        return math.nan


def read_visibility(folder: Path) -> dict[int, tuple[float, ...]] | None:
    """``{frame: visible fraction per camera}`` from ``visible*`` columns, or None if none.

    groundtruth.csv is looked at first, then ``visibility.csv``; empty or unparsable cells are
    left out of a frame's tuple (a frame with no known value is left out).
    """
    for name in (GROUNDTRUTH_FILE, VISIBILITY_FILE):
        path = folder / name
        if not path.is_file():
            continue
        with path.open(newline="", encoding="utf-8-sig") as handle:
            reader = csv.DictReader(handle)
            fields = [c.strip() for c in (reader.fieldnames or []) if c]
            columns = [
                c for c in (reader.fieldnames or []) if c and c.strip().startswith("visible")
            ]
            if not columns or "frame" not in fields:
                continue
            out: dict[int, tuple[float, ...]] = {}
            for row in reader:
                try:
                    frame = int(row["frame"])
                except (TypeError, ValueError):
                    continue
                known = tuple(
                    f for f in (parse_flag(row.get(c) or "") for c in columns) if not math.isnan(f)
                )
                if known:
                    out[frame] = known
            if out:
                return out
    return None


def hidden_masks(
    frames: np.ndarray, visibility: dict[int, tuple[float, ...]], present: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``hidden, partly_hidden`` ``(F,) bool`` of ``frames`` where the head is ``present``."""
    hidden = np.zeros(len(frames), dtype=bool)
    partly = np.zeros(len(frames), dtype=bool)
    for i, f in enumerate(frames):
        values = visibility.get(int(f))
        if not values:
            continue
        blocked = [v < HIDDEN_BELOW for v in values]
        hidden[i] = all(blocked)
        partly[i] = any(blocked) and not all(blocked)
    return hidden & present, partly & present


def load_truth(values: dict[str, Any]) -> tuple[GroundTruth | None, dict[int, bool] | None]:
    """Ground truth and visibility of a job's sequence (None where unavailable)."""
    where = values.get("sequence_path")
    if not where:
        return None, None
    folder = Path(str(where))
    path = folder / GROUNDTRUTH_FILE
    if not path.is_file():
        return None, None
    try:
        truth = read_groundtruth(path)
    except CuetrackError as exc:
        log.warning("%s", exc)
        return None, None
    return truth, read_visibility(folder)  # type: ignore[return-value]


def job_frames(
    folder: Path, values: dict[str, Any], tracks_file: str = "tracks.csv"
) -> JobFrames | None:
    """The per-frame data of the job in ``folder`` (None if it has no readable tracks.csv)."""
    from cuetrack.io.tracks import read_tracks

    path = folder / tracks_file
    if not path.is_file():
        return None
    try:
        cols = read_tracks(path)
    except CuetrackError as exc:
        log.warning("%s", exc)
        return None
    frames = cols["frame"]
    xyz = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
    truth, visible = load_truth(values) if values.get("has_groundtruth") else (None, None)
    aligned = None
    hidden = partly = None
    if truth is not None:
        aligned = np.full((len(frames), 3), np.nan)
        for i, f in enumerate(frames):
            row = truth.at(int(f))
            if row is not None:
                aligned[i] = row[:3]
    if visible is not None:
        present = (
            np.all(np.isfinite(aligned), axis=1)
            if aligned is not None
            else np.ones(len(frames), bool)
        )
        hidden, partly = hidden_masks(frames, visible, present)  # type: ignore[arg-type]
    return JobFrames(frames, cols["t"], xyz, aligned, hidden, partly)


def align(a: JobFrames, b: JobFrames) -> tuple[np.ndarray, np.ndarray]:
    """The positions ``(K, 3), (K, 3)`` of two jobs on the frames both tracks have."""
    common, ia, ib = np.intersect1d(a.frames, b.frames, return_indices=True)
    return a.xyz[ia], b.xyz[ib]
