"""The structured schema of ``cuetrack-eval``'s primary config (``conf/eval.yaml``).

Stored in Hydra's ConfigStore as ``schema/eval`` by :func:`store_eval_schema` (called from
:func:`cuetrack.cli.schemas.store_command_schemas`), together with the Hydra callback that writes
the report at the end of a multirun (``schema/eval_callbacks``, stored from Python because the
shipped YAML never names import paths).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional  # noqa: UP035 - OmegaConf needs typing generics

from cuetrack.sim.schema import CameraConfig, NoiseConfig

#: Prefix of a ``sequence`` value that names a simulator scenario instead of a folder.
SIM_PREFIX = "sim:"

#: Metrics computed when the config does not say otherwise (registry names, kind "metric").
DEFAULT_METRICS = ("position_error", "table1", "coverage", "clear_mot")

#: Columns of the report's main table (keys of metrics.json).
DEFAULT_REPORT_COLUMNS = ("mean_error_cm", "median_error_cm", "p95_error_cm", "coverage", "fps")


@dataclass
class ReportOptions:
    """What ``cuetrack-report`` (and the end-of-multirun callback) writes.

    Attributes
    ----------
    enabled : bool
        Write the report automatically at the end of a multirun.
    columns : list of str
        metrics.json keys of the main table, one column per key and tracker.
    plots : bool
        Write the PNG plots (trajectories, error over time, bar chart).
    """

    enabled: bool = True
    columns: List[str] = field(default_factory=lambda: list(DEFAULT_REPORT_COLUMNS))
    plots: bool = True


@dataclass
class SceneSettings:
    """Simulator settings of a simulated scene (None: the simulator's default).

    Attributes
    ----------
    width, height : int or None
        Image size in pixels.
    fps : float or None
        Frame rate of the rendered scene.
    camera : CameraConfig
        The simulator's rig (``scene.camera.focal=400``, ``scene.camera.baseline=0.3``).
    noise : NoiseConfig
        The simulator's sensor noise (``scene.noise.std=0``).
    """

    width: Optional[int] = None
    height: Optional[int] = None
    fps: Optional[float] = None
    camera: CameraConfig = field(default_factory=CameraConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)


@dataclass
class EvalConfig:
    """``cuetrack-eval``: one tracker on one sequence -> metrics.json, tracks.csv, config.yaml.

    Attributes
    ----------
    tracker : node
        The tracker (config group ``tracker``).
    sequence : str or None
        A sequence folder (formats.md), or ``sim:NAME`` for simulator scenario ``NAME`` (a
        shipped scenario or a scenario YAML file), rendered once into the simulator's cache.
        None: the scenario ``scenario``.
    scenario : node
        Config group ``scenario`` (``conf/scenario``): the simulated scene used when ``sequence``
        is None (``scenario=occlusion``, ``scenario.duration=5``); checked by the simulator
        before any job runs.
    scene_seed : int
        Seed of the simulated scene (noise, jitter); independent of the tracker's ``seed``.
    n_frames : int or None
        Frames of a simulated scene (None: the scenario's own duration).
    scene : SceneSettings
        Simulator settings of a simulated scene (``scene.width=320``).
    seed : int
        The tracker's seed (every random stream derives from it).
    metrics : list of str
        Registered metrics (``cuetrack-plugins`` lists them) computed against ground truth.
    metric_params : dict
        Parameters per metric, validated against its registered schema:
        ``+metric_params.clear_mot.threshold_mm=300``.
    max_frames : int or None
        Stop after this many frames.
    optional_sequences : list of str
        Sequence folders that may be absent: their jobs are skipped with a warning instead of
        failing the sweep (the paper experiment's real recording).
    video : bool
        Also write ``overlay.mp4`` (camera views with the estimate, bird's-eye panel).
    progress : bool
        Show progress bars (only on a terminal).
    report : ReportOptions
    """

    tracker: Any = None
    sequence: Optional[str] = None
    scenario: Any = None
    scene_seed: int = 0
    n_frames: Optional[int] = None
    scene: SceneSettings = field(default_factory=SceneSettings)
    seed: int = 0
    metrics: List[str] = field(default_factory=lambda: list(DEFAULT_METRICS))
    metric_params: Dict[str, Any] = field(default_factory=dict)
    max_frames: Optional[int] = None
    optional_sequences: List[str] = field(default_factory=list)
    video: bool = False
    progress: bool = True
    report: ReportOptions = field(default_factory=ReportOptions)


#: Import path of the end-of-multirun report callback (see :mod:`cuetrack.evaluation.callback`).
REPORT_CALLBACK = "cuetrack.evaluation.callback.ReportCallback"


def store_eval_schema(cs: Any) -> None:
    """Store ``schema/eval`` and ``schema/eval_callbacks`` in ConfigStore ``cs``. Idempotent."""
    cs.store(group="schema", name="eval", node=EvalConfig)
    cs.store(group="schema", name="eval_callbacks", node={"report": {"_target_": REPORT_CALLBACK}})
