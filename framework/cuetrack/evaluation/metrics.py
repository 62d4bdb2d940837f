"""Accuracy, coverage and CLEAR-MOT metrics of a single-target 3D track against ground truth.

Two layers:

- plain functions over per-frame arrays, for offline use on tracks.csv / ground truth:
  :func:`position_errors`, :func:`position_error_stats`, :func:`table1_split`,
  :func:`table1_between`, :func:`coverage_stats`, :func:`clear_mot`;
- :class:`cuetrack.interfaces.Metric` classes that accumulate one frame at a time and call those
  functions in :meth:`result`, so both layers give identical numbers.

Conventions (all functions and classes):

- A track is ``(F, 3)`` (or ``(F, 4)``: ``x y z [r]``, only ``x y z`` used) metres, one row per
  frame, frames aligned between estimate and truth.
- A row whose ``x y z`` are all NaN is absent: "no estimate" for a track, "head not present"
  for ground truth (``truth=None`` in :meth:`update` means the same).
- A row that is neither absent nor a usable position (an inf, a NaN beside numbers, or a
  coordinate beyond :data:`ABSURD_M`) is *invalid*: a bug or a unit mistake, never silently
  dropped. An invalid frame is a failed frame: it counts as a ground-truth frame without an
  estimate (the cap in the capped error, not covered, a CLEAR-MOT miss) and is left out of the
  error statistics; :func:`invalid_rows` counts them (``n_invalid`` in metrics.json).
- Nothing raises on degenerate input: a statistic over an empty set is NaN, counts are 0, so a
  track that never starts gives coverage 0, NaN errors and a well-defined MOTA.
- Every value in a result dict is a Python float (counts included), so results serialise
  directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cuetrack.interfaces import Estimate

CM_PER_M = 100.0
MM_PER_M = 1000.0
NAN = float("nan")
#: A coordinate beyond this many metres is no position a camera rig measures: a unit or data error.
ABSURD_M = 1e3

__all__ = [
    "ClearMot",
    "ClearMotParams",
    "Coverage",
    "CoverageParams",
    "PositionError",
    "ABSURD_M",
    "PositionErrorParams",
    "Table1Split",
    "clear_mot",
    "coverage_stats",
    "invalid_rows",
    "position_error_stats",
    "position_errors",
    "present",
    "table1_between",
    "table1_split",
]


# ---------------------------------------------------------------------------------------------
# Array functions


def _track(a: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] not in (3, 4):
        raise ValueError(f"{name} must be (F, 3) or (F, 4), got shape {a.shape}")
    return a[:, :3]


def _pair(est: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    est, truth = _track(est, "estimate track"), _track(truth, "truth track")
    if est.shape[0] != truth.shape[0]:
        raise ValueError(f"tracks differ in length: {est.shape[0]} and {truth.shape[0]} frames")
    return est, truth


def present(track: np.ndarray) -> np.ndarray:
    """``(F,) bool``: rows of a ``(F, 3|4)`` track whose ``x y z`` are all finite."""
    return np.all(np.isfinite(_track(track, "track")), axis=1)


def absent_rows(track: np.ndarray) -> np.ndarray:
    """``(F,) bool``: rows of a ``(F, 3|4)`` track whose ``x y z`` are all NaN (nothing there)."""
    return np.all(np.isnan(_track(track, "track")), axis=1)


def usable_rows(track: np.ndarray) -> np.ndarray:
    """``(F,) bool``: rows whose ``x y z`` are finite and within :data:`ABSURD_M` metres."""
    xyz = _track(track, "track")
    with np.errstate(invalid="ignore"):
        return np.all(np.isfinite(xyz) & (np.abs(xyz) <= ABSURD_M), axis=1)


def invalid_rows(track: np.ndarray) -> np.ndarray:
    """``(F,) bool``: rows that are neither absent nor usable (inf, partial NaN, absurd)."""
    return ~absent_rows(track) & ~usable_rows(track)


def _sanitise(est: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both tracks with every invalid frame made a ground-truth frame without an estimate.

    Where either row is invalid the estimate becomes absent (NaN); an invalid truth row becomes
    a finite placeholder, so the frame still counts as one where the head is present.
    """
    est, truth = _pair(est, truth)
    bad_truth = invalid_rows(truth)
    failed = invalid_rows(est) | bad_truth
    if not failed.any():
        return est, truth
    est, truth = est.copy(), truth.copy()
    est[failed] = np.nan
    truth[bad_truth] = 0.0
    return est, truth


def position_errors(est: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Euclidean 3D error per frame.

    Parameters
    ----------
    est, truth : (F, 3) or (F, 4) float64, metres

    Returns
    -------
    (F,) float64, metres; NaN where either row is absent or invalid (:func:`invalid_rows`).
    """
    est, truth = _sanitise(est, truth)
    both = present(est) & present(truth)
    err = np.full(est.shape[0], np.nan)
    err[both] = np.linalg.norm(est[both] - truth[both], axis=1)
    return err


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if x.size else NAN


def _std(x: np.ndarray) -> float:
    return float(np.std(x)) if x.size else NAN


def position_error_stats(
    est: np.ndarray, truth: np.ndarray, cap_m: float = 0.5
) -> dict[str, float]:
    """Summary of the 3D error, in centimetres.

    ``mean_error_cm``, ``median_error_cm``, ``rmse_cm`` and ``p95_error_cm`` (95th percentile,
    linear interpolation) are over the ground-truth frames that have an estimate
    (``error_frames`` of them). ``capped_error_cm`` is over *every* ground-truth frame, each
    counting ``min(error, cap)`` and ``cap`` where there is no estimate, so a tracker cannot look
    accurate by giving up on hard frames. An invalid frame (:func:`invalid_rows` in either
    track) counts ``cap`` there and is left out of the others.

    Parameters
    ----------
    est, truth : (F, 3|4) float64, metres
    cap_m : float
        The cap, metres (50 cm).

    Returns
    -------
    dict of float
    """
    est, truth = _sanitise(est, truth)
    err = position_errors(est, truth)
    gt = present(truth)
    matched = err[np.isfinite(err)]
    capped = np.where(np.isfinite(err), np.minimum(err, cap_m), cap_m)[gt]
    if matched.size:
        median, p95 = (float(v) for v in np.percentile(matched, [50.0, 95.0]))
        rmse = float(np.sqrt(np.mean(matched**2)))
    else:
        median = p95 = rmse = NAN
    return {
        "mean_error_cm": _mean(matched) * CM_PER_M,
        "median_error_cm": median * CM_PER_M,
        "rmse_cm": rmse * CM_PER_M,
        "p95_error_cm": p95 * CM_PER_M,
        "capped_error_cm": _mean(capped) * CM_PER_M,
        "error_frames": float(matched.size),
    }


def table1_split(est: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """The paper's Table 1 split of the distance between two tracks, in centimetres.

    ``xz``: distance in the X-Z plane ``sqrt(dx^2 + dz^2)`` (depth and sideways); ``y``:
    ``|dy|`` (height; y points down in camera coordinates). Mean and standard deviation (of the
    frames themselves, ``ddof=0``) over the ``table1_frames`` frames where both tracks are
    present. Symmetric in its arguments.

    Parameters
    ----------
    est, truth : (F, 3|4) float64, metres

    Returns
    -------
    dict with ``xz_mean_cm``, ``xz_std_cm``, ``y_mean_cm``, ``y_std_cm``, ``table1_frames``.
    """
    a, b = _sanitise(est, truth)
    both = present(a) & present(b)
    d = a[both] - b[both]
    xz = np.hypot(d[:, 0], d[:, 2])
    y = np.abs(d[:, 1])
    return {
        "xz_mean_cm": _mean(xz) * CM_PER_M,
        "xz_std_cm": _std(xz) * CM_PER_M,
        "y_mean_cm": _mean(y) * CM_PER_M,
        "y_std_cm": _std(y) * CM_PER_M,
        "table1_frames": float(both.sum()),
    }


def table1_between(track_a: np.ndarray, track_b: np.ndarray) -> dict[str, float]:
    """Table 1 as the paper computed it: the distance between two trackers' outputs.

    Same as :func:`table1_split` (over the frames where both trackers have an estimate); the
    paper had no ground truth and compared its particle filter with its bottom-up baseline.
    """
    return table1_split(track_a, track_b)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` of every maximal run of True in a 1-D bool array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def coverage_stats(
    est: np.ndarray, truth: np.ndarray, timestamps: np.ndarray | None = None
) -> dict[str, float]:
    """How much of the time the head is present the tracker reports it, and how fast it (re)starts.

    Ground-truth *segments* are maximal runs of consecutive rows (frames) where the truth is
    present; a gap in the truth (the head out of view) ends a segment. A segment's acquisition
    delay is the time from its first frame to its first frame with an estimate.

    Parameters
    ----------
    est, truth : (F, 3|4) float64, metres, rows in frame order
    timestamps : (F,) float64 seconds, optional
        Frame times; without them the ``*_s`` values are NaN (the ``frames_*`` ones remain).

    Returns
    -------
    dict of float
        ``coverage``: share (0-1) of ground-truth frames with an estimate (NaN if there is no
        ground-truth frame). ``lost_frames``: ground-truth frames without an estimate after the
        track's first estimate (any frame). ``missed_frames``: all ground-truth frames without an
        estimate. ``time_to_acquire_s`` / ``frames_to_acquire``: from the first ground-truth
        frame to the first ground-truth frame with an estimate (in seconds / in ground-truth
        frames), NaN if never. ``mean_reacquire_s``, ``max_reacquire_s``: acquisition delays of
        the segments after the first (NaN if none was acquired). ``truth_segments``,
        ``unacquired_segments``: how many segments, and how many never got an estimate.
    """
    est, truth = _sanitise(est, truth)
    n = est.shape[0]
    if timestamps is None:
        t = np.full(n, np.nan)
    else:
        t = np.asarray(timestamps, dtype=np.float64)
        if t.shape != (n,):
            raise ValueError(f"timestamps must be ({n},), got shape {t.shape}")
    gt, has = present(truth), present(est)
    n_gt = int(gt.sum())
    hit = gt & has
    has_idx = np.flatnonzero(has)
    first_est = int(has_idx[0]) if has_idx.size else n
    lost = gt & ~has & (np.arange(n) > first_est)

    gt_idx, hit_idx = np.flatnonzero(gt), np.flatnonzero(hit)
    if hit_idx.size:
        time_to_acquire = float(t[hit_idx[0]] - t[gt_idx[0]])
        frames_to_acquire = float(np.searchsorted(gt_idx, hit_idx[0]))
    else:
        time_to_acquire = frames_to_acquire = NAN

    segments = _runs(gt)
    delays = []
    for start, stop in segments:  # loop over segments (a handful per sequence), not particles
        first = np.flatnonzero(has[start:stop])
        delays.append(float(t[start + first[0]] - t[start]) if first.size else NAN)
    re = np.array(delays[1:], dtype=np.float64)
    re = re[np.isfinite(re)]
    unacquired = sum(1 for (start, stop) in segments if not has[start:stop].any())
    return {
        "coverage": float(hit.sum()) / n_gt if n_gt else NAN,
        "lost_frames": float(lost.sum()),
        "missed_frames": float((gt & ~has).sum()),
        "time_to_acquire_s": time_to_acquire,
        "frames_to_acquire": frames_to_acquire,
        "mean_reacquire_s": _mean(re),
        "max_reacquire_s": float(re.max()) if re.size else NAN,
        "truth_segments": float(len(segments)),
        "unacquired_segments": float(unacquired),
    }


def clear_mot(est: np.ndarray, truth: np.ndarray, threshold_m: float = 0.5) -> dict[str, float]:
    """CLEAR MOT for one target (CLEAR 2006/2007 3D person tracking convention).

    Per frame: truth and an estimate within ``threshold_m`` (inclusive) is a match; an estimate
    farther away is a miss *and* a false positive; truth without estimate is a miss; an estimate
    without truth is a false positive. With one target and one track there are no identity
    mismatches (reported as 0).

    ``MOTP`` = mean error of the matches, millimetres (NaN with no match);
    ``MOTA`` = 1 - (misses + false positives + mismatches) / ground-truth frames (NaN with no
    ground-truth frame; can be negative).

    Parameters
    ----------
    est, truth : (F, 3|4) float64, metres
    threshold_m : float
        Match threshold, metres (500 mm).

    Returns
    -------
    dict with ``motp_mm``, ``mota``, ``matches``, ``misses``, ``false_positives``,
    ``mismatches``, ``truth_frames``.
    """
    est_, truth_ = _sanitise(est, truth)
    err = position_errors(est_, truth_)
    gt, has = present(truth_), present(est_)
    both = gt & has
    close = both & (err <= threshold_m)  # NaN compares False: only frames with both present
    far = both & ~close
    misses = int((gt & ~has).sum() + far.sum())
    false_pos = int((has & ~gt).sum() + far.sum())
    mismatches = 0
    n_gt = int(gt.sum())
    return {
        "motp_mm": _mean(err[close]) * MM_PER_M,
        "mota": 1.0 - (misses + false_pos + mismatches) / n_gt if n_gt else NAN,
        "matches": float(close.sum()),
        "misses": float(misses),
        "false_positives": float(false_pos),
        "mismatches": float(mismatches),
        "truth_frames": float(n_gt),
    }


# ---------------------------------------------------------------------------------------------
# Metric classes (cuetrack.interfaces.Metric)


class _TrackMetric:
    """Collects one row per :meth:`update`; subclasses summarise the arrays in :meth:`result`.

    ``update`` takes an optional ``timestamp`` keyword (seconds, e.g. ``frame.timestamp``), used
    only by :class:`Coverage`. Rows are summarised in frame-index order; frames never passed to
    ``update`` do not exist for the metric (a segment of ground truth is a run of consecutive
    *updates* with truth).
    """

    name = "track"

    def __init__(self) -> None:
        self._index: list[int] = []
        self._est: list[np.ndarray] = []
        self._truth: list[np.ndarray] = []
        self._time: list[float] = []

    def update(
        self,
        frame_index: int,
        estimate: Estimate | None,
        truth: np.ndarray | None,
        timestamp: float | None = None,
    ) -> None:
        """Record one frame.

        Parameters
        ----------
        frame_index : int
        estimate : Estimate or None
            ``None`` or a NaN position is "no estimate".
        truth : (3,) or (4,) float64 or None
            ``x y z [r]`` metres; ``None`` or NaN where the head is absent.
        timestamp : float, optional
            Frame time in seconds.
        """
        pos = np.full(3, np.nan)
        if estimate is not None:
            pos = np.asarray(estimate.position, dtype=np.float64).reshape(3).copy()
        tru = np.full(3, np.nan)
        if truth is not None:
            tru = np.asarray(truth, dtype=np.float64).reshape(-1)[:3].copy()
        self._index.append(int(frame_index))
        self._est.append(pos)
        self._truth.append(tru)
        self._time.append(NAN if timestamp is None else float(timestamp))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``frame_index (F,) int64, est (F, 3), truth (F, 3), timestamp (F,)`` in frame order."""
        order = np.argsort(np.asarray(self._index, dtype=np.int64), kind="stable")
        idx = np.asarray(self._index, dtype=np.int64).reshape(-1)[order]
        est = np.asarray(self._est, dtype=np.float64).reshape(-1, 3)[order]
        truth = np.asarray(self._truth, dtype=np.float64).reshape(-1, 3)[order]
        time = np.asarray(self._time, dtype=np.float64).reshape(-1)[order]
        return idx, est, truth, time

    def result(self) -> dict[str, float]:  # pragma: no cover - overridden
        raise NotImplementedError


class PositionError(_TrackMetric):
    """3D position error in cm: see :func:`position_error_stats`."""

    name = "position_error"

    def __init__(self, cap_cm: float = 50.0) -> None:
        super().__init__()
        self.cap_cm = float(cap_cm)

    def result(self) -> dict[str, float]:
        _, est, truth, _ = self.arrays()
        return position_error_stats(est, truth, cap_m=self.cap_cm / CM_PER_M)


class Table1Split(_TrackMetric):
    """The paper's Table 1 split (XZ-plane and \\|Y\\| distance) against ground truth."""

    name = "table1"

    def result(self) -> dict[str, float]:
        _, est, truth, _ = self.arrays()
        return table1_split(est, truth)


class Coverage(_TrackMetric):
    """Coverage, lost frames and (re)acquisition times: see :func:`coverage_stats`.

    Frame times come from the ``timestamp`` keyword of :meth:`update` where given, otherwise
    ``frame_index / fps`` if ``fps`` is set; without either the ``*_s`` values are NaN.
    """

    name = "coverage"

    def __init__(self, fps: float | None = None) -> None:
        super().__init__()
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be > 0, got {fps}")
        self.fps = None if fps is None else float(fps)

    def result(self) -> dict[str, float]:
        idx, est, truth, time = self.arrays()
        if self.fps is not None:
            time = np.where(np.isfinite(time), time, idx / self.fps)
        times = time if np.isfinite(time).all() and time.size else None
        return coverage_stats(est, truth, times)


class ClearMot(_TrackMetric):
    """Single-target CLEAR MOT (MOTP in mm, MOTA): see :func:`clear_mot`."""

    name = "clear_mot"

    def __init__(self, threshold_mm: float = 500.0) -> None:
        super().__init__()
        self.threshold_mm = float(threshold_mm)

    def result(self) -> dict[str, float]:
        _, est, truth, _ = self.arrays()
        return clear_mot(est, truth, threshold_m=self.threshold_mm / MM_PER_M)


# ---------------------------------------------------------------------------------------------
# Registry schemas and factories (for the lead's registration in builtin_plugin.py)


@dataclass
class PositionErrorParams:
    cap_cm: float = 50.0


@dataclass
class CoverageParams:
    fps: float | None = None


@dataclass
class ClearMotParams:
    threshold_mm: float = 500.0


def build_position_error(params: PositionErrorParams, context: object) -> PositionError:
    return PositionError(cap_cm=params.cap_cm)


def build_table1(params: object, context: object) -> Table1Split:
    return Table1Split()


def build_coverage(params: CoverageParams, context: object) -> Coverage:
    return Coverage(fps=params.fps)


def build_clear_mot(params: ClearMotParams, context: object) -> ClearMot:
    return ClearMot(threshold_mm=params.threshold_mm)
