"""``cuetrack-eval``: one tracker on one sequence -> metrics.json, tracks.csv, config.yaml.

With ``-m`` a sweep over trackers, settings, sequences and seeds (``scene_seed`` the simulated
scene's, ``seed`` the tracker's), ending in a report.

Examples::

    cuetrack-eval scenario=occlusion tracker=triangulation_kalman
    cuetrack-eval sequence=PATH 'metrics=[position_error,coverage]' max_frames=100
    cuetrack-eval -m tracker=particle_filter,triangulation_kalman sequence=sim:walk,sim:fast seed=0,1
    cuetrack-eval -m experiment=paper hydra/launcher=joblib hydra.launcher.n_jobs=2

Every job of a sweep is composed and checked first (unknown tracker/cue/metric, missing sequence
folder, bad simulator setting, a value the tracker refuses: one line, exit 2), and simulated
scenes are rendered once into the cache. A multirun ends with ``cuetrack-report`` on its sweep
folder (``report.enabled=false`` to skip it). A job that fails while running fails alone: the
others run, the report marks it, and the command exits 1.

Parallel and cluster sweeps are Hydra launchers; the jobs are unchanged:

* locally: ``hydra/launcher=joblib hydra.launcher.n_jobs=N`` (hydra-joblib-launcher, in the
  ``test`` extras);
* Slurm: ``pip install hydra-submitit-launcher``, then ``hydra/launcher=submitit_slurm
  hydra.launcher.partition=P hydra.launcher.timeout_min=60 hydra.launcher.cpus_per_task=2``
  (``submitit_local`` runs the same thing on this machine);
* Ray: ``pip install hydra-ray-launcher``, then ``hydra/launcher=ray`` (a running cluster:
  ``hydra.launcher.ray.init.address=auto``).

On a cluster, put the runs folder (``CUETRACK_RUNS_DIR``), the simulator's cache and the sequence
folders on a file system every node sees: the checks and the scene rendering run on the launching
machine before any job is submitted, and the report is written there when every job has ended.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

from cuetrack.cli.common import cli_entry

_INFO_FLAGS = (
    "--help",
    "-h",
    "--version",
    "--hydra-help",
    "--info",
    "-i",
    "--cfg",
    "-c",
    "--shell-completion",
)


def _show(values: dict[str, Any], key: str, scale: float = 1.0, unit: str = "") -> str:
    value = values.get(key)
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{scale * value:.1f}{unit}"


def summary_line(values: dict[str, Any]) -> str:
    """The line a job prints: what ran, its errors, coverage, false-track time and speed."""

    def show(key: str, scale: float = 1.0, unit: str = "") -> str:
        return _show(values, key, scale, unit)

    parts = [
        f"mean error {show('mean_error_cm', unit=' cm')}",
        f"median {show('median_error_cm', unit=' cm')}",
        f"p95 {show('p95_error_cm', unit=' cm')}",
        f"capped {show('capped_error_cm', unit=' cm')}",
        f"coverage {show('coverage', 100.0, ' %')}",
    ]
    visible = values.get("visible_coverage")
    if visible is not None and math.isfinite(visible):  # the sequence says where the head is seen
        parts.append(f"visible {show('visible_coverage', 100.0, ' %')}")
    if values.get("has_groundtruth"):
        parts.append(
            f"false track {show('false_track_s', unit=' s')} "
            f"({show('false_track_share', 100.0, ' %')} of tracking)"
        )
    if values.get("n_invalid"):
        parts.append(f"{int(values['n_invalid'])} invalid frames")
    return (
        f"{values['tracker']} on {values['sequence']} (seed {values['seed']}): "
        f"{', '.join(parts)}, {show('fps')} frames/s"
    )


def evaluate(cfg: Any) -> None:
    """The Hydra task: run one job into its run folder.

    In a multirun a failing job fails alone: its status.json says why, one line goes to stderr,
    and the sweep goes on (the report marks the job; the command exits 1 at the end).
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from cuetrack.evaluation.job import METRICS_FILE, run_eval_job
    from cuetrack.evaluation.status import error_line, read_sweep

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    multirun = hydra_cfg.mode == RunMode.MULTIRUN
    sweep_id = job_num = None
    if multirun:
        sweep_id = (read_sweep(Path(str(hydra_cfg.sweep.dir))) or {}).get("sweep_id")
        job_num = int(hydra_cfg.job.num)
    try:
        values = run_eval_job(
            cfg,
            run_dir,
            overrides=list(hydra_cfg.overrides.task),
            sweep_id=sweep_id,
            job_num=job_num,
        )
    except Exception as exc:
        if not multirun:
            raise
        print(f"cuetrack: job {job_num} failed: {error_line(exc)} [{run_dir}]", file=sys.stderr)
        return
    if "skipped" in values:
        return
    print(f"{summary_line(values)} -> {run_dir / METRICS_FILE}")
    if values.get("interrupted"):
        print(f"cuetrack: interrupted; partial results in {run_dir}", file=sys.stderr)
        sys.exit(130)


@cli_entry
def main(argv: list[str] | None = None) -> None:
    from cuetrack.cli.common import disabled_plugins, fail, prepare_plugins, run_hydra_command
    from cuetrack.errors import CuetrackError
    from cuetrack.evaluation.sweep import SweepPlan, prepare_sweep

    argv = sys.argv[1:] if argv is None else list(argv)
    plan: SweepPlan | None = None
    if not any(a in _INFO_FLAGS or a.startswith("--cfg") for a in argv):
        try:
            prepare_plugins(disabled_plugins(argv))
            plan = prepare_sweep("eval", argv)
        except CuetrackError as exc:
            fail(str(exc))
        if plan is not None and len(plan.jobs) > 1:
            print(
                f"cuetrack: {len(plan.jobs)} jobs checked ({len(plan.scenes)} simulated scenes ready, "
                f"{len(plan.folders)} sequence folders, {len(plan.skipped)} skipped)",
                file=sys.stderr,
            )
    from cuetrack.evaluation import callback

    callback.PLANNED_JOBS = None if plan is None else plan.jobs
    run_hydra_command("eval", evaluate, argv)
    if callback.LAST_SWEEP is not None and callback.LAST_SWEEP.failed:
        sweep = callback.LAST_SWEEP
        fail(
            f"{sweep.failed} of {sweep.planned} jobs failed or did not finish; {sweep.where}",
            code=1,
        )


if __name__ == "__main__":  # pragma: no cover
    main()
