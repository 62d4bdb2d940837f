"""The report of a run folder: ``results.csv``, ``report.md`` and PNG plots.

``report.md`` has one table row per sequence and, per metric, one column per variant (tracker and
swept parameters), each cell the mean and sample standard deviation over the replicates (seeds);
the paper's Table 1 split against ground truth per tracker; the paper's Table 1 *between* two
trackers (their outputs' XZ-plane and Y-axis distance, mean and std over the frames both have an
estimate, averaged over replicates) per sequence where both ran; and links to the plots in
``plots/``: bird's-eye trajectories (Fig. 3) and error over time per sequence, and a bar chart per
main metric.

Jobs of scene families (``family`` in metrics.json) get tables and a figure per split and family
instead (:mod:`cuetrack.evaluation.family_report`). Jobs that failed, were interrupted or never
started are listed and marked in their cells (``failed: <reason>``); files of another run or an
older sweep in the same folder are never counted (:mod:`cuetrack.evaluation.results`).
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from itertools import combinations
from pathlib import Path

import numpy as np

from cuetrack.evaluation.config import DEFAULT_REPORT_COLUMNS
from cuetrack.evaluation.per_frame import JobFrames, align, job_frames
from cuetrack.evaluation.results import (
    RESULTS_FILE,
    JobRecord,
    SweepJobs,
    collect_sweep,
    write_results_csv,
)

log = logging.getLogger(__name__)

REPORT_FILE = "report.md"
PLOTS_DIR = "plots"
BARS_FILE = "bars.png"
#: The paper's Table 1 (particle filter vs bottom-up on its real recording), cm.
PAPER_TABLE1 = {"xz_mean_cm": 12.39, "xz_std_cm": 8.81, "y_mean_cm": 1.32, "y_std_cm": 0.92}
TABLE1_KEYS = ("xz_mean_cm", "xz_std_cm", "y_mean_cm", "y_std_cm")
#: Headings and number formats of well-known metrics.json keys.
LABELS = {
    "mean_error_cm": ("mean error (cm)", 1.0, "{:.1f}"),
    "median_error_cm": ("median error (cm)", 1.0, "{:.1f}"),
    "p95_error_cm": ("p95 error (cm)", 1.0, "{:.1f}"),
    "rmse_cm": ("RMSE (cm)", 1.0, "{:.1f}"),
    "capped_error_cm": ("capped error (cm)", 1.0, "{:.1f}"),
    "coverage": ("coverage (%)", 100.0, "{:.0f}"),
    "fps": ("frames/s", 1.0, "{:.1f}"),
    "mota": ("MOTA", 1.0, "{:.2f}"),
    "motp_mm": ("MOTP (mm)", 1.0, "{:.0f}"),
    "lost_frames": ("lost frames", 1.0, "{:.0f}"),
    "time_to_acquire_s": ("time to acquire (s)", 1.0, "{:.2f}"),
    "mean_reacquire_s": ("time to reacquire (s)", 1.0, "{:.2f}"),
    "visible_coverage": ("visible coverage (%)", 100.0, "{:.0f}"),
    "frontal_coverage": ("frontal coverage (%)", 100.0, "{:.0f}"),
    "start_delay_s": ("start delay (s)", 1.0, "{:.2f}"),
    "false_track_s": ("false track (s)", 1.0, "{:.2f}"),
    "false_track_share": ("false track (% of tracking)", 100.0, "{:.0f}"),
    "reacquire_delay_mean_s": ("re-acquisition mean (s)", 1.0, "{:.2f}"),
    "reacquire_delay_max_s": ("re-acquisition max (s)", 1.0, "{:.2f}"),
    "n_invalid": ("invalid frames", 1.0, "{:.0f}"),
}


@dataclass
class Stat:
    """Mean and spread of one metric over replicates."""

    values: list[float]

    @property
    def finite(self) -> np.ndarray:
        a = np.asarray(self.values, dtype=np.float64)
        return a[np.isfinite(a)]

    @property
    def mean(self) -> float:
        f = self.finite
        return float(f.mean()) if f.size else math.nan

    @property
    def sd(self) -> float:
        """Sample standard deviation (ddof=1); NaN with fewer than two finite values."""
        f = self.finite
        return float(f.std(ddof=1)) if f.size > 1 else math.nan

    def text(self, scale: float = 1.0, fmt: str = "{:.1f}") -> str:
        n, k = len(self.values), self.finite.size
        if k == 0:
            return "n/a" if n else ""
        out = fmt.format(scale * self.mean)
        if k > 1:
            out += " ± " + fmt.format(scale * self.sd)
        if k < n:
            out += f" ({k}/{n})"
        return out


@dataclass
class Report:
    """What :func:`write_report` produced."""

    run_dir: Path
    report: Path
    results: Path
    plots: list[Path] = field(default_factory=list)
    records: list[JobRecord] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    planned: int = 0
    unfinished: list[str] = field(default_factory=list)
    stale: list[JobRecord] = field(default_factory=list)


def _order(items: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(items))


def _label(key: str) -> tuple[str, float, str]:
    return LABELS.get(key, (key, 1.0, "{:.3g}"))


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "sequence"


def cells(records: Sequence[JobRecord], key: str) -> dict[tuple[str, str], Stat]:
    """``{(sequence, variant): Stat}`` of metrics.json key ``key`` over replicates."""
    out: dict[tuple[str, str], Stat] = {}
    for r in records:
        out.setdefault((r.sequence, r.variant), Stat([])).values.append(r.number(key))
    return out


def cell_marks(records: Sequence[JobRecord]) -> dict[tuple[str, str], list[JobRecord]]:
    """``{(sequence, variant): failed or interrupted jobs}``."""
    out: dict[tuple[str, str], list[JobRecord]] = {}
    for r in records:
        if r.unfinished:
            out.setdefault((r.sequence, r.variant), []).append(r)
    return out


def marked(text: str, bad: Sequence[JobRecord]) -> str:
    """A cell's text with its failed or interrupted replicates: ``failed: <reason>`` alone."""
    if not bad:
        return text
    if not text:
        return "; ".join(dict.fromkeys(r.mark for r in bad)).replace("|", "\\|")
    return f"{text} ({len(bad)} not done)"


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def between_trackers(
    records: Sequence[JobRecord], frames_of: dict[str, JobFrames | None]
) -> dict[tuple[str, str, str], list[dict[str, float]]]:
    """Table 1 between every two trackers' outputs on the same sequence and replicate.

    Returns
    -------
    dict of (sequence, variant a, variant b) -> one :func:`table1_between` dict per replicate
    """
    from cuetrack.evaluation.metrics import table1_between

    groups: dict[tuple, list[JobRecord]] = {}
    for r in records:
        groups.setdefault((r.sequence, r.replicate, r.context), []).append(r)
    out: dict[tuple[str, str, str], list[dict[str, float]]] = {}
    for (sequence, _, _), members in groups.items():
        members = sorted(members, key=lambda r: r.variant)
        for a, b in combinations(members, 2):
            if a.tracker == b.tracker:
                continue
            fa, fb = frames_of.get(a.job), frames_of.get(b.job)
            if fa is None or fb is None:
                continue
            pa, pb = align(fa, fb)
            out.setdefault((sequence, a.variant, b.variant), []).append(table1_between(pa, pb))
    return out


def _plots(
    records: Sequence[JobRecord],
    frames_of: dict[str, JobFrames | None],
    plots_dir: Path,
    columns: Sequence[str],
    sequences: list[str],
    variants: list[str],
    progress: bool = True,
) -> list[Path]:
    from cuetrack.progress import progress_bar
    from cuetrack.viz.plots import plot_bars, plot_errors, plot_trajectories

    written: list[Path] = []
    for sequence in progress_bar(
        sequences, enabled=progress, desc="report plots", unit="sequence", leave=False
    ):
        # one replicate per variant: the first (lowest seed) that has a track
        shown: dict[str, JobFrames] = {}
        for variant in variants:
            for r in sorted(
                (r for r in records if r.sequence == sequence and r.variant == variant),
                key=lambda r: tuple(-1 if v is None else v for v in r.replicate),
            ):
                jf = frames_of.get(r.job)
                if jf is not None:
                    shown[f"{variant} (seed {r.values.get('seed')})"] = jf
                    break
        if not shown:
            continue
        reference = next((jf for jf in shown.values() if jf.truth is not None), None)
        truth = None if reference is None else reference.truth
        slug = _slug(sequence)
        written.append(
            plot_trajectories(
                plots_dir / f"trajectories_{slug}.png",
                {k: v.xyz for k, v in shown.items()},
                truth=truth,
                title=f"{sequence}: bird's-eye view (X-Z)",
            )
        )
        if reference is not None:
            errors = {}
            for label, jf in shown.items():
                e = jf.errors_cm()
                if e is not None:
                    # re-align on the reference's frames (tracks can differ in length)
                    full = np.full(len(reference.frames), np.nan)
                    _, ir, ij = np.intersect1d(reference.frames, jf.frames, return_indices=True)
                    full[ir] = e[ij]
                    errors[label] = full
            written.append(
                plot_errors(
                    plots_dir / f"error_{slug}.png",
                    reference.t,
                    errors,
                    absent=reference.absent,
                    hidden=reference.hidden,
                    partly_hidden=reference.partly_hidden,
                    title=f"{sequence}: 3D error over time",
                )
            )
    panels = []
    for key in columns:
        table = cells(records, key)
        if not any(np.isfinite(s.mean) for s in table.values()):
            continue
        label, scale, _ = _label(key)
        series = {
            v: (
                [scale * table.get((s, v), Stat([])).mean for s in sequences],
                [scale * table.get((s, v), Stat([])).sd for s in sequences],
            )
            for v in variants
        }
        panels.append((label, series))
    if panels:
        written.append(
            plot_bars(
                plots_dir / BARS_FILE,
                sequences,
                panels,
                title="per sequence (mean ± sd over seeds)",
            )
        )
    return written


def write_report(
    run_dir: str | os.PathLike[str],
    columns: Sequence[str] = DEFAULT_REPORT_COLUMNS,
    plots: bool = True,
    out_dir: str | os.PathLike[str] | None = None,
    progress: bool = True,
) -> Report:
    """Collect every job below ``run_dir`` and write results.csv, report.md and plots.

    Parameters
    ----------
    run_dir : path-like
        A sweep folder (or one job's run folder).
    columns : sequence of str
        metrics.json keys of the main table.
    plots : bool
    out_dir : path-like, optional
        Where to write (default: ``run_dir``).
    progress : bool
        Show a progress bar while plotting.

    Raises
    ------
    DataError
        ``run_dir`` has no metrics.json.
    """
    from cuetrack.evaluation.family_report import family_of, family_sections

    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    sweep: SweepJobs = collect_sweep(run_dir)
    records = sweep.records
    out.mkdir(parents=True, exist_ok=True)
    results = write_results_csv(records, out / RESULTS_FILE)
    finished = [r for r in records if r.done]
    skipped = [r for r in records if r.skipped]
    unfinished = [r for r in records if r.unfinished]
    # scene families get their own tables; the per-sequence tables keep the other jobs
    done = [r for r in finished if not family_of(r)]
    per_sequence = done + [r for r in unfinished if not family_of(r)]
    sequences = _order(r.sequence for r in per_sequence)
    variants = _order(r.variant for r in per_sequence)
    frames_of = {r.job: job_frames(r.folder, r.values) for r in done}
    marks = cell_marks(per_sequence)
    report = Report(
        run_dir,
        out / REPORT_FILE,
        results,
        records=records,
        planned=sweep.planned,
        unfinished=sweep.unfinished,
        stale=sweep.stale,
    )

    not_done = (
        f", {len(sweep.unfinished)} failed, interrupted or never started"
        if sweep.unfinished
        else ""
    )
    lines = [
        "# cuetrack evaluation report",
        "",
        f"Run folder `{run_dir}`; written {datetime.now():%Y-%m-%d %H:%M}.",
        f"{len(finished)} jobs ({len(skipped)} skipped{not_done}): {len(sequences)} sequences x "
        f"{len(variants)} trackers/variants; replicates (seeds) per cell: "
        f"{', '.join(sorted({str(len(s.values)) for s in cells(done, 'fps').values()})) or '0'}.",
    ]
    n_family = len({r.sequence for r in records if family_of(r)})
    if n_family and not per_sequence:
        lines[-1] = (
            f"{len(finished)} jobs ({len(skipped)} skipped{not_done}) on {n_family} scenes of scene families."
        )
    elif n_family:
        lines[-1] = lines[-1].rstrip(".") + f"; and {n_family} scenes of scene families."
    wall = [r.number("wall_s") for r in finished]
    wall = [w for w in wall if np.isfinite(w)]
    if wall:
        lines.append(
            f"Job wall time: total {sum(wall):.0f} s, longest {max(wall):.0f} s "
            f"(fps = tracking step only, decoding excluded)."
        )
    lines += [
        "",
        "Cells: mean ± sample standard deviation over seeds; (k/n): only k of n defined.",
        "",
    ]

    if per_sequence:
        lines += ["## Results", ""]
        header = ["sequence"]
        for key in columns:
            label = _label(key)[0]
            header += [f"{label}<br>{v}" for v in variants]
        tables = {key: cells(done, key) for key in columns}
        rows = []
        for s in sequences:
            row = [s]
            for key in columns:
                _, scale, fmt = _label(key)
                for v in variants:
                    stat = tables[key].get((s, v))
                    row.append(marked(stat.text(scale, fmt) if stat else "", marks.get((s, v), [])))
            rows.append(row)
        lines += [markdown_table(header, rows), ""]

        with_truth = [r for r in done if r.values.get("has_groundtruth")]
        if with_truth and any(np.isfinite(r.number("xz_mean_cm")) for r in with_truth):
            lines += [
                "## Table 1 split against ground truth (cm)",
                "",
                "XZ: distance in the X-Z plane (sideways and depth); Y: height difference. "
                "Mean (std over frames), averaged over seeds.",
                "",
            ]
            t_header = ["sequence"] + [f"{v}<br>{part}" for v in variants for part in ("XZ", "Y")]
            t_tables = {key: cells(with_truth, key) for key in TABLE1_KEYS}
            t_rows = []
            for s in _order(r.sequence for r in with_truth):
                row = [s]
                for v in variants:
                    for part in ("xz", "y"):
                        m = t_tables[f"{part}_mean_cm"].get((s, v))
                        sd = t_tables[f"{part}_std_cm"].get((s, v))
                        row.append(
                            f"{m.mean:.1f} ({sd.mean:.1f})"
                            if m and sd and np.isfinite(m.mean)
                            else "n/a"
                        )
                t_rows.append(row)
            lines += [markdown_table(t_header, t_rows), ""]

        pairs = between_trackers(done, frames_of)
        if pairs:
            lines += [
                "## Table 1 between trackers (cm)",
                "",
                "The paper's Table 1: the distance between two trackers' outputs over the frames "
                "where both have an estimate (mean and std over frames, averaged over seeds). The "
                f"paper reports XZ {PAPER_TABLE1['xz_mean_cm']} ({PAPER_TABLE1['xz_std_cm']}), "
                f"Y {PAPER_TABLE1['y_mean_cm']} ({PAPER_TABLE1['y_std_cm']}) on its real recording.",
                "",
            ]
            b_rows = []
            for (s, a, b), dicts in pairs.items():

                def mean_of(key: str, dicts: list[dict[str, float]] = dicts) -> float:
                    return Stat([d[key] for d in dicts]).mean

                b_rows.append(
                    [
                        s,
                        f"{a} vs {b}",
                        *(
                            f"{mean_of(k):.2f}" if np.isfinite(mean_of(k)) else "n/a"
                            for k in TABLE1_KEYS
                        ),
                        f"{mean_of('table1_frames'):.0f}",
                    ]
                )
            lines += [
                markdown_table(
                    [
                        "sequence",
                        "trackers",
                        "XZ mean",
                        "XZ std",
                        "Y mean",
                        "Y std",
                        "frames (both)",
                    ],
                    b_rows,
                ),
                "",
            ]

    family_lines, family_figures = family_sections(records, out / PLOTS_DIR if plots else None)
    lines += family_lines
    report.plots += family_figures
    if plots and done:
        plots_dir = out / PLOTS_DIR
        sequence_plots = _plots(
            done,
            frames_of,
            plots_dir,
            columns,
            _order(r.sequence for r in done),
            variants,
            progress,
        )
        report.plots += sequence_plots
        if sequence_plots:
            lines += ["## Plots", ""]
            for path in sequence_plots:
                rel = path.relative_to(out).as_posix()
                lines.append(f"![{path.stem}]({rel})")
                lines.append("")
    if skipped:
        lines += ["## Skipped jobs", ""]
        for r in skipped:
            lines.append(f"- `{r.job}`: {r.values.get('skipped')}")
            report.warnings.append(f"{r.job}: {r.values.get('skipped')}")
        lines.append("")
    if sweep.unfinished:
        lines += [
            "## Failed, interrupted and missing jobs",
            "",
            "They count in no cell: a failed job's reason is in its status.json (and a bug's "
            "traceback in its traceback.txt); an interrupted one started and never ended (killed, "
            "timed out, or still running).",
            "",
        ]
        for r in unfinished:
            lines.append(f"- `{r.job}` ({r.sequence}, {r.variant}): {r.mark}")
            report.warnings.append(f"{r.job}: {r.mark}")
        for never in sweep.missing:
            lines.append(f"- never started: `{never}`")
            report.warnings.append(f"never started: {never}")
        lines.append("")
    if sweep.stale:
        lines += [
            "## Not from this run",
            "",
            "Job folders whose files belong to another run or an older sweep in this folder; "
            "left out of every table:",
            "",
        ]
        lines += [f"- `{r.job}`: {r.reason}" for r in sweep.stale]
        lines.append("")
    lines += [f"All jobs, one row each: [{RESULTS_FILE}]({RESULTS_FILE}).", ""]
    from cuetrack.io._csv import atomic_write_text

    atomic_write_text(report.report, "\n".join(lines))
    return report
