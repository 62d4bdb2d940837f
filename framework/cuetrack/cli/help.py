"""``--help`` and ``--version`` of every ``cuetrack-*`` command, in one style.

``--help`` prints what the command does and its examples (the command module's docstring), its
main keys (from the command's schema, each with the first sentence of its description) and the
config groups a user chooses from; never Hydra's boilerplate or internal ``schema/*`` groups
(Hydra's own help stays at ``--hydra-help``). ``--version`` prints cuetrack's version.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
from collections.abc import Sequence

HELP_FLAGS = ("-h", "--help")
VERSION_FLAG = "--version"

#: Config groups a user chooses from, per Hydra command (``group=option``).
COMMAND_GROUPS = {
    "track": ("tracker", "source", "scenario", "viewer"),
    "eval": ("tracker", "scenario", "experiment"),
    "simulate": ("scenario",),
    "calibrate": (),
}

#: What the Hydra commands share, after their own keys.
HYDRA_FOOTER = (
    "Every key is key=value (Hydra overrides; quote lists: 'tracker.cues=[skin,body]').\n"
    "  -m, --multirun     a sweep: one job per combination of comma-separated values\n"
    "  --cfg job          print the composed config instead of running\n"
    "  -cd, --config-dir  a folder of your own configs (scenarios, tracker presets)\n"
    "  --hydra-help       Hydra's own options\n"
    "  --version          cuetrack's version"
)


def cuetrack_version() -> str:
    """The installed cuetrack's version (pyproject.toml's, through the package metadata)."""
    import cuetrack

    return str(cuetrack.__version__)


def version_line(prog: str) -> str:
    """What ``--version`` prints: ``cuetrack-track (cuetrack) 0.1.0``."""
    return f"{prog} (cuetrack) {cuetrack_version()}"


def _first_sentence(text: str) -> str:
    text = re.sub(r":\w+:`~?([^`]*)`", r"\1", " ".join(text.replace("``", "").split()))
    match = re.search(r"\.(\s|$)", text)
    return text[: match.start() + 1] if match else text


def schema_keys(schema: type) -> list[tuple[str, str]]:
    """``(key, first sentence)`` of every field of a numpy-documented dataclass ``schema``
    (its Attributes section), in field order; undocumented fields get an empty text."""
    described: dict[str, list[str]] = {}
    for cls in reversed(schema.__mro__):  # a subclass's description wins
        described.update(_attributes(cls.__doc__ or ""))
    keys = []
    for f in dataclasses.fields(schema):
        if f.name.startswith("_"):
            continue
        keys.append((f.name, _first_sentence(" ".join(described.get(f.name, [])))))
    return keys


def _attributes(doc: str) -> dict[str, list[str]]:
    """``name -> description lines`` of a numpy docstring's Attributes section."""
    described: dict[str, list[str]] = {}
    current: list[str] = []
    inside = False
    for line in inspect.cleandoc(doc).splitlines():
        if line.strip() == "Attributes":
            inside = True
            continue
        if not inside or set(line.strip()) == {"-"}:
            continue
        if line and not line.startswith(" "):
            current = []
            for name in line.split(" : ")[0].split(","):
                described[name.strip()] = current
        elif line.strip():
            current.append(line.strip())
    return described


def _schema_of(config_name: str) -> type | None:
    if config_name == "track":
        from cuetrack.config.schemas import TrackConfig

        return TrackConfig
    if config_name == "eval":
        from cuetrack.evaluation.config import EvalConfig

        return EvalConfig
    if config_name == "simulate":
        from cuetrack.sim.schema import SimulateCommandConfig

        return SimulateCommandConfig
    if config_name == "calibrate":
        from cuetrack.calib.config import CalibrateConfig

        return CalibrateConfig
    return None


def clean_doc(doc: str) -> str:
    """A module docstring as terminal text: no reST quoting, one level of indentation."""
    return inspect.cleandoc(doc or "").replace("``", "").replace("::\n", ":\n")


def hydra_command_help(prog: str, config_name: str, doc: str) -> str:
    """The ``--help`` text of a Hydra command (track, eval, simulate, calibrate)."""
    parts = [
        f"usage: {prog} [KEY=VALUE ...] [-m] [--cfg job] [--help] [--version]",
        "",
        clean_doc(doc),
    ]
    schema = _schema_of(config_name)
    if schema is not None:
        groups = COMMAND_GROUPS.get(config_name, ())
        keys = [(k, d) for k, d in schema_keys(schema) if k not in groups and k != "plugins"]
        width = max(len(k) for k, _ in keys) + 2
        parts += ["", f"Main keys (all of them: {prog} --cfg job; docs/reference/config.md):"]
        parts += [f"  {k:<{width}}{d}".rstrip() for k, d in keys]
        if groups:
            parts += [
                "",
                "Config groups (group=option; docs/reference/config.md lists the options):",
            ]
            parts += [f"  {', '.join(groups)}"]
        parts += ["  plugins.disable=[NAME,...]  plugins not to load (cuetrack-plugins lists them)"]
    parts += ["", HYDRA_FOOTER]
    return "\n".join(parts)


def plain_command_help(prog: str, doc: str) -> str:
    """The ``--help`` text of a command with positional arguments and ``key=value`` options."""
    return "\n".join(
        [clean_doc(doc), "", "  --help      this text\n  --version   cuetrack's version"]
    )


def handle_info_flags(
    argv: Sequence[str], prog: str, doc: str, config_name: str | None = None
) -> bool:
    """Print the help or version for ``--help``/``-h``/``--version`` in ``argv``; True if printed.

    ``config_name``: the Hydra command's primary config (its schema gives the main keys); None
    for a command with plain arguments.
    """
    args = list(argv)
    if VERSION_FLAG in args:
        print(version_line(prog))
        return True
    if any(a in HELP_FLAGS for a in args):
        if config_name is not None:
            text = hydra_command_help(prog, config_name, doc)
        else:
            text = plain_command_help(prog, doc)
        print(text)
        return True
    return False


def key_values_as_flags(argv: Sequence[str], parser: argparse.ArgumentParser) -> list[str]:
    """``argv`` with ``key=value`` arguments as ``parser``'s flags: the same style as every
    other command (``out=skin.npz`` is ``--out skin.npz``, ``bins_h=30`` is ``--bins-h 30``,
    ``overwrite=true`` is ``--overwrite``). Flags are left as they are; an unknown key is one
    line (:class:`~cuetrack.errors.ConfigError`) naming the known ones.
    """
    from cuetrack.errors import ConfigError

    actions = {
        opt[2:].replace("-", "_"): action
        for action in parser._actions
        for opt in action.option_strings
        if opt.startswith("--") and opt not in ("--help", "--version")
    }
    out: list[str] = []
    for arg in argv:
        key, sep, value = arg.partition("=")
        if arg.startswith("-") or not sep:
            out.append(arg)
            continue
        action = actions.get(key.replace("-", "_"))
        if action is None:
            raise ConfigError(
                f"unknown key '{key}'; known: {', '.join(sorted(actions))} (as key=value or --flag)"
            )
        flag = next(o for o in action.option_strings if o.startswith("--"))
        if action.nargs == 0:  # a switch: key=true / key=false
            lowered = value.strip().lower()
            if lowered not in ("true", "false", "yes", "no", "1", "0"):
                raise ConfigError(f"{arg}: expected true or false")
            if lowered in ("true", "yes", "1"):
                out.append(flag)
            continue
        out += [flag, value]
    return out
