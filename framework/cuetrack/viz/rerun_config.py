"""The structured schemas of ``cuetrack-track``'s config group ``viewer`` (checked at compose time).

``viewer=none`` (the default) shows nothing; ``viewer=rerun`` streams the run to the Rerun viewer
(``pip install -e '.[viewer]'``) or, with ``viewer.save=run.rrd``, writes a recording::

    cuetrack-track viewer=rerun                      # opens the Rerun viewer
    cuetrack-track viewer=rerun viewer.save=run.rrd  # then: rerun run.rrd

No heavy imports here (rerun is imported only when a run uses it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from hydra.core.config_store import ConfigStore


@dataclass
class NoViewerConfig:
    """``viewer=none``: no viewer (nothing is imported, nothing slows the run).

    Attributes
    ----------
    kind : str
        ``none``.
    """

    kind: str = "none"


@dataclass
class RerunViewerConfig:
    """``viewer=rerun``: log the run to Rerun (cuetrack.viz.rerun_viewer).

    Attributes
    ----------
    kind : str
        ``rerun``.
    save : str or None
        Write a ``.rrd`` recording here (relative to the directory the command started in;
        refused if it exists unless ``overwrite=true``) instead of opening the viewer.
    spawn : bool or None
        Open the Rerun viewer and stream to it. None: when ``save`` is not given.
    images : bool
        Log both camera images (JPEG) with the projected particles and estimate.
    jpeg_quality : int
        JPEG quality of the logged images (1-100).
    max_particles : int
        Particles logged per frame (the heaviest ones; the cloud's shape, not every particle).
    trail_frames : int
        Estimates kept in the logged 3D trajectory (its most recent part).
    """

    kind: str = "rerun"
    save: Optional[str] = None
    spawn: Optional[bool] = None
    images: bool = True
    jpeg_quality: int = 80
    max_particles: int = 300
    trail_frames: int = 300


def store_viewer_schemas(cs: ConfigStore | None = None) -> None:
    """Store ``schema/viewer/none`` and ``schema/viewer/rerun`` (idempotent)."""
    cs = cs or ConfigStore.instance()
    cs.store(group="schema/viewer", name="none", node=NoViewerConfig)
    cs.store(group="schema/viewer", name="rerun", node=RerunViewerConfig)
