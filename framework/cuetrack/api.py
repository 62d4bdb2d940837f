"""cuetrack from Python: open a sequence, compose a tracker, track, evaluate.

The same registry, Hydra composition and checks as the command line: a key ``cuetrack-track``
refuses is refused here with the same one-line message, raised as
:class:`~cuetrack.errors.ConfigError` (a config key or value) or
:class:`~cuetrack.errors.DataError` (a file), both :class:`~cuetrack.errors.CuetrackError`::

    import cuetrack

    seq = cuetrack.open_sequence("sim:walk")        # a folder, sim:NAME or family:NAME
    tracker = cuetrack.compose_tracker(["tracker.n_particles=800"], rig=seq.rig)
    for est in tracker.track(seq):                  # one estimate per frame
        print(est.frame, est.state, est.position)
    result = tracker.run(seq, output="tracks.csv")  # every frame at once, tracks.csv written
    print(cuetrack.evaluate(result, seq)["mean_error_cm"])

See docs/how-to/use-the-python-api.md.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cuetrack.errors import ConfigError, DataError
from cuetrack.interfaces import Estimate, Tracker

if TYPE_CHECKING:  # pragma: no cover
    from cuetrack.geometry.rig import Rig
    from cuetrack.io.sequence import SequenceFolder

__all__ = [
    "ComposedTracker",
    "TrackResult",
    "TrackedFrame",
    "compose_tracker",
    "evaluate",
    "open_sequence",
]

#: Keys of the track command's config that :func:`compose_tracker` takes (the rest belong to
#: a run: the sequence, the output, the viewer...).
TRACKER_KEYS = ("tracker", "seed", "camera_health", "plugins")


def open_sequence(
    spec: str | os.PathLike[str],
    *,
    scene_seed: int = 0,
    n_frames: int | None = None,
    width: int | None = None,
    height: int | None = None,
) -> SequenceFolder:
    """A sequence to track: a sequence folder, or a simulated scene rendered once (cached).

    Parameters
    ----------
    spec : str or path-like
        A sequence folder (docs/reference/formats.md); ``"sim:NAME"`` for the simulator's scenario
        ``NAME`` (``conf/scenario``, or a scenario YAML file); ``"family:NAME"`` for scene
        ``scene_seed`` of a scene family (docs/reference/scene-families.md). The same values as
        ``cuetrack-eval sequence=...``.
    scene_seed : int
        Seed of a simulated scene (the command lines' ``scene_seed``); not for a folder.
    n_frames : int, optional
        Frames of a simulated scene (None: the scenario's own length); not for a folder.
    width, height : int, optional
        Image size of a simulated scene in pixels (None: the simulator's 640 x 480; the field
        of view stays the same); not for a folder.

    Returns
    -------
    SequenceFolder
        Iterable of :class:`~cuetrack.interfaces.Frame` (two ``(H, W, 3)`` uint8 BGR images
        each), with ``rig``, ``fps``, ``timestamps`` ``(F,)`` and ``groundtruth`` (or None).

    Raises
    ------
    ConfigError
        An unknown scenario or family, a scene seed in no split, settings for a folder.
    DataError
        A folder that is not a readable sequence (names the file at fault).
    """
    from omegaconf import OmegaConf

    from cuetrack.config.given_keys import SIMULATED_PREFIXES
    from cuetrack.evaluation.sources import open_sequence as open_spec
    from cuetrack.evaluation.sources import sequence_spec

    text = os.fspath(spec)
    if not text:
        raise ConfigError("open_sequence: give a sequence folder, sim:NAME or family:NAME")
    simulated = text.startswith(SIMULATED_PREFIXES)
    settings = {"width": width, "height": height}
    if not simulated and (scene_seed != 0 or n_frames is not None or width or height):
        given = "scene_seed" if scene_seed != 0 else "n_frames" if n_frames else "width/height"
        raise ConfigError(
            f"open_sequence('{text}'): {given} applies to simulated scenes (sim:NAME, "
            f"family:NAME), not to a folder"
        )
    if isinstance(scene_seed, bool) or not isinstance(scene_seed, int) or scene_seed < 0:
        raise ConfigError(f"scene_seed={scene_seed!r}: must be a non-negative integer")
    cfg = OmegaConf.create(
        {
            "sequence": text,
            "scene_seed": scene_seed,
            "n_frames": n_frames,
            "scene": {k: v for k, v in settings.items() if v is not None},
        }
    )
    sequence: SequenceFolder = open_spec(sequence_spec(cfg))
    return sequence


@dataclass(frozen=True)
class TrackedFrame:
    """The tracker's estimate of one frame (one row of tracks.csv).

    Attributes
    ----------
    frame : int
        Frame index in the sequence.
    timestamp : float
        Seconds.
    state : str
        ``detecting``, ``tracking`` or ``lost`` (the particle filter; other trackers may differ).
    position : (3,) float64
        Head centre, metres, left-camera coordinates; NaN without an estimate.
    estimate : Estimate
        Everything the tracker reported (velocity ``(3,)``, radius, N_eff, extra values).
    step_seconds : float
        Time spent in the tracker's step.
    """

    frame: int
    timestamp: float
    state: str
    position: np.ndarray
    estimate: Estimate
    step_seconds: float = float("nan")

    @property
    def has_position(self) -> bool:
        """The tracker placed the head in this frame."""
        return bool(np.all(np.isfinite(self.position)))


@dataclass
class TrackResult:
    """A whole run (:meth:`ComposedTracker.run`).

    Attributes
    ----------
    frames : (F,) int64
    timestamps : (F,) float64
    positions : (F, 3) float64
        NaN where the tracker had no estimate.
    states : list of str
        ``F`` entries.
    step_seconds : (F,) float64
        Time of each tracker step.
    output : Path or None
        The tracks.csv written (None if none was asked for).
    """

    frames: np.ndarray
    timestamps: np.ndarray
    positions: np.ndarray
    states: list[str]
    step_seconds: np.ndarray
    output: Path | None = None

    @property
    def fps(self) -> float:
        """Frames per second of the tracker's steps (decoding excluded); NaN without frames."""
        total = float(np.sum(self.step_seconds))
        return float(len(self.frames) / total) if total > 0 else float("nan")


@dataclass
class ComposedTracker:
    """A tracker configuration composed by :func:`compose_tracker`; builds a fresh tracker for
    each run, so the same seed gives the same estimates on every call.

    Attributes
    ----------
    name : str
        Registry name of the tracker (``particle_filter``, ``triangulation_kalman``...).
    seed : int
        The tracker's seed (every random stream derives from it).
    config : DictConfig
        The composed ``tracker`` node (``cuetrack-track --cfg job`` shows the same).
    camera_health : dict
        Thresholds of the camera-health check run on every frame (``camera_health.*``).
    """

    name: str
    seed: int
    config: Any
    camera_health: dict[str, Any] = field(default_factory=dict)

    def build(self, rig: Rig) -> Tracker:
        """A new tracker object for ``rig`` (what ``cuetrack-track`` steps through the frames).

        Raises
        ------
        ConfigError
            A value the tracker refuses (``tracker.n_particles=0``), naming the key.
        """
        from cuetrack.config.build import BuildContext, build_tracker
        from cuetrack.plugin_host.host import default_host

        context = BuildContext(registry=default_host().registry, rig=rig, seed=self.seed)
        tracker: Tracker = build_tracker(self.config, context)
        return tracker

    def track(
        self,
        sequence: Any,
        *,
        output: str | os.PathLike[str] | None = None,
        overwrite: bool = False,
        max_frames: int | None = None,
    ) -> Iterator[TrackedFrame]:
        """Track ``sequence`` frame by frame: yields one :class:`TrackedFrame` per frame.

        Parameters
        ----------
        sequence : SequenceFolder or iterable of Frame with a ``rig``
            What :func:`open_sequence` returns (or any source with a ``rig``).
        output : path-like, optional
            Write tracks.csv there (docs/reference/formats.md). Rows go to a temporary file
            beside it, renamed when the last frame is done: stopping early leaves an earlier
            file untouched and the rows so far under a ``.partial-`` name.
        overwrite : bool
            Allow replacing an existing ``output``.
        max_frames : int, optional
            Stop after this many frames.

        Raises
        ------
        ConfigError
            A bad ``output`` (exists, a folder, inside the sequence) or ``max_frames``.
        """
        from cuetrack.io.camera_health import CameraHealth, CameraHealthConfig

        rig = getattr(sequence, "rig", None)
        if rig is None:
            raise ConfigError("track: the sequence has no rig; open it with cuetrack.open_sequence")
        if max_frames is not None and (isinstance(max_frames, bool) or max_frames < 0):
            raise ConfigError(f"max_frames={max_frames!r}: must be a non-negative integer")
        writer = _tracks_writer(output, overwrite, sequence)
        tracker = self.build(rig)
        health = CameraHealth(CameraHealthConfig(**self.camera_health))
        done = 0
        try:
            for frame in sequence:
                if max_frames is not None and done >= max_frames:
                    break
                frame = health.check(frame)
                started = time.perf_counter()
                estimate = tracker.step(frame)
                seconds = time.perf_counter() - started
                if writer is not None:
                    writer.write(frame.index, frame.timestamp, estimate)
                done += 1
                yield TrackedFrame(
                    frame=int(frame.index),
                    timestamp=float(frame.timestamp),
                    state=str(estimate.state),
                    position=np.asarray(estimate.position, dtype=np.float64).reshape(3),
                    estimate=estimate,
                    step_seconds=seconds,
                )
            if writer is not None:
                writer.commit()
        finally:
            if writer is not None:
                writer.close()

    def run(
        self,
        sequence: Any,
        *,
        output: str | os.PathLike[str] | None = None,
        overwrite: bool = False,
        max_frames: int | None = None,
    ) -> TrackResult:
        """Track every frame of ``sequence`` (see :meth:`track`) and return the whole run."""
        rows = list(self.track(sequence, output=output, overwrite=overwrite, max_frames=max_frames))
        return TrackResult(
            frames=np.asarray([r.frame for r in rows], dtype=np.int64),
            timestamps=np.asarray([r.timestamp for r in rows], dtype=np.float64),
            positions=np.asarray([r.position for r in rows], dtype=np.float64).reshape(-1, 3),
            states=[r.state for r in rows],
            step_seconds=np.asarray([r.step_seconds for r in rows], dtype=np.float64),
            output=None if output is None else Path(output),
        )


def _tracks_writer(output: str | os.PathLike[str] | None, overwrite: bool, sequence: Any) -> Any:
    """A :class:`~cuetrack.io.tracks.TracksWriter` for ``output`` after the command's checks."""
    if output is None:
        return None
    from cuetrack.io.atomic import refuse_input_overlap
    from cuetrack.io.tracks import TracksWriter

    path = Path(output).absolute()
    refuse_input_overlap(path, [getattr(sequence, "path", None)], "output=")
    if path.is_dir():
        raise ConfigError(f"output '{path}' is a folder; give a file name such as tracks.csv")
    if path.exists() and not overwrite:
        raise ConfigError(f"output '{path}' exists; choose another output or pass overwrite=True")
    if not path.parent.is_dir():
        raise ConfigError(f"output '{path}': folder {path.parent} does not exist")
    return TracksWriter(path, exclusive=not overwrite)


def compose_tracker(
    overrides: Sequence[str] = (),
    *,
    name: str | None = None,
    seed: int | None = None,
    rig: Rig | None = None,
    disable_plugins: Sequence[str] = (),
) -> ComposedTracker:
    """Compose a tracker from the installed plugins and ``conf/``, as ``cuetrack-track`` does.

    Parameters
    ----------
    overrides : sequence of str
        ``key=value`` overrides as on the command line: ``tracker=NAME``, ``tracker.*``,
        ``seed=N``, ``camera_health.*`` (``"tracker.n_particles=800"``,
        ``"tracker.cues=[skin,body]"``).
    name : str, optional
        The tracker (the same as ``tracker=NAME``; default ``particle_filter``).
    seed : int, optional
        The tracker's seed (the same as ``seed=N``; default 0).
    rig : Rig, optional
        Build a tracker for this rig now, so that a value the tracker itself refuses fails here
        rather than in :meth:`ComposedTracker.track` (which builds one for the sequence's rig).
    disable_plugins : sequence of str
        Plugins not to load (``plugins.disable``); they add to ``CUETRACK_DISABLE_PLUGINS``.

    Returns
    -------
    ComposedTracker

    Raises
    ------
    ConfigError
        A misspelt or renamed key, a wrong type, an unknown component, a parameter of a
        component the tracker does not use, a key that is not the tracker's: one line, the same
        as the command line's.
    """
    from dataclasses import fields

    from cuetrack.config.compose import compose_config
    from cuetrack.config.given_keys import override_key
    from cuetrack.config.schemas import TrackConfig
    from cuetrack.config.store import store_schemas
    from cuetrack.plugin_host.host import default_host

    run_keys = {f.name for f in fields(TrackConfig)} - set(TRACKER_KEYS)
    job = [str(o) for o in overrides]
    for override in job:
        key = override_key(override)
        top = key.split(".")[0].split("/")[0]
        if top in TRACKER_KEYS:
            continue
        if top in run_keys:
            where = "a run's (cuetrack.open_sequence, ComposedTracker.track)"
        else:
            where = f"unknown (tracker.{override}?)"
        raise ConfigError(
            f"compose_tracker: {override}: not a tracker key, {where}; compose_tracker takes "
            f"tracker=NAME, tracker.*, seed, camera_health.*, plugins.disable"
        )
    if name is not None:
        given = [o for o in job if override_key(o) == "tracker"]
        if given and given[-1] != f"tracker={name}":
            raise ConfigError(f"compose_tracker: name={name!r} and {given[-1]} both given")
        job.insert(0, f"tracker={name}")
    if seed is not None:
        if any(override_key(o) == "seed" for o in job):
            raise ConfigError(f"compose_tracker: seed={seed} and a seed= override both given")
        job.append(f"seed={seed}")
    if disable_plugins:
        job.append(f"plugins.disable=[{','.join(disable_plugins)}]")
    host = default_host(disable_plugins)
    store_schemas(host.registry)
    cfg = compose_config("track", job)
    composed = ComposedTracker(
        name=str(cfg.tracker.get("_name")),
        seed=int(cfg.seed),
        config=cfg.tracker,
        camera_health=dict(cfg.camera_health),
    )
    if rig is not None:
        composed.build(rig)
    return composed


def evaluate(tracks: TrackResult | str | os.PathLike[str], sequence: Any) -> dict[str, float]:
    """The accuracy of a run against the sequence's ground truth (the keys of metrics.json).

    Parameters
    ----------
    tracks : TrackResult or path-like
        A run (:meth:`ComposedTracker.run`) or a tracks.csv file (any tool's, formats.md).
    sequence : SequenceFolder
        The sequence tracked, with its ``groundtruth.csv``.

    Returns
    -------
    dict of str to float
        ``mean_error_cm``, ``median_error_cm``, ``p95_error_cm``, ``coverage``, the paper's
        Table 1 split, CLEAR MOT (``mota``, ``motp_cm``)...

    Raises
    ------
    DataError
        The sequence has no ground truth, or the tracks file is unreadable.
    """
    from cuetrack.evaluation.run_metrics import evaluate_run

    truth = getattr(sequence, "groundtruth", None)
    if truth is None:
        where = getattr(sequence, "path", "the sequence")
        raise DataError(f"{where}: no groundtruth.csv; nothing to evaluate against")
    if isinstance(tracks, TrackResult):
        frames, positions, times = tracks.frames, tracks.positions, tracks.timestamps
    else:
        from cuetrack.io.tracks import read_tracks

        columns = read_tracks(tracks)
        frames = np.asarray(columns["frame"], dtype=np.int64)
        positions = np.stack([columns[c] for c in ("x", "y", "z")], axis=1).astype(np.float64)
        times = np.asarray(columns["t"], dtype=np.float64)
    return evaluate_run(frames, positions, truth, times)
