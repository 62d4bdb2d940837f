"""What a user of a track needs to trust it: start delay, false tracks, re-acquisition, visibility.

Per-job metrics beside the error statistics of :mod:`cuetrack.evaluation.metrics` (same
conventions: ``(F, 3)`` metres, all-NaN rows absent, :func:`~cuetrack.evaluation.metrics.invalid_rows`
failed), computed from a job's frames, its ``tracks.csv`` ``state`` column, its ground truth and
the sequence's optional ``visibility.csv``:

``visible_coverage``
    Share of the frames where the head is visible in both views (``visible_*`` columns, each at
    least :data:`~cuetrack.evaluation.per_frame.HIDDEN_BELOW`) that have a usable estimate.
``frontal_coverage``
    The same over the frames where the face is frontal (``frontal_left``, ``frontal_right``) and
    at least :data:`FRONTAL_MIN_WIDTH_PX` wide (``face_width_*``) in both views (NaN without
    those columns).
``start_delay_s``
    From the first frame where the face is frontal in both views (else visible in both views,
    else the first ground-truth frame, else the first frame: ``start_reference`` says which) to
    the first usable estimate; 0 if the track started earlier. A track that never starts counts
    the rest of the sequence (a lower bound) and ``never_started`` is 1.
``false_track_s``, ``false_track_share``
    Time where the tracker's state is ``tracking`` (any estimate, when tracks.csv has no state)
    while its estimate is more than :data:`FALSE_TRACK_M` from the head, invalid, or given where
    there is no head; share of the time in state ``tracking``.
``reacquire_delay_mean_s``, ``reacquire_delay_max_s``
    After the head was hidden in every view or absent and is visible in both again (a
    ``reacquire_events`` event), the time until the estimate is within :data:`FALSE_TRACK_M`
    again. An event never re-acquired before the next one (``reacquire_failed``) counts its
    whole window, a lower bound.
``n_invalid``
    Failed frames: an invalid estimate or ground truth (``invalid_truth_frames``,
    ``invalid_estimate_frames``).

A frame lasts until the next frame's time (the last one the median frame interval).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cuetrack.evaluation.metrics import (
    ABSURD_M,
    CM_PER_M,
    absent_rows,
    invalid_rows,
    position_errors,
    usable_rows,
)
from cuetrack.evaluation.per_frame import HIDDEN_BELOW, VISIBILITY_FILE, parse_flag
from cuetrack.io.groundtruth import GROUNDTRUTH_FILE

NAN = float("nan")
#: An estimate farther than this from the head is on a false track (the capped error's cap).
FALSE_TRACK_M = 0.5
#: A face narrower than this in a view is not counted as findable there (issue #16's bound).
FRONTAL_MIN_WIDTH_PX = 30.0
#: ``tracks.csv`` state of a tracker that claims to follow the head.
TRACKING = "tracking"


def read_visibility_columns(folder: Path, frames: np.ndarray) -> dict[str, np.ndarray] | None:
    """Every numeric column of a sequence's visibility, aligned to ``frames``.

    Looks in ``groundtruth.csv`` and then ``visibility.csv`` for a table with a ``frame`` column
    and at least one ``visible*`` column (as :func:`~cuetrack.evaluation.per_frame.read_visibility`).

    Parameters
    ----------
    folder : Path
        The sequence folder.
    frames : (F,) int
        The job's frames.

    Returns
    -------
    dict of column name -> (F,) float64 (NaN where the file has no row or value), or None.
    """
    index = {int(f): i for i, f in enumerate(np.asarray(frames).tolist())}
    for name in (GROUNDTRUTH_FILE, VISIBILITY_FILE):
        path = folder / name
        if not path.is_file():
            continue
        with path.open(newline="", encoding="utf-8-sig") as handle:
            reader = csv.DictReader(handle)
            fields = [c for c in (reader.fieldnames or []) if c]
            names = {c: c.strip() for c in fields}
            if "frame" not in names.values() or not any(
                n.startswith("visible") for n in names.values()
            ):
                continue
            frame_key = next(c for c, n in names.items() if n == "frame")
            out = {n: np.full(len(index), np.nan) for c, n in names.items() if n != "frame"}
            for row in reader:
                try:
                    i = index.get(int(row[frame_key]))
                except (TypeError, ValueError):
                    continue
                if i is None:
                    continue
                for c, n in names.items():
                    if n != "frame":
                        out[n][i] = parse_flag(row.get(c) or "")
            return out
    return None


def frame_durations(t: np.ndarray) -> np.ndarray:
    """``(F,)`` seconds each frame lasts: to the next frame; the last one the median interval."""
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    if t.size == 0:
        return t.copy()
    step = np.diff(t)
    good = step[np.isfinite(step) & (step > 0)]
    last = float(np.median(good)) if good.size else 0.0
    out = np.append(step, last)
    out[~np.isfinite(out) | (out < 0)] = last
    return out


def _columns(visibility: dict[str, np.ndarray], prefix: str) -> np.ndarray | None:
    names = sorted(n for n in visibility if n.startswith(prefix))
    if not names:
        return None
    return np.stack([visibility[n] for n in names], axis=1)


def _both(visibility: dict[str, np.ndarray], stem: str) -> np.ndarray | None:
    """``(F, 2)`` of ``stem_left``, ``stem_right`` (None unless both columns exist)."""
    names = (f"{stem}_left", f"{stem}_right")
    if not all(n in visibility for n in names):
        return None
    return np.stack([visibility[n] for n in names], axis=1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def _share(part: np.ndarray, whole: np.ndarray) -> float:
    n = int(whole.sum())
    return float((part & whole).sum()) / n if n else NAN


def track_quality(
    t: np.ndarray,
    est: np.ndarray,
    states: Sequence[str] | np.ndarray | None = None,
    truth: np.ndarray | None = None,
    visibility: dict[str, np.ndarray] | None = None,
    threshold_m: float = FALSE_TRACK_M,
) -> dict[str, float | str]:
    """The metrics of the module docstring for one job.

    Parameters
    ----------
    t : (F,) float64
        Frame times, seconds, in frame order.
    est : (F, 3) float64
        Estimates, metres (all-NaN rows: no estimate).
    states : (F,) str, optional
        The tracker's state per frame (``tracks.csv``'s ``state``); None or empty: every
        estimate counts as ``tracking``.
    truth : (F, 3) float64, optional
        Ground truth (all-NaN rows: no head); None without ground truth.
    visibility : dict of name -> (F,) float64, optional
        :func:`read_visibility_columns`.
    threshold_m : float
        Distance beyond which an estimate is on a false track.

    Returns
    -------
    dict of float (``start_reference`` a str); NaN where undefined.
    """
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    est = np.asarray(est, dtype=np.float64).reshape(-1, 3)
    n = est.shape[0]
    if t.shape != (n,):
        raise ValueError(f"t must be ({n},), got shape {t.shape}")
    dt = frame_durations(t)
    end = float(t[-1] + dt[-1]) if n else NAN
    has = usable_rows(est)
    bad_est = invalid_rows(est)

    if truth is not None:
        truth = np.asarray(truth, dtype=np.float64).reshape(-1, 3)
        no_head = absent_rows(truth)
        true_ok = usable_rows(truth)
        bad_truth = invalid_rows(truth)
        err = position_errors(est, truth)
        close = np.isfinite(err) & (err <= threshold_m)
    else:
        no_head = np.zeros(n, bool)
        true_ok = np.ones(n, bool)
        bad_truth = np.zeros(n, bool)
        close = np.zeros(n, bool)

    visible = hidden = frontal = frontal_wide = None
    if visibility is not None:
        fractions = _columns(visibility, "visible")
        if fractions is not None:
            with np.errstate(invalid="ignore"):
                visible = np.all(fractions >= HIDDEN_BELOW, axis=1) & ~no_head
                hidden = np.all(fractions < HIDDEN_BELOW, axis=1)
        facing, width = _both(visibility, "frontal"), _both(visibility, "face_width")
        if facing is not None:
            with np.errstate(invalid="ignore"):
                frontal = np.all(facing >= 0.5, axis=1) & ~no_head
                wide = (
                    np.all(width >= FRONTAL_MIN_WIDTH_PX, axis=1)
                    if width is not None
                    else np.ones(n, bool)
                )
            frontal_wide = frontal & wide
    out: dict[str, float | str] = {
        "n_invalid": float((bad_est | bad_truth).sum()),
        "invalid_truth_frames": float(bad_truth.sum()),
        "invalid_estimate_frames": float(bad_est.sum()),
        "visible_frames": NAN if visible is None else float(visible.sum()),
        "visible_coverage": NAN if visible is None else _share(has & true_ok, visible),
        "frontal_frames": NAN if frontal_wide is None else float(frontal_wide.sum()),
        "frontal_coverage": NAN if frontal_wide is None else _share(has & true_ok, frontal_wide),
    }

    # start delay
    reference, ref = "first frame", 0 if n else -1
    seen = true_ok & ~no_head if truth is not None else np.ones(n, bool)
    if visible is not None:
        seen = seen & visible
    for name, mask in (
        ("frontal", frontal),
        ("visible", visible),
        ("truth", None if truth is None else true_ok & ~no_head),
    ):
        if mask is not None and mask.any():
            reference, ref = name, int(np.argmax(mask))
            break
    out["start_reference"] = reference
    if ref < 0:
        out["start_delay_s"], out["never_started"] = NAN, NAN
    elif has.any():
        out["start_delay_s"] = max(0.0, float(t[int(np.argmax(has))] - t[ref]))
        out["never_started"] = 0.0
    else:
        out["start_delay_s"], out["never_started"] = end - float(t[ref]), 1.0

    # false track: claims to follow the head but is far from it, invalid, or on nothing
    if states is None or not any(str(s).strip() for s in states):
        claims = has | bad_est
    else:
        if len(states) != n:
            raise ValueError(f"states must have {n} entries, got {len(states)}")
        claims = np.array([str(s).strip().lower() == TRACKING for s in states], dtype=bool)
        claims &= has | bad_est
    if truth is None:
        for key in ("false_track_s", "false_track_share", "false_track_frames"):
            out[key] = NAN
        out["tracking_state_s"] = float(dt[claims].sum())
    else:
        false = claims & (bad_est | (has & no_head) | (has & true_ok & ~close))
        tracking_s = float(dt[claims].sum())
        out["tracking_state_s"] = tracking_s
        false_s = float(dt[false].sum())
        out["false_track_s"] = false_s
        out["false_track_frames"] = float(false.sum())
        out["false_track_share"] = false_s / tracking_s if tracking_s > 0 else NAN

    # re-acquisition after the head was hidden everywhere or absent
    delays: list[float] = []
    failed = 0
    if truth is not None:
        gone = no_head | (hidden if hidden is not None else np.zeros(n, bool))
        starts = []
        runs = _runs(seen)
        for (_, prev_stop), (start, _) in zip(runs, runs[1:]):
            if gone[prev_stop:start].any():
                starts.append(start)
        for i, start in enumerate(starts):
            stop = starts[i + 1] if i + 1 < len(starts) else n
            hit = np.flatnonzero(close[start:stop])
            if hit.size:
                delays.append(float(t[start + hit[0]] - t[start]))
            else:
                failed += 1
                delays.append(float(t[stop - 1] + dt[stop - 1] - t[start]))
        out["reacquire_events"] = float(len(starts))
        out["reacquire_failed"] = float(failed)
    else:
        out["reacquire_events"] = out["reacquire_failed"] = NAN
    out["reacquire_delay_mean_s"] = float(np.mean(delays)) if delays else NAN
    out["reacquire_delay_max_s"] = float(np.max(delays)) if delays else NAN
    return out


def invalid_warning(values: dict, where: str) -> str | None:
    """A one-line warning naming the invalid frames of a job's metrics (None if there are none)."""
    n_bad = values.get("n_invalid") or 0
    if not n_bad or math.isnan(float(n_bad)):
        return None
    truth_bad = int(values.get("invalid_truth_frames") or 0)
    est_bad = int(values.get("invalid_estimate_frames") or 0)
    parts = []
    if truth_bad:
        parts.append(
            f"{truth_bad} with a non-finite or absurd ground truth in groundtruth.csv "
            "(is it in metres?)"
        )
    if est_bad:
        parts.append(f"{est_bad} with a non-finite or absurd estimate (a tracker bug?)")
    cap = FALSE_TRACK_M * CM_PER_M
    return (
        f"{where}: {int(n_bad)} invalid frames ({'; '.join(parts)}; beyond {ABSURD_M:.0f} m "
        f"counts as absurd): counted as failed frames (capped at {cap:.0f} cm, not covered), n_invalid "
        f"in metrics.json"
    )
