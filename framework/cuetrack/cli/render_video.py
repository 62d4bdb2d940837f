"""``cuetrack-render-video SEQUENCE TRACKS out=FILE.mp4``: the overlay video of a tracked sequence.

Usage::

    cuetrack-render-video SEQUENCE TRACKS out=FILE.mp4 [max_frames=N] [still=N] [overwrite=true] [progress=false]

Examples::

    cuetrack-render-video runs/sim/walk runs/eval/.../tracks.csv out=walk.mp4
    cuetrack-render-video SEQUENCE TRACKS out=clip.mp4 max_frames=100 still=40 overwrite=true

Both camera views with the estimate's head circle and torso box (and the ground truth's head
where the sequence has one) and a bird's-eye X-Z panel (the paper's Fig. 4); mp4v codec.
``still=N`` also writes frame N of the video as ``<out>.frameN.png``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from cuetrack.cli.common import cli_entry
from cuetrack.errors import ConfigError, CuetrackError

USAGE = "usage: cuetrack-render-video SEQUENCE TRACKS out=FILE.mp4 [max_frames=N] [still=N] [overwrite=true]"
_KEYS = ("out", "max_frames", "still", "overwrite", "progress")


class UsageError(CuetrackError):
    """A malformed command line."""


def _int(text: str, key: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"{key}={text}: expected an integer") from None
    if value < 0:
        raise UsageError(f"{key}={text}: must be >= 0")
    return value


def _bool(text: str, key: str) -> bool:
    lowered = text.strip().lower()
    if lowered in ("true", "yes", "1"):
        return True
    if lowered in ("false", "no", "0"):
        return False
    raise UsageError(f"{key}={text}: expected true or false")


def parse_args(argv: Sequence[str]) -> tuple[str, str, dict[str, str]]:
    positional = [a for a in argv if "=" not in a]
    if len(positional) != 2:
        raise UsageError(
            f"expected a sequence folder and a tracks file, got {positional or 'none'}; {USAGE}"
        )
    options: dict[str, str] = {}
    for arg in argv:
        if "=" in arg:
            key, _, value = arg.partition("=")
            key = key.strip().lstrip("-")
            if key not in _KEYS:
                raise UsageError(f"unknown argument '{key}'; known: {', '.join(_KEYS)}")
            options[key] = value
    if not options.get("out"):
        raise UsageError(f"missing out=FILE.mp4; {USAGE}")
    return positional[0], positional[1], options


def run(argv: Sequence[str]) -> str:
    import cv2

    from cuetrack.io.atomic import atomic_write_bytes, output_lock, refuse_input_overlap
    from cuetrack.io.sequence import SequenceFolder
    from cuetrack.viz.overlay import TrackTable, render_overlay_video

    sequence, tracks, options = parse_args(argv)
    given = Path(options["out"])  # shown as the user wrote it
    out = given.absolute()
    overwrite = _bool(options.get("overwrite", "false"), "overwrite")
    refuse_input_overlap(out, [sequence, tracks], "out=")
    if out.is_dir():
        raise ConfigError(f"output '{out}' is a folder; give a file name such as clip.mp4")
    if out.exists() and not overwrite:
        raise ConfigError(f"output '{out}' exists; choose another out= or pass overwrite=true")
    if not out.parent.is_dir():
        raise ConfigError(f"output '{out}': folder {out.parent} does not exist")
    max_frames = _int(options["max_frames"], "max_frames") if "max_frames" in options else None
    still = _int(options["still"], "still") if "still" in options else None
    progress = _bool(options.get("progress", "true"), "progress")
    source = SequenceFolder(sequence)
    track = TrackTable.read(tracks)
    with output_lock(out):
        # The video is written beside `out` under a temporary name and renamed when complete.
        render_overlay_video(
            source, track, out, max_frames=max_frames, progress=progress, overwrite=overwrite
        )
        lines = [f"video: {given}"]
        if still is not None:
            capture = cv2.VideoCapture(str(out))
            try:
                capture.set(cv2.CAP_PROP_POS_FRAMES, still)
                ok, image = capture.read()
            finally:
                capture.release()
            if not ok:
                raise ConfigError(f"still={still}: the video has no frame {still}")
            png = out.with_name(f"{out.stem}.frame{still}.png")
            atomic_write_bytes(png, cv2.imencode(".png", image)[1].tobytes())
            lines.append(f"still: {given.with_name(png.name)}")
    return "\n".join(lines)


@cli_entry
def main(argv: list[str] | None = None) -> None:
    from cuetrack.cli.common import fail
    from cuetrack.cli.help import handle_info_flags

    args = sys.argv[1:] if argv is None else list(argv)
    if handle_info_flags(args, "cuetrack-render-video", __doc__ or ""):
        return
    try:
        print(run(args))
    except CuetrackError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        fail("interrupted; no video written (an earlier one at out= is untouched)", 130)


if __name__ == "__main__":  # pragma: no cover
    main()
