"""One eval job: a tracker on a sequence -> ``tracks.csv``, ``metrics.json``, ``config.yaml``.

The job first moves what an older run left in its folder into ``.stale/`` and writes
``status.json`` (``running``, a fresh run id: :mod:`cuetrack.evaluation.status`); it rewrites the
status when it ends, also when it fails or is interrupted.
"""

from __future__ import annotations

import logging
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from cuetrack.errors import CuetrackError
from cuetrack.evaluation import status as job_status
from cuetrack.evaluation.metrics_file import METRICS_FILE, write_metrics
from cuetrack.evaluation.sources import SequenceSpec, open_sequence, sequence_spec

log = logging.getLogger(__name__)

TRACKS_FILE = "tracks.csv"
CONFIG_FILE = "config.yaml"
VIDEO_FILE = "overlay.mp4"
#: A job's outputs: those of an older run in the same folder are moved aside before it starts.
TRACEBACK_FILE = "traceback.txt"
JOB_OUTPUTS = (
    METRICS_FILE,
    TRACKS_FILE,
    CONFIG_FILE,
    VIDEO_FILE,
    TRACEBACK_FILE,
    job_status.STATUS_FILE,
)
#: Prefix of a ``sequence`` value naming a scene family (``family:walk``, with ``scene_seed``).
FAMILY_PREFIX = "family:"


def family_of(cfg: Any) -> str | None:
    """The scene family of a job (``sequence=family:NAME``), else None."""
    value = str(cfg.get("sequence") or "")
    return value[len(FAMILY_PREFIX) :] if value.startswith(FAMILY_PREFIX) else None


def split_of(seed: int) -> str | None:
    """``"dev"``/``"heldout"`` of a scene seed (the simulator's rule), None if it has none."""
    import importlib

    try:  # the simulator's scene families (cuetrack.sim.families.split_of, the shared contract)
        families = importlib.import_module("cuetrack.sim.families")
    except ImportError:  # a simulator without scene families
        return None
    try:
        return str(families.split_of(int(seed)))
    except ValueError:
        return None


def identity(cfg: Any, spec: SequenceSpec, overrides: list[str]) -> dict[str, Any]:
    """The keys of metrics.json that say what ran."""
    family = family_of(cfg)
    out: dict[str, Any] = {
        "tracker": str(cfg.tracker.get("_name", "")),
        "sequence": spec.label,
        "sequence_path": None if spec.folder is None else str(spec.folder),
        "scenario": spec.label if spec.is_simulated else None,
        "scene_seed": spec.scene_seed if spec.is_simulated or family else None,
        "seed": int(cfg.seed),
        "overrides": " ".join(overrides),
        # A scene family's scene (sequence=family:NAME): which family and split it belongs to.
        **({"family": spec.family, "split": spec.split} if spec.family is not None else {}),
    }
    if family is not None:  # the contract with the simulator's families: label NAME@SEED
        out.update(
            sequence=f"{family}@{int(cfg.scene_seed)}",
            family=family,
            split=split_of(int(cfg.scene_seed)),
        )
    return out


def skip_message(spec: SequenceSpec) -> str:
    return (
        f"optional sequence {spec.folder} not found; skipping it (a real recording is imported "
        f"with: cuetrack-import caliscope SESSION cams=[0,1] out={spec.folder})"
    )


def no_truth_metrics(positions: np.ndarray, timestamps: np.ndarray) -> dict[str, float]:
    """Coverage-type metrics of a sequence without ground truth.

    The person is taken as present in every frame (true of the real recording), so ``coverage``
    is the share of frames with an estimate and the acquisition time is to the first estimate.
    """
    from cuetrack.evaluation.metrics import coverage_stats

    everywhere = np.zeros_like(positions)
    return coverage_stats(positions, everywhere, timestamps)


def run_eval_job(
    cfg: Any,
    run_dir: Path,
    overrides: list[str] | None = None,
    sweep_id: str | None = None,
    job_num: int | None = None,
) -> dict[str, Any]:
    """Run the job described by ``cfg`` (an ``EvalConfig`` node) and write its run folder.

    Parameters
    ----------
    cfg : EvalConfig node
    run_dir : Path
    overrides : list of str
        The job's overrides (recorded).
    sweep_id, job_num : optional
        The sweep this job belongs to (``sweep.json``) and its number in it (recorded in
        ``status.json``).

    Returns
    -------
    dict
        What was written to ``metrics.json``.

    Raises
    ------
    Exception
        Whatever stopped the job, after ``status.json`` says ``failed`` (or ``interrupted``).
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    overrides = list(overrides or [])
    moved = job_status.set_aside(run_dir, JOB_OUTPUTS)
    if moved is not None:
        print(
            f"cuetrack: warning: an older run's outputs in {run_dir} moved to {moved}",
            file=sys.stderr,
        )
    try:
        spec = sequence_spec(cfg)
        ident = identity(cfg, spec, overrides)
    except Exception:
        spec, ident = None, {"overrides": " ".join(overrides)}
    status = job_status.start_job(run_dir, ident, sweep_id, job_num)
    ids = {"run_id": status["run_id"], "sweep_id": sweep_id}
    try:
        values = _run(cfg, run_dir, overrides, ids)
    except KeyboardInterrupt:
        job_status.end_job(run_dir, status, job_status.INTERRUPTED, "interrupted (Ctrl-C)")
        raise
    except BaseException as exc:
        if not isinstance(exc, CuetrackError):  # a bug: keep its traceback beside the job
            (run_dir / TRACEBACK_FILE).write_text(traceback.format_exc(), encoding="utf-8")
        job_status.end_job(run_dir, status, job_status.FAILED, job_status.error_line(exc))
        raise
    if "skipped" in values:
        job_status.end_job(run_dir, status, job_status.SKIPPED, str(values["skipped"]))
    elif values.get("interrupted"):
        job_status.end_job(run_dir, status, job_status.INTERRUPTED, "interrupted (Ctrl-C)")
    else:
        job_status.end_job(run_dir, status, job_status.DONE)
    return values


def _run(cfg: Any, run_dir: Path, overrides: list[str], ids: dict[str, Any]) -> dict[str, Any]:
    from cuetrack.config.compose import build_tracker_for
    from cuetrack.evaluation.run_metrics import truth_track
    from cuetrack.evaluation.selection import build_metrics, run_metrics
    from cuetrack.evaluation.track_quality import (
        invalid_warning,
        read_visibility_columns,
        track_quality,
    )
    from cuetrack.io.rig_consistency import StereoConsistencyMonitor
    from cuetrack.io.tracks import TracksWriter, read_tracks
    from cuetrack.plugin_host.host import default_host
    from cuetrack.progress import progress_bar
    from cuetrack.runner import run_tracker

    started = time.perf_counter()
    (run_dir / CONFIG_FILE).write_text(
        f"# cuetrack-eval run {ids['run_id']}\n" + OmegaConf.to_yaml(cfg, resolve=True),
        encoding="utf-8",
    )
    spec = sequence_spec(cfg)
    ident = {**identity(cfg, spec, overrides), **ids}
    if spec.missing and spec.optional:
        message = skip_message(spec)
        log.warning(message)
        skipped = {**ident, "skipped": message}
        write_metrics(run_dir / METRICS_FILE, skipped)
        return skipped

    source = open_sequence(spec)
    if not spec.is_simulated and family_of(cfg) is None:
        ident["sequence"] = source.name
    ident["sequence_path"] = str(Path(source.path).resolve())
    registry = default_host().registry
    metrics = build_metrics(registry, cfg.metrics, cfg.get("metric_params"), seed=int(cfg.seed))
    tracker = build_tracker_for(cfg, source.rig)

    total = len(source)
    if cfg.max_frames is not None:
        total = min(total, int(cfg.max_frames))
    bar = progress_bar(
        total=total,
        enabled=bool(cfg.progress),
        desc=f"{ident['tracker']} on {ident['sequence']} (seed {cfg.seed})",
        unit="frame",
        leave=False,
    )
    tracks_path = run_dir / TRACKS_FILE
    monitor = StereoConsistencyMonitor(source.rig)  # faces that never triangulate: say why

    def on_estimate(frame: Any, estimate: Any) -> None:
        writer.write(frame.index, frame.timestamp, estimate)
        monitor.observe(frame, has_estimate=estimate.has_position)

    with TracksWriter(tracks_path) as writer:
        result = run_tracker(
            tracker,
            source,
            on_estimate=on_estimate,
            max_frames=cfg.max_frames,
            progress=bar.update,
        )
    bar.close()
    rig_warning = monitor.warning()
    if rig_warning:
        print(f"cuetrack: warning: {ident['sequence']}: {rig_warning}", file=sys.stderr)

    values: dict[str, Any] = dict(ident)
    truth = source.groundtruth
    values["has_groundtruth"] = truth is not None
    aligned = None
    if truth is not None:
        aligned = truth_track(result.frames, truth)
        values.update(
            run_metrics(metrics, result.frames, result.positions, aligned, result.timestamps)
        )
    else:
        values.update(no_truth_metrics(result.positions, result.timestamps))
    written = read_tracks(tracks_path)  # the state column as the file has it
    values.update(
        track_quality(
            result.timestamps,
            result.positions,
            states=list(written["state"]) if "state" in written else None,
            truth=aligned,
            visibility=read_visibility_columns(Path(source.path), result.frames),
        )
    )
    warning = invalid_warning(values, f"{ident['sequence']} ({ident['sequence_path']})")
    if warning:
        print(f"cuetrack: warning: {warning}", file=sys.stderr)
    values.update(
        {
            "fps": result.fps,
            "frames": len(result.frames),
            "estimate_fraction": result.estimate_fraction,
            "tracking_s": float(np.sum(result.step_seconds)),
            "interrupted": result.interrupted,
        }
    )
    if cfg.video and not result.interrupted:
        from cuetrack.viz.overlay import render_overlay_video

        render_overlay_video(
            source,
            tracks_path,
            run_dir / VIDEO_FILE,
            max_frames=cfg.max_frames,
            progress=bool(cfg.progress),
        )
    values["wall_s"] = time.perf_counter() - started
    write_metrics(run_dir / METRICS_FILE, values)
    return values
