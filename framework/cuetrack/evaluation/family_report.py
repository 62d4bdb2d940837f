"""The report's tables and figure per scene family: family x tracker over scene and tracker seeds.

Jobs whose metrics.json (or status.json) names a ``family`` (``sequence=family:NAME
scene_seed=N``: label ``NAME@N``, ``split`` ``dev`` or ``heldout``) are grouped by split, never
mixed: one table and one figure per split, each labelled with it ("held-out split, scene seeds
10000-10007"). A row is a family and a tracker (variant); each cell the mean ± sample standard
deviation over that row's done jobs (every scene seed and tracker seed); the ``overall`` rows
pool every family. The ``jobs`` column counts them and names the failed or interrupted ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from cuetrack.evaluation.results import JobRecord

#: Columns of a family table: metrics.json key, heading, scale, format.
FAMILY_COLUMNS = (
    ("capped_error_cm", "capped error (cm)", 1.0, "{:.1f}"),
    ("mean_error_cm", "mean (cm)", 1.0, "{:.1f}"),
    ("median_error_cm", "median (cm)", 1.0, "{:.1f}"),
    ("p95_error_cm", "p95 (cm)", 1.0, "{:.1f}"),
    ("visible_coverage", "visible coverage (%)", 100.0, "{:.0f}"),
    ("start_delay_s", "start delay (s)", 1.0, "{:.2f}"),
    ("false_track_s", "false track (s)", 1.0, "{:.2f}"),
    ("false_track_share", "false track (% of tracking)", 100.0, "{:.0f}"),
    ("reacquire_delay_mean_s", "re-acquisition mean (s)", 1.0, "{:.2f}"),
    ("reacquire_delay_max_s", "re-acquisition max (s)", 1.0, "{:.2f}"),
    ("fps", "frames/s", 1.0, "{:.1f}"),
)
SPLIT_NAMES = {"heldout": "held-out split", "dev": "development split"}
OVERALL = "overall"


def family_of(record: JobRecord) -> str | None:
    value = record.values.get("family")
    return str(value) if value else None


def split_key(record: JobRecord) -> str:
    return str(record.values.get("split") or "unknown")


def _ranges(seeds: Sequence[int]) -> str:
    """``[0, 1, 2, 5]`` -> ``"0-2, 5"``."""
    out: list[str] = []
    ordered = sorted(set(seeds))
    start = prev = None
    for s in [*ordered, None]:
        if s is not None and prev is not None and s == prev + 1:
            prev = s
            continue
        if start is not None:
            out.append(str(start) if start == prev else f"{start}-{prev}")
        start = prev = s
    return ", ".join(out)


def split_label(split: str, records: Sequence[JobRecord]) -> str:
    """``"held-out split, scene seeds 10000-10007"`` (the seeds of ``records``)."""
    seeds = []
    for r in records:
        value = r.values.get("scene_seed")
        if isinstance(value, int) and not isinstance(value, bool):
            seeds.append(value)
    name = SPLIT_NAMES.get(split, f"split '{split}'")
    return f"{name}, scene seeds {_ranges(seeds)}" if seeds else name


#: Columns whose value is a lower bound in some jobs: the key that counts those jobs, and why.
LOWER_BOUNDS = {
    "start_delay_s": ("never_started", "never started"),
    "reacquire_delay_mean_s": ("reacquire_failed", "with a failed re-acquisition"),
    "reacquire_delay_max_s": ("reacquire_failed", "with a failed re-acquisition"),
}


def _lower_bound(text: str, done: Sequence[JobRecord], key: str) -> str:
    """``≥ text (k never started)`` where some jobs' values are lower bounds."""
    if key not in LOWER_BOUNDS or not text:
        return text
    count_key, why = LOWER_BOUNDS[key]
    k = sum(1 for r in done if r.number(count_key) > 0)
    return f"≥ {text} ({k} {why})" if k else text


def _rows_of(members: Sequence[JobRecord], family: str, variant: str) -> list[JobRecord]:
    """The jobs of one family (every family for ``overall``) and variant."""
    return [
        r for r in members if r.variant == variant and (family == OVERALL or family_of(r) == family)
    ]


def family_sections(
    records: Sequence[JobRecord], plots_dir: Path | None
) -> tuple[list[str], list[Path]]:
    """Markdown lines of every split's family table, and the figures written (one per split).

    Parameters
    ----------
    records : sequence of JobRecord
        Every job of the run (those without a family are ignored).
    plots_dir : Path or None
        Where to write the figures (None: no figure).
    """
    from cuetrack.evaluation.report import Stat, markdown_table

    with_family = [r for r in records if family_of(r) and (r.done or r.unfinished)]
    lines: list[str] = []
    figures: list[Path] = []
    splits = list(dict.fromkeys(split_key(r) for r in with_family))
    order = {"dev": 0, "heldout": 1}
    for split in sorted(splits, key=lambda s: order.get(s, 2)):
        members = [r for r in with_family if split_key(r) == split]
        label = split_label(split, members)
        families = list(dict.fromkeys(str(family_of(r)) for r in members))
        variants = list(dict.fromkeys(r.variant for r in members))
        groups = [*families, OVERALL]

        header = ["family", "tracker", *(c[1] for c in FAMILY_COLUMNS), "jobs"]
        table = []
        stats: dict[tuple[str, str, str], Stat] = {}
        for family in groups:
            for variant in variants:
                group = _rows_of(members, family, variant)
                if not group:
                    continue
                done = [r for r in group if r.done]
                cells = []
                for key, _, scale, fmt in FAMILY_COLUMNS:
                    stat = Stat([r.number(key) for r in done])
                    stats[(family, variant, key)] = stat
                    cells.append(_lower_bound(stat.text(scale, fmt), done, key) if done else "")
                bad = [r for r in group if r.unfinished]
                jobs = f"{len(done)}"
                if bad:
                    kinds = ", ".join(
                        f"{sum(1 for r in bad if r.state == k)} {k}"
                        for k in ("failed", "interrupted")
                        if any(r.state == k for r in bad)
                    )
                    jobs += f" ({kinds})"
                name = f"**{family}**" if family == OVERALL else family
                table.append([name, variant, *cells, jobs])
        never = sum(1 for r in members if r.done and r.number("never_started") == 1.0)
        lines += [
            f"## Per family: {label}",
            "",
            f"Mean ± sample standard deviation over every scene seed and tracker seed of the "
            f"{label}; `overall` pools the families. Start delay: from the first frame where "
            f"the face is frontal in both views (else visible in both) to the first estimate; "
            f"false track: time in state `tracking` more than 50 cm off; re-acquisition: after "
            f"the head was hidden or absent, until within 50 cm again. `jobs`: done jobs (failed "
            f"or interrupted ones are listed below and count in no cell).",
            "",
            markdown_table(header, table),
            "",
        ]
        if never:
            lines += [
                f"{never} job(s) never started a track: their start delay is the rest of the "
                f"scene, a lower bound (cells marked ≥).",
                "",
            ]
        if plots_dir is not None and variants:
            from cuetrack.viz.plots import plot_bars

            panels = []
            for key, heading, scale in (
                ("capped_error_cm", "capped error (cm)", 1.0),
                ("false_track_share", "false track (% of tracking)", 100.0),
            ):
                series = {
                    v: (
                        [scale * stats.get((g, v, key), Stat([])).mean for g in groups],
                        [scale * stats.get((g, v, key), Stat([])).sd for g in groups],
                    )
                    for v in variants
                }
                panels.append((heading, series))
            path = plot_bars(
                plots_dir / f"families_{split}.png",
                groups,
                panels,
                title=f"Per family, {label} (mean ± sd over seeds)",
            )
            figures.append(path)
            lines += [f"![per family, {label}]({Path(plots_dir.name) / path.name})", ""]
    return lines, figures
