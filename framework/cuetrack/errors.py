"""Errors a user can cause, reported as one line and a non-zero exit by every command."""

from __future__ import annotations


class CuetrackError(Exception):
    """A problem with the user's input: a file, a key or a value.

    The message is one line that names the file, key or value at fault. Commands catch this
    (and only this) and print ``cuetrack: <message>`` to stderr with exit status 2; anything
    else is a bug and keeps its traceback.
    """

    exit_code = 2

    def __init__(self, message: str, *, path: object | None = None) -> None:
        text = " ".join(str(message).split())  # one line, always
        if path is not None:
            text = f"{path}: {text}"
        super().__init__(text)


class SequenceWarning(UserWarning):
    """A recoverable problem in a sequence: an unreadable image, a video shorter than its pair,
    a frame rate that may be a unit mistake. Commands show it as one ``cuetrack: warning:``
    line (re-exported by :mod:`cuetrack.io.sequence`)."""


class ConfigError(CuetrackError):
    """A config value or name that cannot be used."""


class DataError(CuetrackError):
    """A data file (calibration, images, timestamps, ground truth) that cannot be used."""


def hydra_error_line(exc: BaseException) -> str:
    """Hydra's message in one line, with the reason it wraps (type error, unknown key)."""
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    # "To append to your config use +key=value": cuetrack's schemas have no free keys to append.
    keep = lines[:2]
    if keep and keep[-1].endswith(":"):  # "Available options in 'tracker':" and the list below
        options = []
        for ln in lines[2:]:
            if ln.startswith("Config search path"):
                break
            options.append(ln)
        keep = [*keep, ", ".join(options)]
    text = " ".join(ln for ln in keep if not ln.startswith("To append")) or type(exc).__name__
    cause = exc.__cause__ or exc.__context__
    if cause is not None:
        reason = next((ln.strip() for ln in str(cause).splitlines() if ln.strip()), "")
        if reason and reason not in text:
            text = f"{text}: {reason}"
    return text
