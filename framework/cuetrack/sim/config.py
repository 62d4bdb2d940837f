"""Loading, composing and checking simulator configs without Hydra's command line.

:func:`compose_config` gives the same :class:`~cuetrack.sim.schema.SimulateConfig` that
``cuetrack-simulate scenario=NAME key=value ...`` composes, for the Python API and the cache.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import json
import math
import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from cuetrack.errors import ConfigError, hydra_error_line
from cuetrack.sim.schema import (
    DEFAULT_FOCAL_RATIO,
    Keyframe,
    ScenarioConfig,
    SimulateConfig,
)

#: Bumped whenever the renderer's output changes for the same config: it keys the cache.
RENDERER_VERSION = "1"
#: Version of the skin recolouring of chosen face photos (``face_image``); see :func:`config_hash`.
FACE_RECOLOUR_VERSION = 2

SHIRT_PATTERNS = ("plain", "stripes", "checks", "noise")
OBJECT_TEXTURES = ("plain", "stripes", "checks", "noise", "wood", "face")
OBJECT_SHAPES = ("box", "sphere", "poster")
FAULT_KINDS = ("black", "frozen", "missing")
INTERPOLATIONS = ("pchip", "linear")
FLOOR_TEXTURES = ("tiles", "wood", "plain")
WALL_TEXTURES = ("wallpaper", "plain", "stripes")


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``cuetrack.conf/scenario``."""
    folder = importlib.resources.files("cuetrack.conf").joinpath("scenario")
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_scenario(scenario: str | os.PathLike[str] | ScenarioConfig | dict | DictConfig) -> Any:
    """A scenario as an OmegaConf node typed by :class:`ScenarioConfig`.

    Parameters
    ----------
    scenario : str, path, ScenarioConfig, dict or DictConfig
        A shipped scenario's name (``"walk"``), the path of a scenario YAML file, or the config.

    Raises
    ------
    ConfigError
        Unknown name, unreadable file, unknown key or wrong type.
    """
    base = OmegaConf.structured(ScenarioConfig)
    if isinstance(scenario, ScenarioConfig):
        return OmegaConf.merge(base, OmegaConf.structured(scenario))
    if isinstance(scenario, (dict, DictConfig)):
        where = "scenario"
        data: Any = scenario
    else:
        text = str(scenario)
        path = Path(text)
        if text.endswith((".yaml", ".yml")) or path.is_file():
            if not path.is_file():
                raise ConfigError(f"scenario file '{path}' does not exist")
            where = str(path)
        else:
            resource = importlib.resources.files("cuetrack.conf").joinpath(
                "scenario", f"{text}.yaml"
            )
            if not resource.is_file():
                raise ConfigError(
                    f"unknown scenario '{text}'; known: {', '.join(list_scenarios())}"
                )
            where = f"scenario/{text}.yaml"
            path = Path(str(resource))
        try:
            data = OmegaConf.load(path)
        except (OSError, OmegaConfBaseException, ValueError) as exc:
            raise ConfigError(f"{where}: {hydra_error_line(exc)}") from None
    try:
        return OmegaConf.merge(base, data)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"{where}: {hydra_error_line(exc)}") from None


def compose_config(
    scenario: str | os.PathLike[str] | ScenarioConfig | dict | DictConfig = "walk",
    seed: int = 0,
    n_frames: int | None = None,
    **overrides: Any,
) -> SimulateConfig:
    """The full, validated simulator config.

    Parameters
    ----------
    scenario : str, path or config
        See :func:`load_scenario`.
    seed : int
    n_frames : int or None
        None: the scenario's duration times fps.
    **overrides
        Further :class:`SimulateConfig` fields, nested as dicts:
        ``width=320, camera={"focal": 400}, noise={"std": 0}``.

    Raises
    ------
    ConfigError
        A bad key, type or value.
    """
    node = OmegaConf.structured(SimulateConfig)
    try:
        node = OmegaConf.merge(
            node,
            {"scenario": load_scenario(scenario), "seed": seed, "n_frames": n_frames},
            overrides,
        )
        cfg = OmegaConf.to_object(node)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"config: {hydra_error_line(exc)}") from None
    assert isinstance(cfg, SimulateConfig)
    validate(cfg)
    return cfg


def to_simulate_config(node: Any) -> SimulateConfig:
    """A Hydra-composed ``DictConfig`` (or a SimulateConfig) as a validated SimulateConfig."""
    if isinstance(node, SimulateConfig):
        cfg = node
    else:
        try:
            scene = scene_node_of(node)
            merged = OmegaConf.merge(OmegaConf.structured(SimulateConfig), scene)
            cfg = OmegaConf.to_object(merged)  # type: ignore[assignment]
        except OmegaConfBaseException as exc:
            raise ConfigError(f"config: {hydra_error_line(exc)}") from None
    validate(cfg)
    return cfg


#: Keys of ``cuetrack-simulate``'s command node (SimulateCommandConfig) that are not the scene's.
COMMAND_ONLY_KEYS = ("scene_seed", "plugins")


def scene_node_of(node: Any) -> DictConfig:
    """The scene's config of a composed ``simulate`` node: ``seed`` set to ``scene_seed`` where
    that is given, and without the command-only keys, so that the command, the Python API and the
    cache hash the same config."""
    data = OmegaConf.to_container(node, resolve=False) if OmegaConf.is_config(node) else dict(node)
    if not isinstance(data, dict):
        raise ConfigError("config: a simulate config must be a mapping")
    scene_seed = data.pop("scene_seed", None)
    for key in COMMAND_ONLY_KEYS:
        data.pop(key, None)
    if scene_seed is not None:
        data["seed"] = scene_seed
    return OmegaConf.create(data)


def parse_colour(text: str, where: str) -> tuple[float, float, float]:
    """``"#rrggbb"`` as BGR floats in [0, 1] (OpenCV's channel order)."""
    value = str(text).strip()
    if len(value) == 7 and value[0] == "#":
        try:
            r, g, b = (int(value[i : i + 2], 16) for i in (1, 3, 5))
        except ValueError:
            pass
        else:
            return b / 255.0, g / 255.0, r / 255.0
    raise ConfigError(f"config '{where}': colour must be '#rrggbb', got '{text}'")


def _check(condition: bool, where: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"config '{where}': {message}")


def _finite(value: float) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def _check_keyframes(keys: list[Keyframe], where: str) -> None:
    _check(len(keys) > 0, where, "needs at least one keyframe")
    times = [k.t for k in keys]
    for i, k in enumerate(keys):
        for name in ("t", "x", "y", "z", "yaw", "head_yaw", "head_pitch"):
            _check(_finite(getattr(k, name)), f"{where}[{i}].{name}", "must be a finite number")
    _check(
        all(b > a for a, b in zip(times, times[1:])),
        where,
        f"keyframe times must increase, got {times}",
    )


def _check_face(name: str | None, where: str) -> None:
    from cuetrack.sim.textures import list_faces

    if name is not None:
        _check(name in list_faces(), where, f"one of {list_faces()}, got '{name}'")


def validate(cfg: SimulateConfig) -> None:
    """Range and name checks Hydra's types cannot express.

    Raises
    ------
    ConfigError
        Naming the key at fault, e.g. ``config 'fps': must be positive, got -5.0``.
    """
    _check(_finite(cfg.fps) and cfg.fps > 0, "fps", f"must be positive, got {cfg.fps}")
    _check(cfg.width >= 16 and cfg.height >= 16, "width/height", "must be at least 16 pixels")
    _check(cfg.width <= 8192 and cfg.height <= 8192, "width/height", "must be at most 8192 pixels")
    if cfg.n_frames is not None:
        _check(cfg.n_frames >= 1, "n_frames", f"must be at least 1 (or null), got {cfg.n_frames}")
    cam = cfg.camera
    if cam.focal is not None:
        _check(
            _finite(cam.focal) and cam.focal > 0,
            "camera.focal",
            f"must be positive, got {cam.focal}",
        )
    if cam.right_focal is not None:
        _check(cam.right_focal > 0, "camera.right_focal", "must be positive")
    _check(_finite(cam.baseline) and cam.baseline != 0, "camera.baseline", "must be non-zero")
    _check(len(cam.distortion) in (4, 5, 8), "camera.distortion", "needs 4, 5 or 8 coefficients")
    _check(0 < cam.height < cfg.scenario.room.height, "camera.height", "must be inside the room")
    _check(-60 < cam.pitch < 60, "camera.pitch", "must be within +-60 degrees")
    _check(len(cam.right_rotation) == 3, "camera.right_rotation", "needs 3 angles")
    if cam.principal_point is not None:
        _check(len(cam.principal_point) == 2, "camera.principal_point", "needs (cx, cy)")
    _check(-90 < cam.yaw < 90, "camera.yaw", "must be within +-90 degrees")
    _check(-45 < cam.roll < 45, "camera.roll", "must be within +-45 degrees")
    if cam.right_distortion is not None:
        _check(
            len(cam.right_distortion) in (4, 5, 8),
            "camera.right_distortion",
            "needs 4, 5 or 8 coefficients",
        )
    for side in ("left", "right"):
        response = getattr(cfg.effects, side)
        where = f"effects.{side}"
        _check(
            len(response.gain) == 3 and all(g >= 0 for g in response.gain),
            f"{where}.gain",
            "needs 3 values >= 0",
        )
        _check(0.2 <= response.gamma <= 5, f"{where}.gamma", "must be in [0.2, 5]")
        _check(0 <= response.vignetting < 1, f"{where}.vignetting", "must be in [0, 1)")
        if response.noise is not None:
            _check(response.noise >= 0, f"{where}.noise", "must be >= 0")
    _check(cfg.effects.motion_blur >= 0, "effects.motion_blur", "must be >= 0 seconds")
    _check(0 <= cfg.effects.jpeg_quality <= 100, "effects.jpeg_quality", "must be in 0..100")
    _check(cfg.timing.jitter >= 0, "timing.jitter", "must be >= 0")
    _check(0 <= cfg.timing.drop < 0.5, "timing.drop", "must be in [0, 0.5)")
    _check(cfg.noise.std >= 0, "noise.std", f"must be >= 0, got {cfg.noise.std}")
    _check(cfg.noise.blur >= 0, "noise.blur", f"must be >= 0, got {cfg.noise.blur}")
    _check(len(cfg.noise.right_gain) == 3, "noise.right_gain", "needs 3 values (R, G, B)")

    sc = cfg.scenario
    _check(_finite(sc.duration) and sc.duration > 0, "scenario.duration", "must be positive")
    _check(sc.interpolation in INTERPOLATIONS, "scenario.interpolation", f"one of {INTERPOLATIONS}")
    _check(sc.jitter >= 0, "scenario.jitter", "must be >= 0")
    room = sc.room
    _check(room.width > 1 and room.depth > 1 and room.height > 1, "scenario.room", "too small")
    _check(0 < room.back < room.depth, "scenario.room.back", "must be inside the room")
    _check(room.floor in FLOOR_TEXTURES, "scenario.room.floor", f"one of {FLOOR_TEXTURES}")
    _check(room.walls in WALL_TEXTURES, "scenario.room.walls", f"one of {WALL_TEXTURES}")
    for key in ("wall_colour", "floor_colour"):
        if getattr(room, key) is not None:
            parse_colour(getattr(room, key), f"scenario.room.{key}")
    for i, person in enumerate([sc.person, *sc.people]):
        where = "scenario.person" if i == 0 else f"scenario.people[{i - 1}]"
        _check_keyframes(person.keyframes, f"{where}.keyframes")
        _check(0.03 < person.head_radius < 0.3, f"{where}.head_radius", "must be in (0.03, 0.3) m")
        for key in ("skin", "hair", "trousers"):
            parse_colour(getattr(person, key), f"{where}.{key}")
        parse_colour(person.shirt.colour, f"{where}.shirt.colour")
        parse_colour(person.shirt.colour2, f"{where}.shirt.colour2")
        _check(
            person.shirt.pattern in SHIRT_PATTERNS,
            f"{where}.shirt.pattern",
            f"one of {SHIRT_PATTERNS}",
        )
        _check(person.shirt.period > 0, f"{where}.shirt.period", "must be positive")
        if person.head_shape is not None:
            _check(
                len(person.head_shape) == 3 and all(0.6 <= a <= 1.5 for a in person.head_shape),
                f"{where}.head_shape",
                "needs 3 semi-axis factors in [0.6, 1.5]",
            )
        _check_face(person.face_image, f"{where}.face_image")
    for i, obj in enumerate(sc.objects):
        where = f"scenario.objects[{i}]"
        _check(obj.shape in OBJECT_SHAPES, f"{where}.shape", f"one of {OBJECT_SHAPES}")
        _check(obj.texture in OBJECT_TEXTURES, f"{where}.texture", f"one of {OBJECT_TEXTURES}")
        needed = {"box": 3, "sphere": 1, "poster": 2}[obj.shape]
        _check(
            len(obj.size) >= needed and all(s > 0 for s in obj.size[:needed]),
            f"{where}.size",
            f"a {obj.shape} needs {needed} positive sizes",
        )
        parse_colour(obj.colour, f"{where}.colour")
        parse_colour(obj.colour2, f"{where}.colour2")
        _check(obj.period > 0, f"{where}.period", "must be positive")
        _check_face(obj.face_image, f"{where}.face_image")
        _check_keyframes(obj.keyframes, f"{where}.keyframes")
    for i, key in enumerate(sc.lighting.keys):  # type: ignore[assignment]
        where = f"scenario.lighting.keys[{i}]"
        _check(key.gain >= 0, f"{where}.gain", "must be >= 0")  # type: ignore[attr-defined]
        _check(
            len(key.cast) == 3 and all(c >= 0 for c in key.cast),  # type: ignore[attr-defined]
            f"{where}.cast",
            "needs 3 values >= 0",
        )
    times = [k.t for k in sc.lighting.keys]
    _check(
        all(b > a for a, b in zip(times, times[1:])),
        "scenario.lighting.keys",
        "times must increase",
    )
    _check(sc.lighting.flicker >= 0, "scenario.lighting.flicker", "must be >= 0")
    _check(len(sc.lighting.direction) == 3, "scenario.lighting.direction", "needs 3 values")
    for i, fault in enumerate(sc.faults):
        where = f"scenario.faults[{i}]"
        _check(
            fault.kind in FAULT_KINDS, f"{where}.kind", f"one of {FAULT_KINDS}, got '{fault.kind}'"
        )
        _check(fault.camera in (0, 1), f"{where}.camera", "must be 0 (left) or 1 (right)")
        _check(fault.t1 > fault.t0, f"{where}", "t1 must be after t0")


def focal_of(cfg: SimulateConfig) -> float:
    """The left camera's focal length in pixels (``camera.focal`` or the width-based default)."""
    if cfg.camera.focal is not None:
        return float(cfg.camera.focal)
    return DEFAULT_FOCAL_RATIO * cfg.width


def n_frames_of(cfg: SimulateConfig) -> int:
    """Frames in the rendered scene: ``n_frames`` or ``round(duration * fps)`` (at least 1)."""
    if cfg.n_frames is not None:
        return int(cfg.n_frames)
    return max(1, int(round(cfg.scenario.duration * cfg.fps)))


def _drop_extensions_at_default(data: dict[Any, Any]) -> None:
    """Remove keys added after renderer version 1 where they hold their default (in place).

    A scene that does not use them then hashes as before they existed: the cache folders of
    the shipped scenarios keep their names (their pixels are unchanged).
    """
    defaults = OmegaConf.to_container(OmegaConf.structured(SimulateConfig), resolve=True)
    assert isinstance(defaults, dict)
    for key in ("effects", "timing", "family"):
        if data.get(key) == defaults[key]:
            data.pop(key, None)
    camera = data.get("camera", {})
    for key in ("yaw", "roll", "right_distortion"):
        if camera.get(key) == defaults["camera"][key]:
            camera.pop(key, None)
    scenario = data.get("scenario", {})
    for person in [scenario.get("person", {}), *scenario.get("people", [])]:
        for key in ("head_shape", "face_image"):
            if person.get(key) is None:
                person.pop(key, None)
    for obj in scenario.get("objects", []):
        if obj.get("face_image") is None:
            obj.pop("face_image", None)
    room = scenario.get("room", {})
    for key in ("wall_colour", "floor_colour"):
        if room.get(key) is None:
            room.pop(key, None)


def config_hash(cfg: SimulateConfig) -> str:
    """A stable hash of everything that changes the rendered pixels (not ``out``, ``progress``)."""
    data = OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True)
    assert isinstance(data, dict)
    for key in ("out", "overwrite", "progress"):
        data.pop(key, None)
    _drop_extensions_at_default(data)
    data["n_frames"] = n_frames_of(cfg)
    payload: dict[str, Any] = {"renderer": RENDERER_VERSION, "config": data}
    people = [cfg.scenario.person, *cfg.scenario.people]
    if any(person.face_image is not None for person in people):
        # Recoloured face photos render differently since version 2 (skin only, eyes and teeth
        # kept): a scene with one must not be served from a cache folder of version 1.
        payload["face_recolour"] = FACE_RECOLOUR_VERSION
    text = json.dumps(payload, sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
