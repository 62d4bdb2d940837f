"""One eval job: a tracker on a sequence -> ``tracks.csv``, ``metrics.json``, ``config.yaml``."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from cuetrack.evaluation.metrics_file import METRICS_FILE, write_metrics
from cuetrack.evaluation.sources import SequenceSpec, open_sequence, sequence_spec

log = logging.getLogger(__name__)

TRACKS_FILE = "tracks.csv"
CONFIG_FILE = "config.yaml"
VIDEO_FILE = "overlay.mp4"


def identity(cfg: Any, spec: SequenceSpec, overrides: list[str]) -> dict[str, Any]:
    """The keys of metrics.json that say what ran."""
    return {
        "tracker": str(cfg.tracker.get("_name", "")),
        "sequence": spec.label,
        "sequence_path": None if spec.folder is None else str(spec.folder),
        "scenario": spec.label if spec.is_simulated else None,
        "scene_seed": spec.scene_seed if spec.is_simulated else None,
        "seed": int(cfg.seed),
        "overrides": " ".join(overrides),
        # A scene family's scene (sequence=family:NAME): which family and split it belongs to.
        **({"family": spec.family, "split": spec.split} if spec.family is not None else {}),
    }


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


def run_eval_job(cfg: Any, run_dir: Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Run the job described by ``cfg`` (an ``EvalConfig`` node) and write its run folder.

    Returns
    -------
    dict
        What was written to ``metrics.json``.
    """
    from cuetrack.cli.track import build_tracker_for
    from cuetrack.evaluation.run_metrics import truth_track
    from cuetrack.evaluation.selection import build_metrics, run_metrics
    from cuetrack.io.tracks import TracksWriter
    from cuetrack.plugin_host.host import default_host
    from cuetrack.progress import progress_bar
    from cuetrack.runner import run_tracker

    started = time.perf_counter()
    run_dir.mkdir(parents=True, exist_ok=True)
    overrides = list(overrides or [])
    (run_dir / CONFIG_FILE).write_text(OmegaConf.to_yaml(cfg, resolve=True), encoding="utf-8")
    spec = sequence_spec(cfg)
    ident = identity(cfg, spec, overrides)
    if spec.missing and spec.optional:
        message = skip_message(spec)
        log.warning(message)
        values = {**ident, "skipped": message}
        write_metrics(run_dir / METRICS_FILE, values)
        return values

    source = open_sequence(spec)
    if not spec.is_simulated:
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
    with TracksWriter(tracks_path) as writer:
        result = run_tracker(
            tracker,
            source,
            on_estimate=lambda f, e: writer.write(f.index, f.timestamp, e),
            max_frames=cfg.max_frames,
            progress=bar.update,
        )
    bar.close()

    values: dict[str, Any] = dict(ident)
    truth = source.groundtruth
    values["has_groundtruth"] = truth is not None
    if truth is not None:
        aligned = truth_track(result.frames, truth)
        values.update(
            run_metrics(metrics, result.frames, result.positions, aligned, result.timestamps)
        )
    else:
        values.update(no_truth_metrics(result.positions, result.timestamps))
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
