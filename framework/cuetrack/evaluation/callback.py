"""The Hydra callback that writes the report when a ``cuetrack-eval`` multirun ends.

Configured in ``conf/eval.yaml`` (``hydra.callbacks.report``, stored from Python as
``schema/eval_callbacks``). It runs on the launching machine after every job has returned, also
with a parallel or cluster launcher, and is skipped with ``report.enabled=false``.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

log = logging.getLogger(__name__)


class ReportCallback(Callback):
    """``on_multirun_end``: :func:`cuetrack.evaluation.report.write_report` on the sweep folder."""

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        from cuetrack.errors import CuetrackError
        from cuetrack.evaluation.config import DEFAULT_REPORT_COLUMNS
        from cuetrack.evaluation.report import write_report

        options = config.get("report", None)
        if options is not None and not options.get("enabled", True):
            return
        sweep_dir = Path(str(config.hydra.sweep.dir))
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
