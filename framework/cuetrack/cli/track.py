"""``cuetrack-track``: track one sequence (or the built-in default scene) and write tracks.csv.

Reads a sequence folder (``sequence=PATH``), the built-in simulated scene (``scenario=NAME``,
rendered once and cached) or live cameras (``source=cameras``); prints the error against the
ground truth where the sequence has one.

Examples::

    cuetrack-track                                   # built-in scene, default tracker
    cuetrack-track scenario=occlusion scene_seed=3 seed=1   # another scene; the tracker's seed
    cuetrack-track sequence=PATH tracker=triangulation_kalman output=tracks.csv
    cuetrack-track 'tracker.cues=[skin,body]' tracker.n_particles=1000
    cuetrack-track source=cameras source.devices=[0,1] source.calibration=calibration.yml record=DIR
    cuetrack-track viewer=rerun viewer.save=run.rrd  # a Rerun recording of the run
"""

from __future__ import annotations

import contextlib
import logging
import sys
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from cuetrack.cli.common import cli_entry
from cuetrack.config.compose import build_tracker_for
from cuetrack.errors import ConfigError

log = logging.getLogger(__name__)


def resolve_path(value: str) -> Path:
    """A user-given path, relative to the directory the command was started in."""
    from hydra.utils import to_absolute_path

    return Path(to_absolute_path(str(value)))


def open_source(cfg: Any) -> Any:
    """The source: live cameras (``source=cameras``), the sequence folder ``cfg.sequence`` or
    the built-in default scene; wrapped to save its frames when ``record=DIR`` is given."""
    source = _open_unrecorded_source(cfg)
    if cfg.get("record") is not None:
        from cuetrack.io.atomic import refuse_input_overlap
        from cuetrack.io.live_record import RecordingSource

        record = resolve_path(cfg.record)
        refuse_input_overlap(record, input_paths(source), "record=")
        max_frames = None if cfg.max_frames is None else int(cfg.max_frames)
        source = RecordingSource(
            source, record, overwrite=bool(cfg.overwrite), max_frames=max_frames
        )
    return source


def _open_unrecorded_source(cfg: Any) -> Any:
    from cuetrack.io.sequence import SequenceFolder

    kind = (cfg.get("source") or {}).get("kind", "sequence")
    if kind == "cameras":
        if cfg.sequence is not None:
            raise ConfigError("sequence=PATH and source=cameras exclude each other; drop one")
        from cuetrack.config.rigs import load_rig
        from cuetrack.io.live import open_camera_source

        source = open_camera_source(cfg.source, load_rig, resolve=resolve_path)
        print(f"cuetrack: {source.start_line()}", file=sys.stderr)
        return source
    if kind != "sequence":
        raise ConfigError(f"source.kind: unknown source '{kind}' (sequence, cameras)")
    if cfg.sequence is not None:
        return SequenceFolder(resolve_path(cfg.sequence))
    from cuetrack.sim import ensure_sequence

    if _given_on_command_line("seed") and not _given_on_command_line("scene_seed"):
        print(
            f"cuetrack: note: seed={cfg.seed} seeds the tracker; the scene's seed is "
            f"scene_seed={cfg.scene_seed} (the same names in every command)",
            file=sys.stderr,
        )
    path = ensure_sequence(cfg.scenario, seed=int(cfg.scene_seed), n_frames=cfg.n_frames)
    name = cfg.scenario.get("name", "scenario") if cfg.scenario is not None else "walk"
    print(
        f"cuetrack: built-in scene '{name}' (scene seed {cfg.scene_seed}) at {path}",
        file=sys.stderr,
    )
    return SequenceFolder(path)


def _given_on_command_line(key: str) -> bool:
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return False
    return any(o.lstrip("+~").partition("=")[0] == key for o in HydraConfig.get().overrides.task)


def input_paths(source: Any) -> list[Path]:
    """Files and folders ``source`` reads (a sequence folder, a calibration file)."""
    inner = getattr(source, "source", source)  # a RecordingSource wraps the real one
    paths = [getattr(inner, "path", None), getattr(inner, "calibration_path", None)]
    return [Path(p) for p in paths if p is not None]


def output_path(cfg: Any, run_dir: Path, inputs: Sequence[Path] = ()) -> Path:
    """The tracks file to write: refused (ConfigError/DataError) when it is or lies in an
    input, is a folder, exists without ``overwrite`` or has no folder."""
    from cuetrack.io.atomic import refuse_input_overlap

    if cfg.output is None:
        run_dir.mkdir(parents=True, exist_ok=True)
    path = resolve_path(cfg.output) if cfg.output is not None else run_dir / "tracks.csv"
    refuse_input_overlap(path, inputs, "output=")
    if path.is_dir():
        raise ConfigError(f"output '{path}' is a folder; give a file name such as tracks.csv")
    if path.exists() and not cfg.overwrite:
        raise ConfigError(f"output '{path}' exists; choose another output= or pass overwrite=true")
    if not path.parent.is_dir():
        raise ConfigError(f"output '{path}': folder {path.parent} does not exist")
    return path


def summarise(result: Any, source: Any) -> list[str]:
    """Lines of the run summary: estimates, speed and, with ground truth, the error."""
    from cuetrack.evaluation.run_metrics import evaluate_run

    lines = [
        f"frames: {len(result.frames)}   with estimate: {100 * result.estimate_fraction:.1f} %   "
        f"speed: {result.fps:.1f} frames/s (tracking step only)"
    ]
    gt = getattr(source, "groundtruth", None)
    if gt is not None and len(gt) == 0:
        lines.append("ground truth: header only (no frame with a head); no error to report")
    elif gt is not None:
        m = evaluate_run(result.frames, result.positions, gt, result.timestamps)
        lines.append(
            f"error vs ground truth: mean {m['mean_error_cm']:.1f} cm, median {m['median_error_cm']:.1f} cm, "
            f"p95 {m['p95_error_cm']:.1f} cm, coverage {100 * m['coverage']:.1f} %"
        )
    skipped = getattr(source, "skipped_images", 0)
    if skipped:
        lines.append(f"unreadable images skipped: {skipped}")
    from cuetrack.io.camera_health import fault_summary

    faults = fault_summary(result.camera_faults)
    if faults:
        lines.append(faults)
    if getattr(source, "dropped_frames", None) is not None:  # a live source
        lines.append(source.live_report())
        if hasattr(source, "latency_report"):
            lines.append(source.latency_report())
    if getattr(source, "recorded_frames", None) is not None:
        lines.append(f"recorded: {source.recorded_frames} frames in {source.path}")
    return lines


def _estimated(
    writer: Any, live_source: Any, frame: Any, estimate: Any, viewer: Any, tracker: Any
) -> None:
    writer.write(frame.index, frame.timestamp, estimate)
    if live_source is not None:
        live_source.estimate_done(frame.index)  # before the viewer: latency is the tracker's
    if viewer is not None:
        viewer.log(frame, estimate, tracker)


def open_viewer(cfg: Any, rig: Any) -> Any:
    """The viewer of ``viewer=...`` (:class:`~cuetrack.viz.rerun_viewer.RerunViewer`), or None.

    Nothing is imported for ``viewer=none``; ``viewer.save`` is checked like ``output``.
    """
    params: Any = cfg.get("viewer") or {}
    kind = params.get("kind", "none")
    if kind == "none":
        return None
    if kind != "rerun":
        raise ConfigError(f"viewer.kind: unknown viewer '{kind}' (none, rerun)")
    from cuetrack.viz.rerun_config import RerunViewerConfig
    from cuetrack.viz.rerun_viewer import RerunViewer

    save = None
    if params.save is not None:
        save = resolve_path(params.save)
        if save.suffix != ".rrd":
            raise ConfigError(f"viewer.save '{save}': a Rerun recording ends in .rrd")
        if save.exists() and not cfg.overwrite:
            raise ConfigError(
                f"viewer.save '{save}' exists; choose another viewer.save= or pass overwrite=true"
            )
        if not save.parent.is_dir():
            raise ConfigError(f"viewer.save '{save}': folder {save.parent} does not exist")
    spawn = params.spawn if params.spawn is not None else save is None
    config = RerunViewerConfig(
        images=bool(params.images),
        jpeg_quality=int(params.jpeg_quality),
        max_particles=int(params.max_particles),
        trail_frames=int(params.trail_frames),
    )
    return RerunViewer(rig, config, save=save, spawn=bool(spawn))


def warm_up(tracker: Any, source: Any) -> None:
    """Pay a tracker's one-off costs (compiled kernels loaded, cascades and models read, caches
    built) before the cameras' clock starts: step it twice on a first frame, then reset it.

    Without this the first live step takes seconds while the cameras keep delivering, and those
    frames are dropped (52 of 180 of a 12 s run at 15 fps). The reset tracker starts from
    nothing; its random stream has moved on, which matters little here: which frames a real-time
    run gets depends on timing anyway.
    """
    import time

    from cuetrack.interfaces import Frame

    started = time.perf_counter()
    frame = source.first_frame()
    tracker.step(frame)
    tracker.step(Frame(1, 1.0 / source.fps, frame.images))
    tracker.reset()
    log.info("tracker warmed up in %.1f s", time.perf_counter() - started)


def write_live_summary(path: Path, source: Any, lines: list[str]) -> None:
    """``live.json`` in the run folder: calibration, frames delivered / dropped, latency."""
    import json

    from cuetrack.io.atomic import atomic_write_text

    summary = dict(source.live_summary(), summary=lines)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(summary, indent=2, allow_nan=True) + "\n")


@contextlib.contextmanager
def one_line_warnings() -> Iterator[None]:
    """Show data warnings (:class:`~cuetrack.io.sequence.SequenceWarning`: an unreadable image,
    a short video, grey images) as one ``cuetrack: warning: <message>`` line each; they are about
    the user's files, so the source line Python would show is noise. Other warnings are unchanged.
    """
    from cuetrack.io.camera_health import CameraFaultWarning
    from cuetrack.io.sequence import SequenceWarning

    with warnings.catch_warnings():  # restores showwarning on exit
        show_default = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, (SequenceWarning, CameraFaultWarning)):
                print(f"cuetrack: warning: {' '.join(str(message).split())}", file=sys.stderr)
            else:
                show_default(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def track(cfg: Any) -> None:
    with one_line_warnings():
        _track(cfg)


def _track(cfg: Any) -> None:
    from hydra.core.hydra_config import HydraConfig

    from cuetrack.io.atomic import output_lock

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    source = open_source(cfg)
    out = output_path(cfg, run_dir, input_paths(source))
    with contextlib.ExitStack() as locks:  # one run per output: a second one refuses at once
        locks.enter_context(output_lock(out))
        if getattr(source, "recorded_frames", None) is not None:
            locks.enter_context(output_lock(source.path))
        _track_into(cfg, source, out, run_dir)


def _track_into(cfg: Any, source: Any, out: Path, run_dir: Path) -> None:
    from cuetrack.io.camera_health import CameraHealthConfig
    from cuetrack.io.rig_consistency import StereoConsistencyMonitor
    from cuetrack.io.sequence import SequenceWarning
    from cuetrack.io.tracks import TracksWriter
    from cuetrack.progress import progress_bar
    from cuetrack.runner import run_tracker

    tracker = build_tracker_for(cfg, source.rig)
    live = hasattr(source, "estimate_done")
    if live and source.realtime:
        warm_up(tracker, source)
    viewer = open_viewer(cfg, source.rig)  # last: a failure before the run leaves no recording
    total = len(source) if hasattr(source, "__len__") else None
    if cfg.max_frames is not None and total is not None:
        total = min(total, int(cfg.max_frames))
    bar = progress_bar(
        total=total, enabled=bool(cfg.progress), desc=f"tracking {source.name}", unit="frame"
    )
    # Rows go to a temporary file beside `out`, renamed to `out` when the run is complete: an
    # earlier file at `out` is replaced only then. Without overwrite the rename refuses a file
    # that appeared meanwhile (two runs started in the same second share a run folder).
    writer = TracksWriter(out, exclusive=not cfg.overwrite)
    monitor = StereoConsistencyMonitor(source.rig)

    def on_estimate(frame: Any, estimate: Any) -> None:
        _estimated(writer, source if live else None, frame, estimate, viewer, tracker)
        monitor.observe(frame, has_estimate=estimate.has_position)

    try:
        result = run_tracker(
            tracker,
            source,
            on_estimate=on_estimate,
            max_frames=cfg.max_frames,
            progress=bar.update,
            camera_health=CameraHealthConfig(**cfg.camera_health),
        )
        existed = out.exists()
        # An interrupt (Ctrl-C: how a live session ends) keeps the rows so far at `out` when
        # there is nothing there to lose; an earlier output is only replaced by a complete run.
        if not result.interrupted or (writer.n_rows and not existed):
            writer.commit()  # no frames (max_frames=0): the header alone
    except BaseException:
        if viewer is not None:
            viewer.abandon()
        raise
    finally:
        writer.close()
    recording = viewer.close() if viewer is not None else None
    bar.close()
    rig_warning = monitor.warning()
    if rig_warning is not None:
        warnings.warn(rig_warning, SequenceWarning, stacklevel=1)
    lines = summarise(result, source)
    for line in lines:
        print(line)
    if live:
        write_live_summary(run_dir / "live.json", source, lines)
    if recording is not None:
        print(f"viewer: {recording} (open it with: rerun {recording})")
    if result.interrupted:
        if not writer.n_rows:
            where = f"no rows written; {out} {'untouched' if existed else 'not written'}"
        elif writer.partial_path is not None:  # not committed: an earlier output is kept
            where = f"the {writer.n_rows} rows so far are in {writer.partial_path}; {out} untouched"
        else:
            where = f"the {writer.n_rows} rows so far are in {out}"
        print(f"cuetrack: interrupted; {where}", file=sys.stderr)
        sys.exit(130)
    print(f"tracks: {out}")


@cli_entry
def main(argv: list[str] | None = None) -> None:
    from cuetrack.cli.common import run_hydra_command

    run_hydra_command("track", track, argv)


if __name__ == "__main__":  # pragma: no cover
    main()
