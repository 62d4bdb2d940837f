"""The ``cuetrack-track`` schema and the ``plugins`` node every command's config has.

Each command stores its own schema: this module the track command's (the one the evaluation
composes over too); ``cuetrack.sim``, ``cuetrack.calib`` and ``cuetrack.evaluation`` theirs,
collected by :func:`cuetrack.cli.schemas.store_command_schemas`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore

from cuetrack.io.camera_health import CameraHealthConfig


@dataclass
class PluginsConfig:
    """``plugins``: which installed plugins a command loads (every Hydra command has this node).

    Attributes
    ----------
    disable : list of str
        Entry-point names of plugins not to load (``cuetrack-plugins`` lists them), e.g.
        ``plugins.disable=[caliscope]``; with ``CUETRACK_DISABLE_PLUGINS`` (comma-separated) they
        add up. Plugins load before the config is composed, so give it on the command line, not
        in a config file. The core plugin (``core``) cannot be disabled.
    """

    disable: list[str] = field(default_factory=list)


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
    scene_seed : int
        Seed of the built-in simulated scene (its noise, jitter, textures); the same name in
        every command. Not for a sequence folder.
    seed : int
        The tracker's seed (every random stream of the tracker derives from it); the same name
        in every command.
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
    plugins : PluginsConfig
        ``plugins.disable=[name]``: plugins not to load.
    """

    tracker: Any = None
    sequence: Any = None
    scenario: Any = None
    n_frames: Any = None
    output: Any = None
    overwrite: bool = False
    scene_seed: int = 0
    seed: int = 0
    progress: bool = True
    max_frames: Any = None
    source: Any = None
    record: Any = None
    camera_health: CameraHealthConfig = field(default_factory=CameraHealthConfig)
    viewer: Any = None
    plugins: PluginsConfig = field(default_factory=PluginsConfig)


def store_track_schemas() -> None:
    """Store ``schema/track`` and the ``source`` group's schemas (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(group="schema", name="track", node=TrackConfig)
    from cuetrack.io.live_config import store_source_schemas

    store_source_schemas(cs)
    from cuetrack.viz.rerun_config import store_viewer_schemas

    store_viewer_schemas(cs)
