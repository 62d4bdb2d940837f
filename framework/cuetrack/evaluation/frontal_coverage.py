"""Coverage where a face detector must see the person: frontal faces, large enough, in both views.

A detect-and-triangulate tracker should have an estimate in (nearly) every frame where the face
is turned towards both cameras and at least ``min_width`` pixels wide in both. This module finds
those frames of a simulated sequence and measures a track on them:

- ``visibility.csv`` with the columns ``frontal_left, frontal_right, face_width_left,
  face_width_right`` (the simulator's scene families) is used as it is;
- older sequences have ``visible_left, visible_right`` (share of the head's pixels visible) and
  ``facing`` (cosine of the angle between the head's facing direction and the direction to the
  left camera) only: a frame is then frontal where ``facing >= cos(max_angle)`` and at least
  ``min_visible`` of the head is visible in both images (the facing towards the right camera is
  taken to be the left's: a 20 cm baseline at 2 m differs by 6 degrees), and the face width is
  the projected head diameter ``2 f r / z`` from ``groundtruth.csv`` (a face box is about a head
  wide: ``FaceSearchConfig.radius_from_faces``).

Run it on run folders of ``cuetrack-eval`` (each holds ``metrics.json`` with the sequence's path
and ``tracks.csv``)::

    python -m cuetrack.evaluation.frontal_coverage SWEEP_DIR [--min-width 30] [--csv out.csv]

prints one row per run: frontal frames, the share of them with an estimate, the mean error there
and over every frame with an estimate.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cuetrack.errors import CuetrackError, DataError
from cuetrack.io._csv import atomic_write_text, parse_float, read_table

VISIBILITY_FILE = "visibility.csv"
GROUNDTRUTH_FILE = "groundtruth.csv"


@dataclass(frozen=True)
class FrontalFrames:
    """Per-frame view conditions of a sequence.

    Attributes
    ----------
    frontal : (C, F) bool
        The face is turned towards camera c (and visible enough) in frame f.
    face_width : (C, F) float64
        Face width in pixels (0 out of view).
    derived : bool
        True when computed from ``facing`` and the ground truth (old ``visibility.csv``).
    """

    frontal: np.ndarray
    face_width: np.ndarray
    derived: bool

    def mask(self, min_width: float) -> np.ndarray:
        """``(F,) bool``: frontal and at least ``min_width`` pixels wide in every camera."""
        return np.all(self.frontal & (self.face_width >= min_width), axis=0)


def _column(rows: list, name: str, path: Path) -> np.ndarray:
    return np.array([parse_float(row[name], path, line, name) for line, row in rows])


def frontal_frames(
    sequence_dir: str | os.PathLike[str], max_angle_deg: float = 30.0, min_visible: float = 0.5
) -> FrontalFrames:
    """Which frames of a simulated sequence show the face frontally, and how wide.

    Parameters
    ----------
    sequence_dir : path-like
        A sequence folder with ``visibility.csv`` (written by the simulator).
    max_angle_deg, min_visible : float
        Used only for sequences without ``frontal_left``/``frontal_right`` (module docstring).

    Raises
    ------
    DataError
        No ``visibility.csv`` (a real recording: no ground truth of the face's pose), or a
        malformed one.
    """
    folder = Path(sequence_dir)
    path = folder / VISIBILITY_FILE
    if not path.is_file():
        raise DataError(
            f"no {VISIBILITY_FILE}: frontal frames are known only for simulated sequences",
            path=folder,
        )
    header, rows = read_table(path, required=("frame",))
    if not rows:
        raise DataError("has a header but no rows", path=path)
    new_columns = ("frontal_left", "frontal_right", "face_width_left", "face_width_right")
    if all(c in header for c in new_columns):
        frontal = np.stack([_column(rows, f"frontal_{s}", path) > 0.5 for s in ("left", "right")])
        width = np.stack([_column(rows, f"face_width_{s}", path) for s in ("left", "right")])
        return FrontalFrames(frontal, width, derived=False)
    for name in ("visible_left", "visible_right", "facing"):
        if name not in header:
            raise DataError(f"missing column '{name}' (and no frontal_left/right)", path=path)
    visible = np.stack([_column(rows, f"visible_{s}", path) for s in ("left", "right")])
    facing = _column(rows, "facing", path)
    frontal = (visible >= min_visible) & (facing >= math.cos(math.radians(max_angle_deg)))
    width = projected_head_widths(folder, len(rows)) * (visible > 0)
    return FrontalFrames(frontal, width, derived=True)


def projected_head_widths(sequence_dir: Path, n_frames: int) -> np.ndarray:
    """``(C, F)`` projected head diameter ``2 f r / z`` in pixels per camera (NaN behind it)."""
    from cuetrack.io.calibration import read_calibration
    from cuetrack.io.groundtruth import read_groundtruth

    rig = read_calibration(sequence_dir / "calibration.yml")
    truth = read_groundtruth(sequence_dir / GROUNDTRUTH_FILE)
    positions = truth_by_frame(truth, n_frames)
    radius = np.full(n_frames, np.nan)
    inside = truth.frames < n_frames
    radius[truth.frames[inside]] = truth.r[inside]
    _, radii, _ = rig.project(np.nan_to_num(positions, nan=0.0), np.nan_to_num(radius, nan=0.0))
    radii[:, ~np.all(np.isfinite(positions), axis=1)] = np.nan
    return 2.0 * np.nan_to_num(radii, nan=0.0)


def truth_by_frame(truth: object, n_frames: int) -> np.ndarray:
    """``(n_frames, 3)`` ground-truth positions indexed by frame number (NaN where absent)."""
    out = np.full((n_frames, 3), np.nan)
    frames = truth.frames  # type: ignore[attr-defined]
    inside = frames < n_frames
    out[frames[inside]] = truth.xyz[inside]  # type: ignore[attr-defined]
    return out


def frontal_coverage(
    positions: np.ndarray, truth: np.ndarray, frames: FrontalFrames, min_width: float = 30.0
) -> dict[str, float]:
    """Coverage and error of a track on the frontal frames.

    Parameters
    ----------
    positions : (F, 3) float64
        The track (NaN rows: no estimate).
    truth : (F, 3) float64
        Ground-truth head centres.
    frames : FrontalFrames
    min_width : float
        Smallest face width (pixels) in both views.

    Returns
    -------
    dict with ``frontal_frames`` (count), ``frontal_coverage`` (share of them with an
    estimate), ``frontal_mean_error_cm``, ``mean_error_cm`` (every frame with an estimate) and
    ``coverage`` (share of all frames with an estimate).
    """
    positions = np.asarray(positions, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.float64)
    n = min(positions.shape[0], truth.shape[0], frames.frontal.shape[1])
    positions, truth = positions[:n], truth[:n]
    mask = frames.mask(min_width)[:n]
    has = np.all(np.isfinite(positions), axis=1)
    error = np.linalg.norm(positions - truth, axis=1) * 100.0

    def mean(sel: np.ndarray) -> float:
        return float(np.mean(error[sel])) if np.any(sel) else float("nan")

    return {
        "frontal_frames": float(mask.sum()),
        "frontal_coverage": float(np.mean(has[mask])) if mask.any() else float("nan"),
        "frontal_mean_error_cm": mean(mask & has),
        "mean_error_cm": mean(has),
        "coverage": float(np.mean(has)) if n else float("nan"),
    }


def run_folder_coverage(run_dir: Path, min_width: float = 30.0) -> dict[str, object]:
    """:func:`frontal_coverage` of one ``cuetrack-eval`` run folder, with its identity keys."""
    from cuetrack.io.groundtruth import read_groundtruth
    from cuetrack.io.tracks import read_tracks

    metrics_path = run_dir / "metrics.json"
    try:
        metrics = json.loads(metrics_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise DataError(f"cannot be read as JSON: {exc}", path=metrics_path) from None
    sequence = metrics.get("sequence_path")
    if not sequence:
        raise DataError("has no sequence_path", path=metrics_path)
    sequence_dir = Path(sequence)
    tracks = read_tracks(run_dir / "tracks.csv")
    frames = frontal_frames(sequence_dir)
    n = frames.frontal.shape[1]
    positions = np.full((n, 3), np.nan)
    index = tracks["frame"].astype(np.int64)
    inside = (index >= 0) & (index < n)
    positions[index[inside]] = np.stack([tracks["x"], tracks["y"], tracks["z"]], axis=1)[inside]
    truth = truth_by_frame(read_groundtruth(sequence_dir / GROUNDTRUTH_FILE), n)
    result = frontal_coverage(positions, truth, frames, min_width)
    return {
        "sequence": metrics.get("sequence"),
        "scene_seed": metrics.get("scene_seed"),
        "tracker": metrics.get("tracker"),
        "fps": metrics.get("fps"),
        **result,
    }


def find_run_folders(roots: list[Path]) -> list[Path]:
    """Every folder under ``roots`` (or a root itself) holding ``metrics.json`` and ``tracks.csv``."""
    found: set[Path] = set()
    for root in roots:
        if not root.exists():
            raise DataError("not found", path=root)
        candidates = [root] if (root / "metrics.json").is_file() else []
        candidates += [p.parent for p in root.rglob("metrics.json")]
        found.update(c for c in candidates if (c / "tracks.csv").is_file())
    return sorted(found)


COLUMNS = (
    "sequence", "scene_seed", "tracker", "frontal_frames", "frontal_coverage",
    "frontal_mean_error_cm", "mean_error_cm", "coverage", "fps",
)  # fmt: skip


def format_table(rows: list[dict[str, object]]) -> str:
    """A markdown table of :func:`run_folder_coverage` rows (coverage in %)."""

    def cell(key: str, value: object) -> str:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return "n/a"
        if key in ("frontal_coverage", "coverage"):
            return f"{100 * float(value):.1f}"  # type: ignore[arg-type]
        if key in ("frontal_mean_error_cm", "mean_error_cm", "fps"):
            return f"{float(value):.1f}"  # type: ignore[arg-type]
        if key == "frontal_frames":
            return str(int(value))  # type: ignore[call-overload]
        return str(value)

    titles = (
        "sequence", "scene seed", "tracker", "frontal frames", "estimate on frontal (%)",
        "mean error on frontal (cm)", "mean error (cm)", "coverage (%)", "frames/s",
    )  # fmt: skip
    lines = ["| " + " | ".join(titles) + " |", "|" + "---|" * len(titles)]
    for row in rows:
        lines.append("| " + " | ".join(cell(k, row.get(k)) for k in COLUMNS) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cuetrack.evaluation.frontal_coverage",
        description="coverage of cuetrack-eval runs on the frames with a frontal face in both views",
    )
    parser.add_argument("runs", type=Path, nargs="+", help="run or sweep folders of cuetrack-eval")
    parser.add_argument("--min-width", type=float, default=30.0, help="face width, pixels")
    parser.add_argument("--csv", type=Path, help="also write the rows to this CSV file")
    args = parser.parse_args(argv)
    try:
        rows = [run_folder_coverage(r, args.min_width) for r in find_run_folders(args.runs)]
        if not rows:
            raise DataError(
                "no run folders (metrics.json and tracks.csv) under it", path=args.runs[0]
            )
        rows.sort(key=lambda r: (str(r["sequence"]), str(r["scene_seed"]), str(r["tracker"])))
        print(format_table(rows))
        if args.csv is not None:
            text = ",".join(COLUMNS) + "\n"
            text += "".join(",".join(str(r.get(k)) for k in COLUMNS) + "\n" for r in rows)
            atomic_write_text(args.csv, text)
    except CuetrackError as exc:
        print(f"cuetrack: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
