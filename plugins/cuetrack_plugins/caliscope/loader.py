"""Calibration loader for caliscope's ``camera_array.toml``.

``load(path, cameras)`` picks cameras by caliscope ``cam_id`` (default: all not marked ``ignore``)
and references the rig to the first of them (``R_ab = R_b R_a^T``, ``T_ab = t_b - R_ab t_a``);
see :mod:`cuetrack.io.caliscope` for the format.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cuetrack.geometry.rig import Rig
from cuetrack.io.caliscope import CAMERA_ARRAY_FILE, caliscope_rig


class CaliscopeLoader:
    """Reads ``camera_array.toml`` files, or session folders that hold one."""

    @classmethod
    def from_params(cls, params: Any = None, context: Any = None) -> CaliscopeLoader:
        """Registry factory ``factory(params, context)`` (no parameters)."""
        return cls()

    def can_load(self, path: str | os.PathLike[str]) -> bool:
        path = Path(path)
        if path.is_dir():
            return (path / CAMERA_ARRAY_FILE).is_file()
        if path.name == CAMERA_ARRAY_FILE:
            return True
        if path.suffix.lower() != ".toml" or not path.is_file():
            return False
        try:  # another TOML file may still be a camera array under another name
            with path.open(encoding="utf-8", errors="replace") as handle:
                return any(line.lstrip().startswith("[cameras.") for line in handle)
        except OSError:
            return False

    def load(self, path: str | os.PathLike[str], cameras: Sequence[int] | None = None) -> Rig:
        return caliscope_rig(path, cameras)
