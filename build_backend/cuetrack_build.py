"""cuetrack's build backend: setuptools', with source roots on ``sys.path`` in editable installs.

For this layout (``framework/``, ``plugins/`` and ``conf/`` mapped to ``cuetrack.conf``)
setuptools makes an editable install with an import hook appended to ``sys.meta_path`` and no
static path. Two things then fail for a user: mypy (and other static tools) cannot find the
package, and a folder named ``cuetrack`` in the current directory (a clone) shadows it as an
empty namespace package. The editable wheel built here also holds ``cuetrack-source-roots.pth``
naming ``framework/`` and ``plugins/`` (each holds only cuetrack's own packages), so the regular
packages are found on ``sys.path`` first; the import hook still serves ``cuetrack.conf``.
Regular wheels and sdists are setuptools' own, unchanged.
"""

from __future__ import annotations

import base64
import hashlib
import zipfile
from pathlib import Path

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 - the rest of the PEP 517 interface

PTH_NAME = "cuetrack-source-roots.pth"
SOURCE_ROOTS = ("framework", "plugins")


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def _add_source_roots(wheel: Path, project: Path) -> None:
    """Rewrite ``wheel`` with the ``.pth`` of the source roots added (and listed in RECORD)."""
    pth = "".join(f"{(project / root).resolve()}\n" for root in SOURCE_ROOTS).encode()
    rewritten = wheel.with_suffix(".tmp")
    with (
        zipfile.ZipFile(wheel) as source,
        zipfile.ZipFile(rewritten, "w", zipfile.ZIP_DEFLATED) as out,
    ):
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename.endswith(".dist-info/RECORD"):
                lines = data.decode().splitlines()
                lines.insert(len(lines) - 1, _record_line(PTH_NAME, pth))  # RECORD's own line last
                data = ("\n".join(lines) + "\n").encode()
            out.writestr(item, data)
        out.writestr(PTH_NAME, pth)
    rewritten.replace(wheel)


def build_editable(
    wheel_directory: str,
    config_settings: dict | None = None,
    metadata_directory: str | None = None,
) -> str:
    """setuptools' editable wheel plus the source roots' ``.pth`` (see the module docstring)."""
    name = _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)
    _add_source_roots(Path(wheel_directory) / name, Path.cwd())
    return name
