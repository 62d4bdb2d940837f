"""The report's PNG plots (matplotlib's Agg renderer, no pyplot, no display needed).

* :func:`plot_trajectories`: bird's-eye X-Z view of ground truth and each tracker (paper, Fig. 3).
* :func:`plot_errors`: 3D error over time, with the frames where the head is absent or hidden
  shaded.
* :func:`plot_bars`: metrics per sequence and tracker (a panel each), with the spread over seeds.

Coordinates are the left camera's (metres): x right, z forward (depth), y down. The bird's-eye
view looks down on the X-Z plane with the cameras at the bottom.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: Colours of tracker lines, in order (ground truth is always black).
PALETTE = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
TRUTH_COLOUR = "#000000"
ABSENT_COLOUR = "#7f7f7f"
HIDDEN_COLOUR = "#bcbd22"


def colour(index: int) -> str:
    return PALETTE[index % len(PALETTE)]


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    from cuetrack.io.atomic import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    with atomic_path(path) as partial:  # a temporary name, renamed when the image is complete
        fig.savefig(partial, dpi=110, format=path.suffix.lstrip(".") or "png")
    return path


def plot_trajectories(
    path: str | os.PathLike[str],
    tracks: Mapping[str, np.ndarray],
    truth: np.ndarray | None = None,
    title: str = "",
    cameras: np.ndarray | None = None,
) -> Path:
    """Bird's-eye X-Z trajectories.

    Parameters
    ----------
    path : path-like
        The PNG to write.
    tracks : mapping of label -> (F, 3) float64
        Tracker positions, metres; NaN rows (no estimate) break the line.
    truth : (M, 3) float64, optional
        Ground truth, metres; NaN rows break the line.
    title : str
    cameras : (C, 3) float64, optional
        Camera centres, drawn as triangles.

    Returns
    -------
    Path
    """
    fig = Figure(figsize=(6.0, 6.0))
    ax = fig.add_subplot()
    if truth is not None and len(truth):
        truth = np.asarray(truth, dtype=np.float64)
        ax.plot(truth[:, 0], truth[:, 2], color=TRUTH_COLOUR, lw=2.0, label="ground truth")
        start = np.flatnonzero(np.all(np.isfinite(truth), axis=1))
        if start.size:
            ax.plot(*truth[start[0], [0, 2]], "o", color=TRUTH_COLOUR, ms=6)
    for i, (label, xyz) in enumerate(tracks.items()):
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        ax.plot(xyz[:, 0], xyz[:, 2], color=colour(i), lw=1.2, label=label, alpha=0.9)
        ax.plot(xyz[:, 0], xyz[:, 2], ".", color=colour(i), ms=2.5)
    if cameras is not None:
        cams = np.asarray(cameras, dtype=np.float64).reshape(-1, 3)
        ax.plot(cams[:, 0], cams[:, 2], "^", color="#444444", ms=9, label="cameras")
    ax.set_xlabel("x (m, right)")
    ax.set_ylabel("z (m, depth from the left camera)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "bird's-eye view (X-Z)")
    fig.tight_layout()
    return _save(fig, path)


def intervals(mask: np.ndarray, times: np.ndarray) -> list[tuple[float, float]]:
    """``[(t_start, t_end)]`` of the runs of True in ``mask`` (F,), each widened by half a frame.

    Parameters
    ----------
    mask : (F,) bool
    times : (F,) float64 seconds, increasing
    """
    mask = np.asarray(mask, dtype=bool)
    times = np.asarray(times, dtype=np.float64)
    if not mask.any():
        return []
    step = float(np.median(np.diff(times))) if times.size > 1 else 1.0
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(times[a] - step / 2, times[b] + step / 2) for a, b in zip(starts, stops)]


def plot_errors(
    path: str | os.PathLike[str],
    times: np.ndarray,
    errors: Mapping[str, np.ndarray],
    absent: np.ndarray | None = None,
    hidden: np.ndarray | None = None,
    title: str = "",
    partly_hidden: np.ndarray | None = None,
) -> Path:
    """3D error over time, with frames without ground truth and frames with the head hidden shaded.

    Parameters
    ----------
    path : path-like
    times : (F,) float64 seconds
    errors : mapping of label -> (F,) float64, centimetres (NaN: no estimate or no truth)
    absent : (F,) bool, optional
        Frames where the head does not exist (no ground-truth row): shaded grey.
    hidden : (F,) bool, optional
        Frames where the head exists but is hidden (occluded, turned away, out of view):
        shaded olive.
    title : str
    partly_hidden : (F,) bool, optional
        Frames where the head is hidden in some cameras but not all: shaded light olive.
    """
    times = np.asarray(times, dtype=np.float64)
    fig = Figure(figsize=(9.0, 3.6))
    ax = fig.add_subplot()
    shaded = [
        (absent, ABSENT_COLOUR, 0.25, "no head (no ground truth)"),
        (hidden, HIDDEN_COLOUR, 0.3, "head hidden in every camera"),
        (partly_hidden, HIDDEN_COLOUR, 0.12, "head hidden in one camera"),
    ]
    for mask, col, alpha, label in shaded:
        if mask is None:
            continue
        for k, (a, b) in enumerate(intervals(mask, times)):
            ax.axvspan(a, b, color=col, alpha=alpha, lw=0, label=label if k == 0 else None)
    top = 0.0
    for i, (label, err) in enumerate(errors.items()):
        err = np.asarray(err, dtype=np.float64)
        ax.plot(times, err, color=colour(i), lw=1.2, marker=".", ms=3, label=label)
        if np.isfinite(err).any():
            top = max(top, float(np.nanpercentile(err, 99)))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("3D error (cm)")
    ax.set_ylim(0.0, max(top * 1.1, 1.0))
    if times.size:
        ax.set_xlim(float(times[0]), float(times[-1]))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "error over time")
    fig.tight_layout()
    return _save(fig, path)


def plot_bars(
    path: str | os.PathLike[str],
    groups: Sequence[str],
    panels: Sequence[tuple[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]]],
    title: str = "",
) -> Path:
    """Grouped bar charts, one panel per metric: a group per sequence, a bar per tracker.

    Parameters
    ----------
    path : path-like
    groups : sequence of str
        Group (sequence) labels, G of them.
    panels : sequence of (ylabel, series)
        ``series`` maps a tracker label to ``(means (G,), spreads (G,))``; a NaN mean draws no
        bar, a NaN spread no error bar.
    title : str
    """
    n_groups = len(groups)
    n_panels = max(len(panels), 1)
    x = np.arange(n_groups, dtype=np.float64)
    fig = Figure(figsize=(max(6.0, 0.9 * n_groups + 2.5), 2.8 * n_panels + 0.6))
    axes = fig.subplots(n_panels, 1, squeeze=False)[:, 0]
    for ax, (ylabel, series) in zip(axes, panels):
        width = 0.8 / max(len(series), 1)
        for i, (label, (means, spreads)) in enumerate(series.items()):
            m = np.asarray(means, dtype=np.float64)
            s = np.asarray(spreads, dtype=np.float64)
            offsets = x - 0.4 + width * (i + 0.5)
            ok = np.isfinite(m)
            yerr = np.where(np.isfinite(s), s, 0.0)[ok]
            ax.bar(
                offsets[ok], m[ok], width * 0.95, yerr=yerr, capsize=3, color=colour(i), label=label
            )
        ax.set_xticks(x)
        ax.set_xticklabels(list(groups), rotation=20, ha="right")
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    return _save(fig, path)
