"""Keys that were renamed: an old key is a one-line error that names its new key.

The particle filter's flat settings became nested groups in #20's restructuring (commit c21027f:
``tracker.refine_cues`` is ``tracker.refine.cues``, ``tracker.loss_time_s`` is
``tracker.loss.time_s``...). Hydra alone says only "Key 'refine_cues' is not in struct"; a user
with an old command line or script is told the new name instead.
"""

from __future__ import annotations

from collections.abc import Iterable

from cuetrack.errors import ConfigError

#: Old flat key of the particle filter -> its nested key (``git show c21027f``).
RENAMED_TRACKER_KEYS: dict[str, str] = {
    "tracker.loss_drop": "tracker.evidence.low_drop",
    "tracker.loss_sigmas": "tracker.evidence.low_sigmas",
    "tracker.evidence_rate": "tracker.evidence.rate",
    "tracker.warmup_frames": "tracker.evidence.warmup_frames",
    "tracker.loss_time_s": "tracker.loss.time_s",
    "tracker.out_of_view_time_s": "tracker.loss.out_of_view_time_s",
    "tracker.redetect": "tracker.low_evidence.redetect",
    "tracker.velocity_decay_s": "tracker.low_evidence.velocity_decay_s",
    "tracker.low_evidence_weight": "tracker.low_evidence.likelihood_weight",
    "tracker.verify_drop": "tracker.verify.drop",
    "tracker.verify_every_s": "tracker.verify.every_s",
    "tracker.verify_margin": "tracker.verify.margin",
    "tracker.reacquire": "tracker.reacquire.enabled",  # was a bool, is a group now
    "tracker.reacquire_drop": "tracker.reacquire.drop",
    "tracker.reacquire_candidates": "tracker.reacquire.candidates",
    "tracker.refine_layers": "tracker.refine.layers",
    "tracker.refine_jitter_m": "tracker.refine.jitter_m",
    "tracker.refine_velocity_gain": "tracker.refine.velocity_gain",
    "tracker.refine_cues": "tracker.refine.cues",
}


def renamed_message(key: str, value: str | None = None) -> str | None:
    """The one-line error for an old ``key`` (None if ``key`` was not renamed).

    ``tracker.reacquire`` is a group today: only a plain value (``tracker.reacquire=false``)
    is the old key; pass ``value=None`` to ask about the key alone.
    """
    new = RENAMED_TRACKER_KEYS.get(key)
    if new is None:
        return None
    if value is not None and value.lstrip().startswith("{"):  # a group value: the new key
        return None
    example = f"{new}={value}" if value is not None else new
    return f"{key} was renamed to {new} (the particle filter's settings are grouped now): write {example}"


def check_renamed_keys(overrides: Iterable[str]) -> None:
    """Raise :class:`ConfigError` for the first override that sets (or deletes) a renamed key.

    Parameters
    ----------
    overrides : iterable of str
        ``key=value`` overrides as on the command line (``+``, ``++`` and ``~`` prefixes allowed).
    """
    for override in overrides:
        key, sep, value = override.lstrip("+~").partition("=")
        message = renamed_message(key.strip(), value if sep else None)
        if message is not None:
            raise ConfigError(message)


def renamed_hint(text: str) -> str:
    """``; <old> was renamed to <new>`` when a Hydra error ``text`` names an old key (a user's
    own YAML preset), else ``""``."""
    for old, new in RENAMED_TRACKER_KEYS.items():
        short = old.split(".", 1)[1]
        if short == "reacquire":  # still a key (a group): Hydra's own message is right
            continue
        if f"'{short}'" in text or old in text:
            return f"; {old} was renamed to {new}"
    return ""
