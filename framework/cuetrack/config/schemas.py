"""Structured schemas of the commands' primary configs (validated by Hydra at compose time)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore

from cuetrack.io.camera_health import CameraHealthConfig


@dataclass
class TrackConfig:
    """``cuetrack-track``.

    Attributes
    ----------
    sequence : str or None
        A sequence folder (formats.md). None: the built-in default scene ``scenario``.
    scenario : node
        Config group ``scenario`` (``conf/scenario``): the simulated scene rendered (once,
        cached) when ``sequence`` is None: ``scenario=occlusion``, ``scenario.duration=5``.
    n_frames : int or None
        Frames of the default scene (None: the scenario's own length).
    output : str or None
        Where tracks.csv goes; None: ``tracks.csv`` in the run folder.
    overwrite : bool
        Allow replacing an existing output file.
    seed : int
        The one seed every random stream derives from.
    progress : bool
        Show a progress bar (only on a terminal).
    max_frames : int or None
        Stop after this many frames.
    source : SequenceSourceConfig or CameraSourceConfig
        Config group ``source`` (cuetrack.io.live_config): ``sequence`` (default) reads
        ``sequence``; ``cameras`` tracks live from ``source.devices``.
    record : str or None
        A folder to save the frames delivered by the source as a sequence folder (replayable
        with ``sequence=DIR``); a non-empty folder is refused unless ``overwrite``.
    camera_health : CameraHealthConfig
        Thresholds of the check that treats a black, blank or frozen camera as unobserved
        (cuetrack.io.camera_health): ``camera_health.enabled=false`` turns it off.
    viewer : NoViewerConfig or RerunViewerConfig
        Config group ``viewer`` (cuetrack.viz.rerun_config): ``none`` (default) or ``rerun``.
    """

    tracker: Any = None
    sequence: Any = None
    scenario: Any = None
    n_frames: Any = None
    output: Any = None
    overwrite: bool = False
    seed: int = 0
    progress: bool = True
    max_frames: Any = None
    source: Any = None
    record: Any = None
    camera_health: CameraHealthConfig = field(default_factory=CameraHealthConfig)
    viewer: Any = None


def store_command_schemas() -> None:
    """Store every command's primary schema (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(group="schema", name="track", node=TrackConfig)
    from cuetrack.io.live_config import store_source_schemas

    store_source_schemas(cs)
    from cuetrack.viz.rerun_config import store_viewer_schemas

    store_viewer_schemas(cs)
    from cuetrack.calib.config import store_calibrate_schema
    from cuetrack.sim.schema import store_schemas as store_simulate_schemas

    store_calibrate_schema()
    store_simulate_schemas()
    store_eval_schemas(cs)


# --- cuetrack-eval (owned by the evaluation code; its schema lives in cuetrack.evaluation.config)


def store_eval_schemas(cs: ConfigStore) -> None:
    from cuetrack.evaluation.config import store_eval_schema

    store_eval_schema(cs)
