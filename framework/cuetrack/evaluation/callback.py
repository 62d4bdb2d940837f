"""The Hydra callback around a ``cuetrack-eval`` multirun: ``sweep.json`` first, the report last.

Configured in ``conf/eval.yaml`` (``hydra.callbacks.report``, stored from Python as
``schema/eval_callbacks``). Both hooks run on the launching machine, also with a parallel or
cluster launcher: ``on_multirun_start`` writes the sweep folder's ``sweep.json`` (a sweep id every
job records, and the planned jobs), ``on_multirun_end`` writes the report when every job has
returned (skipped with ``report.enabled=false``) and counts the jobs that failed or never ended,
for ``cuetrack-eval`` to exit non-zero.
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

log = logging.getLogger(__name__)

#: The jobs ``cuetrack-eval`` checked before the sweep (set by the command; None otherwise).
PLANNED_JOBS: list[list[str]] | None = None


@dataclass
class SweepOutcome:
    """How the last multirun of this process ended."""

    planned: int
    failed: int
    where: str


#: Set by :meth:`ReportCallback.on_multirun_end`.
LAST_SWEEP: SweepOutcome | None = None


class ReportCallback(Callback):
    """``sweep.json`` at the start of a multirun, :func:`write_report` at its end."""

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        from cuetrack.evaluation.status import start_sweep

        start_sweep(Path(str(config.hydra.sweep.dir)), PLANNED_JOBS)

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        global LAST_SWEEP
        from cuetrack.errors import CuetrackError
        from cuetrack.evaluation.config import DEFAULT_REPORT_COLUMNS
        from cuetrack.evaluation.report import write_report
        from cuetrack.evaluation.results import collect_sweep

        sweep_dir = Path(str(config.hydra.sweep.dir))
        options = config.get("report", None)
        if options is not None and not options.get("enabled", True):
            try:
                sweep = collect_sweep(sweep_dir)
            except CuetrackError as exc:
                print(f"cuetrack: {exc}", file=sys.stderr)
                return
            LAST_SWEEP = SweepOutcome(
                sweep.planned, len(sweep.unfinished), f"see status.json in {sweep_dir}"
            )
            return
        columns = (
            list(options.get("columns") or DEFAULT_REPORT_COLUMNS)
            if options
            else DEFAULT_REPORT_COLUMNS
        )
        plots = bool(options.get("plots", True)) if options is not None else True
        try:
            progress = bool(config.get("progress", True))
            report = write_report(sweep_dir, columns=columns, plots=plots, progress=progress)
        except CuetrackError as exc:
            print(f"cuetrack: report not written: {exc}", file=sys.stderr)
            return
        print(
            f"report: {report.report}\nresults: {report.results}\nplots: {len(report.plots)} in {sweep_dir / 'plots'}"
        )
        LAST_SWEEP = SweepOutcome(
            report.planned, len(report.unfinished), f"the report marks them: {report.report}"
        )
