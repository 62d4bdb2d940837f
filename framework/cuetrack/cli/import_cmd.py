"""``cuetrack-import``: convert a recording of another tool into a sequence folder.

Reads a caliscope session (its videos, frame_timestamps.csv and camera_array.toml) and writes a
sequence folder (calibration.yml, sequence.yml, timestamps.csv, left/, right/) that every other
command reads with ``sequence=DIR``.

Usage::

    cuetrack-import caliscope SESSION_DIR out=DIR [cams=[0,1]] [max_frames=N] [every=K] [overwrite=true]

Examples::

    cuetrack-import caliscope /data/caliscope/session cams=[0,1] out=runs/data/session_01
    cuetrack-import caliscope /data/caliscope/session out=short max_frames=100 every=2

Arguments are ``key=value`` pairs (parsed plainly: no config is composed). Errors print one line
``cuetrack: <message>`` and exit with status 2.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from cuetrack.cli.common import cli_entry
from cuetrack.errors import CuetrackError

USAGE = (
    "usage: cuetrack-import caliscope SESSION_DIR out=DIR [cams=[0,1]] [max_frames=N] "
    "[every=K] [overwrite=true]"
)
FORMATS = ("caliscope",)
_KEYS = ("out", "cams", "max_frames", "every", "overwrite")


class UsageError(CuetrackError):
    """A malformed command line."""


def _parse_int_list(text: str, key: str) -> list[int]:
    inner = text.strip().strip("[]()")
    try:
        values = [int(part) for part in inner.split(",") if part.strip()]
    except ValueError:
        raise UsageError(f"{key}={text}: expected a list of integers such as {key}=[0,1]") from None
    return values


def _parse_int(text: str, key: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise UsageError(f"{key}={text}: expected an integer") from None


def _parse_bool(text: str, key: str) -> bool:
    lowered = text.strip().lower()
    if lowered in ("true", "yes", "1"):
        return True
    if lowered in ("false", "no", "0"):
        return False
    raise UsageError(f"{key}={text}: expected true or false")


def parse_args(argv: Sequence[str]) -> tuple[str, str, dict[str, str]]:
    """Split ``argv`` into (format, source path, {key: value})."""
    positional = [a for a in argv if "=" not in a]
    options = [a for a in argv if "=" in a]
    if len(positional) != 2:
        raise UsageError(
            f"expected a format and a source folder, got {positional or 'none'}; {USAGE}"
        )
    kind, source = positional
    if kind not in FORMATS:
        raise UsageError(f"unknown format '{kind}'; known formats: {', '.join(FORMATS)}")
    values: dict[str, str] = {}
    for option in options:
        key, _, value = option.partition("=")
        key = key.strip().lstrip("-")
        if key not in _KEYS:
            raise UsageError(f"unknown argument '{key}'; known: {', '.join(_KEYS)}")
        values[key] = value
    if "out" not in values or not values["out"]:
        raise UsageError(f"missing out=DIR; {USAGE}")
    return kind, source, values


def run(argv: Sequence[str]) -> str:
    """Run the import; returns the summary line printed by :func:`main`."""
    from cuetrack.io.atomic import output_lock, refuse_input_overlap
    from cuetrack.io.caliscope import import_caliscope  # cv2 only when actually importing

    _, source, values = parse_args(argv)
    cams = _parse_int_list(values.get("cams", "[0,1]"), "cams")
    if len(cams) != 2:
        raise UsageError(f"cams={values['cams']}: expected two camera ids (left, right)")
    max_frames = _parse_int(values["max_frames"], "max_frames") if "max_frames" in values else None
    every = _parse_int(values.get("every", "1"), "every")
    overwrite = _parse_bool(values.get("overwrite", "false"), "overwrite")
    refuse_input_overlap(values["out"], [source], "out=")
    with output_lock(Path(values["out"]).absolute()):
        result = import_caliscope(
            source, cams, values["out"], max_frames=max_frames, every=every, overwrite=overwrite
        )
    return "\n".join(
        [
            f"wrote {result.out_dir}: {result.n_frames} frames of cameras {result.cams[0]} (left) "
            f"and {result.cams[1]} (right), sync_index {int(result.sync_indices[0])}.."
            f"{int(result.sync_indices[-1])}, {result.fps:.3g} fps; files calibration.yml, "
            f"sequence.yml, timestamps.csv, left/, right/",
            *result.notes,
        ]
    )


@cli_entry
def main(argv: Sequence[str] | None = None) -> int:
    from cuetrack.cli.help import handle_info_flags

    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["help"]:
        args = ["--help"]
    if handle_info_flags(args, "cuetrack-import", __doc__ or ""):
        return 0
    if not args:
        print(USAGE)
        return 2
    try:
        print(run(args))
    except CuetrackError as exc:
        print(f"cuetrack: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(
            "cuetrack: interrupted; nothing imported (an earlier folder at out= is untouched; "
            "the frames so far are in a .partial- folder beside it)",
            file=sys.stderr,
        )
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
