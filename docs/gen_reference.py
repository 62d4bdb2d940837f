"""Write docs/reference/config.md from the config schemas and conf/ (every group, key and default).

    python docs/gen_reference.py            # rewrite docs/reference/config.md
    python docs/gen_reference.py --check    # exit 1 if the checked-in page is out of date

Values come from Hydra composing each command's config exactly as the command does (the YAML in
``conf/`` over the dataclass schemas the plugins register); descriptions come from the schemas'
docstrings (numpy ``Attributes`` sections and attribute docstrings). Only cuetrack's own plugins
are loaded, so the page does not depend on which third-party plugins are installed.
tests/docs/test_config_reference.py checks that the page matches.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib.metadata as md
import importlib.resources
import inspect
import re
import sys
import textwrap
from pathlib import Path
from typing import Any

PAGE = Path(__file__).resolve().parent / "reference" / "config.md"
COMMANDS = {
    "track": "cuetrack-track",
    "eval": "cuetrack-eval",
    "simulate": "cuetrack-simulate",
    "calibrate": "cuetrack-calibrate",
}
GROUPS_DOCUMENTED_APART = ("tracker", "scenario", "source", "hydra")
ENVIRONMENT = [
    (
        "CUETRACK_RUNS_DIR",
        "`runs`",
        "where every command's run folders go (`conf/hydra/default.yaml`)",
    ),
    (
        "CUETRACK_CACHE",
        "`~/.cache/cuetrack`",
        "where rendered simulator scenes are cached (keyed by their config's hash)",
    ),
    (
        "CUETRACK_REAL_SEQUENCE",
        "`$CUETRACK_RUNS_DIR/data/caliscope_01`",
        "the real recording of `experiment=paper` (its jobs are skipped when it is absent)",
    ),
]


# --- descriptions from docstrings -----------------------------------------------------------


ABBREVIATIONS = ("Eq.", "Eqs.", "e.g.", "i.e.", "Sec.", "etc.", "vs.")

# Fields whose schema has no docstring for them (cuetrack's code is not changed for the page).
FALLBACK = {
    ("ParticleFilterParams", "n_particles"): "Particles (the paper: 400).",
    (
        "ParticleFilterParams",
        "resampler",
    ): "Registered resampler (`cuetrack-plugins --kind resampler`).",
    (
        "ParticleFilterParams",
        "motion",
    ): "Registered motion model; its parameters are `motion_params.<name>`.",
    (
        "ParticleFilterParams",
        "initialiser",
    ): "Registered initialiser; its parameters are `initialiser_params.<name>`.",
    (
        "ParticleFilterParams",
        "cues",
    ): "Registered cues; their log likelihoods add up (Eqs. 11, 19); parameters `cue_params.<name>`.",
    ("ConstantVelocityParams", "jump_scale"): "Noise factor of those particles.",
    ("NoiseConfig", "std"): "Sensor noise, grey levels (Gaussian standard deviation).",
    ("NoiseConfig", "blur"): "Optical blur, Gaussian sigma in pixels.",
    ("NoiseConfig", "right_gain"): "The right camera's colour response (RGB multipliers).",
    ("ShirtConfig", "pattern"): "`plain`, `stripes`, `checks` or `noise`.",
    ("ShirtConfig", "colour"): "`#rrggbb` colour of the pattern.",
    ("ShirtConfig", "colour2"): "`#rrggbb` second colour of the pattern.",
    ("ShirtConfig", "period"): "Metres per stripe / check pair.",
    ("ObjectConfig", "period"): "Metres per stripe / check pair of the texture.",
    ("RoomConfig", "width"): "Room width, metres.",
    ("RoomConfig", "depth"): "Room depth, metres.",
    ("RoomConfig", "height"): "Room height, metres.",
    ("RoomConfig", "back"): "The cameras stand this many metres in front of the back wall.",
    ("RoomConfig", "floor"): "Floor texture.",
    ("RoomConfig", "walls"): "Wall texture.",
    ("RoomConfig", "wall_colour"): "`#rrggbb` colour of the walls (null: the default shades).",
    ("RoomConfig", "floor_colour"): "`#rrggbb` colour of the floor (null: the default).",
    ("FaultConfig", "camera"): "Index of the faulty camera.",
    ("FaultConfig", "kind"): "`black`, `frozen` or `missing`.",
    ("FaultConfig", "t0"): "Start of the fault, seconds.",
    ("FaultConfig", "t1"): "End of the fault, seconds.",
    ("LightKey", "t"): "Seconds from the start of the scene.",
    ("LightKey", "gain"): "Overall illumination gain.",
    ("LightKey", "cast"): "RGB colour-cast multipliers.",
    ("ScenarioConfig", "name"): "Name of the scene (shown in reports).",
    ("ScenarioConfig", "description"): "One line describing the scene.",
    ("SimulateConfig", "fps"): "Frame rate of the rendered scene.",
    (
        "SequenceSourceConfig",
        "kind",
    ): "`sequence`: read `sequence=PATH`, else render the built-in scene.",
}


def _one_line(text: str) -> str:
    """The first sentence of ``text`` on one line (table-safe)."""
    text = " ".join(text.split()).replace("|", "\\|")
    for match in re.finditer(r"\.(\s+|$)", text):
        head = text[: match.start() + 1]
        if len(head) > 20 and not head.endswith(ABBREVIATIONS):
            return head
    return text


def _attributes_section(doc: str) -> dict[str, str]:
    """``name -> description`` from a numpy docstring's Attributes section."""
    lines = inspect.cleandoc(doc or "").splitlines()
    out: dict[str, str] = {}
    try:
        start = next(i for i, ln in enumerate(lines) if ln.strip() == "Attributes") + 2
    except StopIteration:
        return out
    names: list[str] = []
    body: list[str] = []

    def flush() -> None:
        for name in names:
            if body:
                out.setdefault(name, _one_line(" ".join(body)))

    for line in lines[start:]:
        if line and not line.startswith(" "):
            if set(line.strip()) <= {"-"} or not re.match(r"^[A-Za-z_]", line):
                break
            flush()
            head = line.split(" : ")[0]
            names = [n.strip() for n in head.split(",") if n.strip()]
            body = [] if " : " in line else []
        elif line.strip():
            body.append(line.strip())
        elif names and body:
            continue
    flush()
    return out


def _attribute_docstrings(cls: type) -> dict[str, str]:
    """``name -> description`` from string literals right after annotated fields."""
    out: dict[str, str] = {}
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError, SyntaxError):
        return out
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for node, nxt in zip(body, body[1:]):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(getattr(nxt, "value", None), ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            out[node.target.id] = _one_line(nxt.value.value)
    return out


def describe(cls: type | None) -> dict[str, str]:
    """Descriptions of ``cls``'s fields, base classes included (the class's own win)."""
    if cls is None or not dataclasses.is_dataclass(cls):
        return {}
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if dataclasses.is_dataclass(klass):
            out.update(_attributes_section(klass.__doc__ or ""))
            out.update(_attribute_docstrings(klass))
            out.update(
                {f: d for (c, f), d in FALLBACK.items() if c == klass.__name__ and f not in out}
            )
    return out


def field_types(cls: type | None) -> dict[str, str]:
    if cls is None or not dataclasses.is_dataclass(cls):
        return {}
    return {
        f.name: str(f.type).replace("typing.", "").replace("Optional", "optional")
        for f in dataclasses.fields(cls)
    }


# --- values from Hydra ----------------------------------------------------------------------


def _value(value: Any) -> str:
    from omegaconf import OmegaConf

    if OmegaConf.is_config(value):
        value = OmegaConf.to_container(value, resolve=False)
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = str(value).lower()
    elif isinstance(value, str):
        text = value if value != "???" else "??? (required)"
    elif isinstance(value, list):
        text = "[" + ", ".join(_value(v).strip("`") for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k}: {_value(v).strip('`')}" for k, v in value.items()) + "}"
    else:
        text = str(value)
    return f"`{text}`"


def rows(
    node: Any, prefix: str = "", skip: tuple[str, ...] = ()
) -> list[tuple[str, str, str, str]]:
    """``(key, type, default, description)`` of every leaf of a composed config node."""
    from omegaconf import DictConfig, ListConfig, OmegaConf

    cls = OmegaConf.get_type(node) if isinstance(node, DictConfig) else None
    cls = cls if dataclasses.is_dataclass(cls) else None
    docs, types = describe(cls), field_types(cls)
    out: list[tuple[str, str, str, str]] = []
    for key in node.keys():
        key = str(key)
        if key == "_name" or (not prefix and key in skip):
            continue
        path = f"{prefix}{key}"
        child = node._get_node(key)
        if isinstance(child, DictConfig) and not child._is_missing() and not child._is_none():
            child_type = OmegaConf.get_type(child)
            if dataclasses.is_dataclass(child_type) or len(child):
                nested = rows(child, f"{path}.")
                if nested:
                    out.extend(nested)
                    continue
        element = getattr(getattr(child, "_metadata", None), "element_type", None)
        out.append(
            (
                path,
                types.get(key, ""),
                _value(node[key]) if not child._is_missing() else "`??? (required)`",
                docs.get(key, ""),
            )
        )
        if isinstance(child, ListConfig) and dataclasses.is_dataclass(element):
            out.extend(dataclass_rows(element, f"{path}[]."))
    return out


def dataclass_rows(cls: type, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """Rows of a dataclass schema from its defaults (for list elements and scenario files)."""
    from omegaconf import OmegaConf

    return rows(OmegaConf.structured(cls), prefix)


def _table(items: list[tuple[str, str, str, str]]) -> list[str]:
    lines = ["| key | type | default | meaning |", "|---|---|---|---|"]
    for key, typ, default, doc in items:
        lines.append(f"| `{key}` | {typ and f'`{typ}`'} | {default} | {doc} |")
    return lines


def own_entry_points() -> list[str]:
    """Entry-point names of cuetrack's own distribution (the page ignores third-party plugins)."""
    return sorted(
        ep.name
        for ep in md.entry_points(group="cuetrack")
        if ep.dist is not None and ep.dist.name == "cuetrack"
    )


def yaml_options(group: str) -> list[str]:
    folder = importlib.resources.files("cuetrack.conf").joinpath(group)
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def first_comment(group: str, name: str) -> str:
    text = importlib.resources.files("cuetrack.conf").joinpath(group, f"{name}.yaml").read_text()
    lines = [
        ln[1:].strip()
        for ln in text.splitlines()
        if ln.startswith("#") and not ln.startswith("# @package")
    ]
    return _one_line(" ".join(lines[:3])) if lines else ""


def generate() -> str:

    from cuetrack.config.store import store_schemas
    from cuetrack.plugin_host.host import PluginHost

    host = PluginHost(allow=own_entry_points())
    try:
        store_schemas(host.registry)
        return _generate(host.registry)
    finally:
        # Hydra's ConfigStore is global: give it back the schemas of every installed plugin.
        from cuetrack.plugin_host.host import default_host

        store_schemas(default_host().registry)


def _generate(registry: Any) -> str:
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    out: list[str] = [
        "# Configuration reference",
        "",
        "<!-- generated by docs/gen_reference.py from the config schemas and conf/; do not edit by hand:",
        "     run `python docs/gen_reference.py` (tests/docs/test_config_reference.py checks it) -->",
        "",
        "Every command below is a Hydra app: its config is composed from `cuetrack.conf` (the `conf/`",
        "folder of the repository, shipped in the wheel) over the dataclass schemas that cuetrack and",
        "its plugins register, so every key is typed and a misspelt key or a wrong type fails before",
        "anything runs, in one line. Set a key with `key=value`, choose a group option with",
        "`group=option`; print a command's resolved config with `--cfg job` (e.g.",
        "`cuetrack-track --cfg job`). Third-party plugins add their own keys under",
        "`tracker.cue_params.<name>` etc.; `cuetrack-track --cfg job` shows them. The other commands",
        "(`cuetrack-report`, `cuetrack-import`, `cuetrack-render-video`, `cuetrack-train-skin`,",
        "`cuetrack-plugins`) take plain arguments: see [commands](commands.md).",
        "",
        "## Environment variables",
        "",
        "| variable | default | meaning |",
        "|---|---|---|",
        *[f"| `{name}` | {default} | {doc} |" for name, default, doc in ENVIRONMENT],
        "",
        "## Config groups",
        "",
        "| group | options | default in track / eval / simulate |",
        "|---|---|---|",
    ]
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        composed = {name: compose(config_name=name) for name in COMMANDS}
        trackers = registry.names("tracker")
        tracker_cfgs = {
            t: compose(config_name="track", overrides=[f"tracker={t}"]).tracker for t in trackers
        }
        source_cfgs = {
            s: compose(config_name="track", overrides=[f"source={s}"]).source
            for s in yaml_options("source")
        }
        hydra_run = compose(config_name="track", return_hydra_config=True).hydra
    GlobalHydra.instance().clear()

    def default_in(group: str) -> str:
        values = []
        for name in ("track", "eval", "simulate"):
            node = composed[name].get(group)
            if group == "tracker" and node is not None:
                values.append(str(node.get("_name")))
            elif group == "scenario" and node is not None:
                values.append(str(node.get("name")))
            elif group == "source" and node is not None:
                values.append(str(node.get("kind")))
            else:
                values.append("-")
        return " / ".join(f"`{v}`" if v != "-" else v for v in values)

    out += [
        f"| `tracker` | {', '.join(f'`{t}`' for t in trackers)} (every registered tracker) | {default_in('tracker')} |",
        f"| `scenario` | {', '.join(f'`{s}`' for s in yaml_options('scenario'))} | {default_in('scenario')} |",
        f"| `source` | {', '.join(f'`{s}`' for s in yaml_options('source'))} (`cuetrack-track` only) | {default_in('source')} |",
        f"| `experiment` | {', '.join(f'`{s}`' for s in yaml_options('experiment'))} (`cuetrack-eval` only) | - / `null` / - |",
        "| `hydra/launcher` | `basic` (Hydra's), `joblib` (hydra-joblib-launcher), `submitit_slurm`, `submitit_local` (hydra-submitit-launcher), `ray` (hydra-ray-launcher) | `basic` |",
        "",
    ]
    for name, command in COMMANDS.items():
        cfg = composed[name]
        yaml = f"conf/{name}.yaml"
        out += [f"## `{command}` (`{yaml}`)", ""]
        out += _table(rows(cfg, skip=GROUPS_DOCUMENTED_APART))
        out.append("")
    for tracker, node in tracker_cfgs.items():
        spec = registry.get("tracker", tracker)
        out += [f"## `tracker={tracker}`", "", f"{spec.summary}. Keys are `tracker.<key>`.", ""]
        out += _table(rows(node))
        out.append("")
    out += ["## `source` (`cuetrack-track`)", ""]
    for source, node in source_cfgs.items():
        out += [f"### `source={source}`", "", first_comment("source", source), ""]
        out += _table(rows(node, prefix="source."))
        out.append("")
    from cuetrack.sim.schema import ScenarioConfig

    out += [
        "## `scenario`: the simulated scenes",
        "",
        "A scenario is a YAML file in the group `scenario` (`conf/scenario/<name>.yaml`, or a folder of",
        "your own given with `--config-dir`: see [add a scenario](../how-to/add-a-scenario.md)),",
        "typed by `cuetrack.sim.schema.ScenarioConfig`. Coordinates are room coordinates: `x` metres",
        "right of the left camera, `y` metres above the floor, `z` metres forward.",
        "",
        "| option | duration (s) | description |",
        "|---|---|---|",
    ]
    import yaml as pyyaml

    for scenario in yaml_options("scenario"):
        text = (
            importlib.resources.files("cuetrack.conf")
            .joinpath("scenario", f"{scenario}.yaml")
            .read_text()
        )
        data = pyyaml.safe_load(text)
        out.append(
            f"| `{scenario}` | {data.get('duration', ScenarioConfig.duration)} | {data.get('description', '')} |"
        )
    out += [
        "",
        "Keys of a scenario (`scenario.<key>` on the command line), with the schema's defaults:",
        "",
    ]
    out += _table(dataclass_rows(ScenarioConfig, "scenario."))
    out.append("")
    out += ["## `experiment` (`cuetrack-eval`)", ""]
    for exp in yaml_options("experiment"):
        out.append(
            f"- `experiment={exp}`: {first_comment('experiment', exp)} See `conf/experiment/{exp}.yaml`."
        )
    out += [
        "",
        "## `hydra` (every Hydra command; `conf/hydra/default.yaml`)",
        "",
        "| key | default |",
        "|---|---|",
        f"| `hydra.run.dir` | `{hydra_run.run._get_node('dir')._value()}` |",
        f"| `hydra.sweep.dir` | `{hydra_run.sweep._get_node('dir')._value()}` |",
        f"| `hydra.sweep.subdir` | `{hydra_run.sweep._get_node('subdir')._value()}` |",
        f"| `hydra.job.chdir` | `{str(hydra_run.job.chdir).lower()}` |",
        "",
        "Launchers and their keys: [run a sweep on a cluster](../how-to/run-a-sweep-on-a-cluster.md).",
        "",
    ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args(argv)
    text = generate()
    if args.check:
        if PAGE.read_text(encoding="utf-8") != text:
            print(f"{PAGE} is out of date: run python docs/gen_reference.py", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text, encoding="utf-8")
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
