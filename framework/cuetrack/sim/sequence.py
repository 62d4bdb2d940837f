"""Rendering a scenario into a sequence folder (formats.md), and the cache of built-in scenes."""

from __future__ import annotations

import logging
import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from cuetrack.errors import ConfigError
from cuetrack.progress import progress_bar
from cuetrack.sim.config import compose_config, config_hash, validate
from cuetrack.sim.render import RenderedFrame
from cuetrack.sim.schema import ScenarioConfig, SimulateConfig
from cuetrack.sim.source import SimulatedSource

log = logging.getLogger(__name__)

#: Optional extra file of a simulated sequence: per-frame visibility of the tracked head.
VISIBILITY_FILE = "visibility.csv"
VISIBILITY_HEADER = (
    "frame,visible_left,visible_right,pixels_left,pixels_right,facing,"
    "face_width_left,face_width_right,frontal_left,frontal_right"
)
#: A face is frontal to a camera when turned within this angle of it (degrees) ...
FRONTAL_ANGLE = 30.0
#: ... and at least this fraction of the head is visible in that image.
FRONTAL_VISIBLE = 0.5


def visibility_row(source: SimulatedSource, index: int, rendered: RenderedFrame) -> str:
    """One line of visibility.csv: the tracked head's visible fraction and pixels per camera,
    how much it faces the left camera, its projected face width (pixels, 0 where no pixel of
    the head is visible) and whether the face is frontal to each camera (1/0)."""
    t = source.timestamp(index)
    fractions = [
        rendered.head_pixels[c] / rendered.head_area[c] if rendered.head_area[c] else 0.0
        for c in range(2)
    ]
    widths = source.scene.face_widths(t)
    cos_frontal = np.cos(np.deg2rad(FRONTAL_ANGLE))
    frontal = [
        int(source.scene.facing(t, c) >= cos_frontal and fractions[c] >= FRONTAL_VISIBLE)
        for c in range(2)
    ]
    widths = np.where(rendered.head_pixels > 0, widths, 0.0)
    return (
        f"{index},{fractions[0]:.4f},{fractions[1]:.4f},{rendered.head_pixels[0]},"
        f"{rendered.head_pixels[1]},{source.scene.facing(t):.4f},"
        f"{widths[0]:.1f},{widths[1]:.1f},{frontal[0]},{frontal[1]}"
    )


def render_sequence(
    config: SimulateConfig | SimulatedSource,
    out_dir: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    progress: bool | None = None,
    on_frame: Callable[[int, RenderedFrame], None] | None = None,
) -> Path:
    """Render ``config`` into the sequence folder ``out_dir``.

    Writes ``calibration.yml``, ``left/`` and ``right/`` (PNG), ``sequence.yml``,
    ``timestamps.csv``, ``groundtruth.csv`` (head centre and radius of every frame, left-camera
    metres) and ``visibility.csv`` (an optional extra, :func:`visibility_row`: the fraction and
    number of the head's pixels visible per image, how much the head faces the left camera, the
    projected face width and whether the face is frontal, per camera).

    A ``missing`` camera fault is written as a zero-byte image file: readers see an unreadable
    frame, as from a real camera that dropped it.

    Parameters
    ----------
    config : SimulateConfig or SimulatedSource
        What to render (a source is reused as it is, with its renderer's background).
    out_dir : path-like
    overwrite : bool
        Replace a sequence already in ``out_dir``.
    progress : bool or None
        Progress bar on a terminal; None: ``config.progress``.
    on_frame : callable, optional
        Called with ``(frame_index, RenderedFrame)`` after each frame is written (label images,
        head visibility), for checks and extra outputs.

    Returns
    -------
    Path
        ``out_dir``.
    """
    from cuetrack.io.sequence_writer import SequenceWriter

    if isinstance(config, SimulatedSource):
        source = config
        config = source.config
    else:
        validate(config)
        source = SimulatedSource(config)
    out = Path(out_dir)
    show = config.progress if progress is None else progress
    bar = progress_bar(
        total=len(source), enabled=show, desc=f"rendering {source.name}", unit="frame"
    )
    missing: list[Path] = []
    rows = [VISIBILITY_HEADER]
    try:
        # PNG level 1: sensor noise leaves little to compress, level 3 is 2 % smaller, 50 % slower.
        with SequenceWriter(
            out,
            source.rig,
            source.fps,
            source.name,
            source.description or None,
            overwrite=overwrite,
            png_compression=1,
        ) as writer:
            for index in range(len(source)):
                rendered = source.render(index)
                images = source.images(index, rendered)
                for camera, image in enumerate(images):
                    if image is None:
                        missing.append(out / ("left", "right")[camera] / f"{index:06d}.png")
                filled = [
                    img if img is not None else rendered.images[c] * 0
                    for c, img in enumerate(images)
                ]
                writer.write(index, filled, source.timestamp(index))
                truth = source.truth_at(index)
                assert truth is not None
                writer.write_truth(index, truth[:3], float(truth[3]))
                rows.append(visibility_row(source, index, rendered))
                if on_frame is not None:
                    on_frame(index, rendered)
                bar.update(1)
            # Into the writer's partial folder: the sequence is swapped into place complete.
            writer.flush()
            for path in missing:
                (writer.folder / path.relative_to(out)).write_bytes(b"")
            from cuetrack.io.atomic import atomic_write_text

            atomic_write_text(writer.folder / VISIBILITY_FILE, "\n".join(rows) + "\n")
    finally:
        bar.close()
    return out


def default_cache_dir() -> Path:
    """``$CUETRACK_CACHE`` or ``~/.cache/cuetrack``."""
    env = os.environ.get("CUETRACK_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "cuetrack"


def cache_key(config: SimulateConfig) -> str:
    """Folder name of a rendered config in the cache: scenario, seed and a config hash."""
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in config.scenario.name)
    return f"{safe}-seed{config.seed}-{config_hash(config)[:16]}"


def ensure_sequence(
    scenario: str | os.PathLike[str] | ScenarioConfig | dict | DictConfig = "walk",
    seed: int = 0,
    n_frames: int | None = None,
    cache_dir: str | os.PathLike[str] | None = None,
    **overrides: Any,
) -> Path:
    """The sequence folder of a scenario, rendered once and then reused.

    The folder lives in ``cache_dir`` (default :func:`default_cache_dir`) under a name that
    hashes the full config (and the renderer version), so any change renders a new folder. The
    render goes to a temporary folder that is renamed when complete: a reader never sees half a
    sequence, and concurrent callers both end up with one complete folder.

    Parameters
    ----------
    scenario, seed, n_frames, **overrides
        As :func:`cuetrack.sim.config.compose_config`.
    cache_dir : path-like, optional

    Returns
    -------
    Path
        The sequence folder.
    """
    config = compose_config(scenario, seed=seed, n_frames=n_frames, **overrides)
    return ensure_config_sequence(config, cache_dir)


def ensure_config_sequence(
    config: SimulateConfig, cache_dir: str | os.PathLike[str] | None = None
) -> Path:
    """The sequence folder of a full simulator config (a family scene), rendered once.

    As :func:`ensure_sequence` (same cache, same keys), for a :class:`SimulateConfig` that is
    already composed, e.g. :func:`cuetrack.sim.families.draw_scene`'s.
    """
    validate(config)
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    target = root / cache_key(config)
    if target.is_dir():
        return target
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cache folder '{root}' cannot be created: {exc.strerror}") from None
    tmp = root / f".tmp-{target.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    log.info("rendering %s into %s", config.scenario.name, target)
    try:
        render_sequence(config, tmp)
        try:
            os.rename(tmp, target)
        except OSError:
            if not target.is_dir():  # not a lost race: a real failure
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return target
