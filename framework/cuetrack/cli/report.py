"""``cuetrack-report RUN_DIR``: results.csv, report.md and plots of a cuetrack-eval run folder.

Usage::

    cuetrack-report RUN_DIR [columns=KEY,KEY,...] [plots=true|false] [out=DIR]

Examples::

    cuetrack-report runs/eval-multirun/2024-01-01_12-00-00
    cuetrack-report RUN_DIR columns=mean_error_cm,coverage,mota plots=false out=DIR

A multirun of ``cuetrack-eval`` writes the same report automatically when it ends. Jobs that
failed, were interrupted or never started are marked in the report and counted on the ``jobs:``
line; job folders of another run or an older sweep in the same folder are left out.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from cuetrack.cli.common import cli_entry
from cuetrack.errors import CuetrackError

USAGE = "usage: cuetrack-report RUN_DIR [columns=KEY,KEY,...] [plots=true|false] [out=DIR]"
_KEYS = ("columns", "plots", "out")


class UsageError(CuetrackError):
    """A malformed command line."""


def parse_args(argv: Sequence[str]) -> tuple[str, dict[str, str]]:
    positional = [a for a in argv if "=" not in a and not a.startswith("-")]
    if len(positional) != 1:
        raise UsageError(f"expected one run folder, got {positional or 'none'}; {USAGE}")
    options: dict[str, str] = {}
    for arg in argv:
        if "=" not in arg:
            continue
        key, _, value = arg.partition("=")
        key = key.strip().lstrip("-")
        if key not in _KEYS:
            raise UsageError(f"unknown argument '{key}'; known: {', '.join(_KEYS)}")
        options[key] = value
    return positional[0], options


def run(argv: Sequence[str]) -> str:
    from cuetrack.evaluation.config import DEFAULT_REPORT_COLUMNS
    from cuetrack.evaluation.report import write_report

    run_dir, options = parse_args(argv)
    columns = [c for c in options.get("columns", "").strip("[]").split(",") if c.strip()]
    plots_text = options.get("plots", "true").strip().lower()
    if plots_text not in ("true", "false", "yes", "no", "1", "0"):
        raise UsageError(f"plots={options['plots']}: expected true or false")
    if options.get("out"):  # before any work: a file or a read-only folder is one line
        from cuetrack.io.atomic import check_output_folder

        check_output_folder(options["out"], "out=")
    report = write_report(
        run_dir,
        columns=[c.strip() for c in columns] or list(DEFAULT_REPORT_COLUMNS),
        plots=plots_text in ("true", "yes", "1"),
        out_dir=options.get("out") or None,
    )
    done = sum(1 for r in report.records if r.done)
    skipped = sum(1 for r in report.records if r.skipped)
    extra = ""
    if report.unfinished:
        extra += f", {len(report.unfinished)} failed, interrupted or never started"
    if report.stale:
        extra += f", {len(report.stale)} from another run left out"
    lines = [
        f"jobs: {done} ({skipped} skipped{extra})",
        f"report: {report.report}",
        f"results: {report.results}",
        f"plots: {len(report.plots)}",
    ]
    return "\n".join(lines)


@cli_entry
def main(argv: list[str] | None = None) -> None:
    from cuetrack.cli.common import fail
    from cuetrack.cli.help import handle_info_flags

    args = sys.argv[1:] if argv is None else list(argv)
    if handle_info_flags(args, "cuetrack-report", __doc__ or ""):
        return
    try:
        print(run(args))
    except CuetrackError as exc:
        fail(str(exc))


if __name__ == "__main__":  # pragma: no cover
    main()
