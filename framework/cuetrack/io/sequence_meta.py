"""``sequence.yml``: optional metadata of a sequence folder (``fps``, ``name``, ``description``).

Written as OpenCV FileStorage YAML (``%YAML:1.0``, like ``calibration.yml``). Read either that or
plain YAML (PyYAML ``safe_load``), since other tools write both. Unknown keys are ignored.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cuetrack.errors import DataError, SequenceWarning
from cuetrack.io._csv import atomic_write_text

SEQUENCE_FILE = "sequence.yml"


@dataclass(frozen=True)
class SequenceMeta:
    """Contents of ``sequence.yml``; ``None`` where a key is absent."""

    fps: float | None = None
    name: str | None = None
    description: str | None = None


def read_sequence_meta(path: str | os.PathLike[str]) -> SequenceMeta:
    """Read ``sequence.yml``.

    Raises
    ------
    DataError
        Unreadable/unparsable file, a non-mapping document, ``fps`` not a positive number, or
        ``name``/``description`` not text.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError("file not found", path=path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot be read: {exc}", path=path) from None
    data = _parse(text, path)
    fps = data.get("fps")
    if fps is not None:
        if isinstance(fps, bool) or not isinstance(fps, (int, float)):
            raise DataError(f"key 'fps' must be a number, got {fps!r}", path=path)
        if not (math.isfinite(fps) and fps > 0):
            raise DataError(f"key 'fps' must be positive and finite, got {fps!r}", path=path)
        if not 1.0 <= fps <= 500.0:  # a time-lapse or a high-speed camera; or a unit mistake
            hint = (
                "is it the time between frames? fps is frames per second"
                if fps < 1
                else "is it in frames per second?"
            )
            text = f"key 'fps' is {fps!r}, outside 1-500 frames per second: {hint}"
            if not 0.1 <= fps <= 5000.0:
                raise DataError(text, path=path)
            warnings.warn(f"{path}: {text}", SequenceWarning, stacklevel=2)
        fps = float(fps)
    texts = {}
    for key in ("name", "description"):
        value = data.get(key)
        if value is not None and not isinstance(value, (str, int, float)):
            raise DataError(f"key '{key}' must be text, got {type(value).__name__}", path=path)
        texts[key] = None if value is None else str(value)
    return SequenceMeta(fps=fps, name=texts["name"], description=texts["description"])


def _parse(text: str, path: Path) -> dict[str, Any]:
    offset = 0  # lines dropped before the text PyYAML sees (its line numbers start there)
    if text.lstrip().startswith("%YAML:"):
        # OpenCV's dialect: PyYAML rejects the "%YAML:1.0" directive, so drop it (and the
        # "---" that follows); the rest is plain YAML for the scalar keys used here.
        stripped = text.lstrip()
        offset = text[: len(text) - len(stripped)].count("\n") + 1
        body = stripped.split("\n", 1)[1] if "\n" in stripped else ""
        text = body
    import yaml  # PyYAML: a dependency of omegaconf

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
        where = f"line {mark.line + 1 + offset}: " if mark is not None else ""
        raise DataError(f"cannot be parsed as YAML: {where}{problem}", path=path) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise DataError("must be a mapping of keys (fps, name, description)", path=path)
    return data


def write_sequence_meta(path: str | os.PathLike[str], meta: SequenceMeta) -> None:
    """Write ``sequence.yml`` (OpenCV FileStorage YAML; atomically)."""
    lines = ["%YAML:1.0", "---"]
    if meta.fps is not None:
        if not (math.isfinite(meta.fps) and meta.fps > 0):
            raise DataError(f"fps must be positive and finite, got {meta.fps}", path=path)
        lines.append(f"fps: {float(meta.fps)!r}")
    for key in ("name", "description"):
        value = getattr(meta, key)
        if value is not None:
            lines.append(f"{key}: {_quote(str(value))}")
    atomic_write_text(path, "\n".join(lines) + "\n")


def _quote(text: str) -> str:
    # Double-quoted YAML scalar, escaping what would end it; one line always.
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'
