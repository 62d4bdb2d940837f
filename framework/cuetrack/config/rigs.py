"""Reading a camera rig with any registered calibration loader (``calibration_loader`` plugins).

It lives above :mod:`cuetrack.io` because it asks the plugin registry; ``io`` itself reads only
the formats it owns.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from cuetrack.config.build import BuildContext
from cuetrack.errors import DataError
from cuetrack.geometry.rig import Rig
from cuetrack.plugin_host.registry import Registry


def load_rig(
    path: str | os.PathLike[str],
    cameras: Sequence[int] | None = None,
    registry: Registry | None = None,
) -> Rig:
    """Read a calibration in any format a registered ``calibration_loader`` understands.

    Loaders are tried in the registry's order (by name); the first whose ``can_load(path)`` is
    true loads it.

    Parameters
    ----------
    path : path-like
        A calibration file or a folder holding one (a sequence folder, a caliscope session).
    cameras : sequence of int, optional
        Camera ids to keep, the first becomes the reference camera; default all.
    registry : Registry, optional
        Default: the registry of the installed plugins (:func:`cuetrack.plugin_host.host.default_host`).
    """
    path = Path(path)
    if not path.exists():
        raise DataError("calibration not found", path=path)
    if registry is None:
        from cuetrack.plugin_host.host import default_host

        registry = default_host().registry
    context = BuildContext(registry=registry)
    specs = registry.specs("calibration_loader")
    for spec in specs:
        loader = spec.build(spec.schema(), context)
        if loader.can_load(path):
            rig: Rig = loader.load(path, list(cameras) if cameras is not None else None)
            return rig
    tried = ", ".join(spec.name for spec in specs) or "none registered"
    raise DataError(f"no calibration loader can read this (loaders tried: {tried})", path=path)
