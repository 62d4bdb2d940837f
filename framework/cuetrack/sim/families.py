"""Scene families: each family is a kind of scene whose seed draws every nuisance factor.

``draw_scene("walk", 10007)`` returns the full :class:`~cuetrack.sim.schema.SimulateConfig` of
one scene of the family ``walk``: the camera rig (image size, focal length, lens distortion,
baseline, vergence, height, roll), each camera's colour response, noise, blur and compression,
the frame rate and its timing jitter and dropped frames, the room, clutter, the lighting and its
changes, the person's look (face photograph, skin, hair, head size and shape, clothes) and the
motion of the family. The renderer then gives exact ground truth as for any scenario.

Seeds are split (:func:`split_of`): 0-999 are the *development* split (tuning, tests, figures),
10,000 and above the *held-out* split (reported, never tuned on); 1,000-9,999 are unused.

Every range is a field of :class:`Ranges` (one place for each,
:mod:`cuetrack.sim.family_ranges`); the nuisances are drawn by :mod:`cuetrack.sim.family_draws`;
a family is a build function (:mod:`cuetrack.sim.family_motions`) that makes the motion and the
family's special objects, and may narrow or widen some ranges (:attr:`Family.ranges`). The generator of a scene is
``np.random.default_rng(SeedSequence(seed, spawn_key=(crc32(family),)))``: the same seed draws
a different scene in each family, and the same (family, seed) always the same scene.
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.sim.family_draws import (
    draw_camera_response,
    draw_clutter,
    draw_lighting,
    draw_person,
    draw_rig,
    draw_room,
    draw_timing,
    fit_budget,
)
from cuetrack.sim.family_motions import (
    FamilyContext,
    Motion,
    build_crossing,
    build_crouch,
    build_distractor,
    build_fast,
    build_leave_return,
    build_lighting,
    build_occlusion,
    build_turn_away,
    build_walk,
)
from cuetrack.sim.family_ranges import DEFAULT_RANGES, SKIN_TONES, Interval, Ranges, uniform
from cuetrack.sim.schema import (
    ScenarioConfig,
    SimulateConfig,
)

__all__ = [
    "DEFAULT_RANGES",
    "DEV_SEEDS",
    "FAMILIES",
    "HELDOUT_START",
    "SKIN_TONES",
    "Family",
    "Interval",
    "Ranges",
    "draw_scene",
    "family_config",
    "family_rng",
    "list_families",
    "resized",
    "split_of",
]

#: Development seeds (tuning, tests, figures in issues and docs).
DEV_SEEDS = range(0, 1000)
#: The first held-out seed; every seed from here up is held out (reported, never tuned on).
HELDOUT_START = 10_000


def split_of(seed: int) -> str:
    """``"dev"`` for seeds 0-999, ``"heldout"`` for seeds >= 10000.

    Raises
    ------
    ValueError
        Any other seed (1000-9999 are unused, negative seeds do not exist).
    """
    seed = int(seed)
    if seed in DEV_SEEDS:
        return "dev"
    if seed >= HELDOUT_START:
        return "heldout"
    raise ValueError(
        f"scene seed {seed} is in no split: development seeds are 0-999, held-out seeds "
        f">= {HELDOUT_START} (1000-9999 are unused)"
    )


@dataclass(frozen=True)
class Family:
    """A scene family: its motion (and special objects), ranges and a one-line description."""

    name: str
    description: str
    build: Callable[[FamilyContext], None]
    ranges: Ranges = DEFAULT_RANGES


FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family("walk", "walking about the room, face mostly towards the cameras", build_walk),
        Family("occlusion", "a panel passes between the cameras and the person", build_occlusion),
        Family(
            "turn_away", "the person turns their back for 1-4 s, once or twice", build_turn_away
        ),
        Family(
            "lighting",
            "strong brightness and colour-temperature changes with flicker",
            build_lighting,
        ),
        Family(
            "distractor",
            "skin-coloured objects, face pictures and posters, maybe a second person",
            build_distractor,
        ),
        Family(
            "fast",
            "zig-zags at 1.2-2.5 m/s with sudden reversals",
            build_fast,
            dataclasses.replace(DEFAULT_RANGES, duration=(4.0, 7.0)),
        ),
        Family("crouch", "crouching and sitting down, standing up again", build_crouch),
        Family(
            "leave_return",
            "the person leaves both views for 1-3 s and comes back",
            build_leave_return,
            dataclasses.replace(DEFAULT_RANGES, duration=(7.0, 10.0)),
        ),
        Family(
            "lens",
            "strong lens distortion (barrel or pincushion) and wide fields of view",
            build_walk,
            dataclasses.replace(DEFAULT_RANGES, k1=(-0.3, -0.15), hfov=(70.0, 95.0)),
        ),
        Family("crossing", "a second person walks across behind the tracked one", build_crossing),
    )
}


def list_families() -> list[str]:
    """Names of the scene families."""
    return list(FAMILIES)


def family_rng(family: str, seed: int) -> np.random.Generator:
    """The generator that draws scene ``seed`` of ``family`` (one stream per family)."""
    key = zlib.crc32(family.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(key,)))


def draw_scene(family: str, seed: int) -> SimulateConfig:
    """The scene ``seed`` of ``family``: a complete, validated :class:`SimulateConfig`.

    Raises
    ------
    ConfigError
        An unknown family, or a seed in no split (:func:`split_of`).
    """
    if family not in FAMILIES:
        raise ConfigError(f"unknown family '{family}'; known: {', '.join(list_families())}")
    try:
        split = split_of(seed)
    except ValueError as exc:
        raise ConfigError(f"family={family} seed={seed}: {exc}") from None
    spec = FAMILIES[family]
    ranges = spec.ranges
    rng = family_rng(family, seed)
    cfg = SimulateConfig(seed=int(seed), family=family, progress=False)
    # Order matters for reproducibility only within this function: never reorder the draws.
    draw_timing(cfg, rng, ranges)
    rig = draw_rig(cfg, rng, ranges)
    draw_camera_response(cfg, rng, ranges)
    duration = fit_budget(cfg, uniform(rng, ranges.duration), ranges)
    room = draw_room(rng, ranges)
    lighting = draw_lighting(rng, ranges, duration)
    height = uniform(rng, ranges.standing_head_height)
    motion = Motion(rng, ranges, rig, height)
    person = draw_person(rng, ranges, [])
    ctx = FamilyContext(
        rng=rng,
        ranges=ranges,
        cfg=cfg,
        motion=motion,
        duration=duration,
        still=uniform(rng, ranges.still),
        room=room,
        lighting=lighting,
        person=person,
    )
    ctx.objects.extend(draw_clutter(rng, ranges, room, rig))
    spec.build(ctx)
    person.keyframes = motion.keys
    cfg.scenario = ScenarioConfig(
        name=f"{family}@{seed}",
        description=f"family {family}, scene seed {seed} ({split} split): {spec.description}",
        duration=duration,
        interpolation=ctx.interpolation,
        person=person,
        people=ctx.people,
        objects=ctx.objects,
        lighting=ctx.lighting,
        faults=[],
        room=room,
    )
    from cuetrack.sim.config import validate

    validate(cfg)
    return cfg


def family_config(
    family: str,
    seed: int,
    n_frames: int | None = None,
    width: int | None = None,
    height: int | None = None,
) -> SimulateConfig:
    """:func:`draw_scene`, optionally shortened to ``n_frames`` and at another image size (same
    field of view, :func:`resized`): the scene of ``cuetrack-eval sequence=family:NAME``."""
    cfg = draw_scene(family, seed)
    if width is not None or height is not None:
        cfg = resized(cfg, width, height)
    cfg.n_frames = None if n_frames is None else int(n_frames)
    from cuetrack.sim.config import validate

    validate(cfg)
    return cfg


def resized(
    cfg: SimulateConfig, width: int | None = None, height: int | None = None
) -> SimulateConfig:
    """A copy of ``cfg`` at another image size with the same field of view (focal lengths and
    principal point scaled with the width), for small test renders of a family scene."""
    out = dataclasses.replace(cfg, camera=dataclasses.replace(cfg.camera))
    w = cfg.width if width is None else int(width)
    h = cfg.height if height is None else int(height)
    scale = w / cfg.width
    cam = out.camera
    from cuetrack.sim.config import focal_of

    cam.focal = focal_of(cfg) * scale
    if cam.right_focal is not None:
        cam.right_focal = cam.right_focal * scale
    if cam.principal_point is not None:
        cam.principal_point = [
            cam.principal_point[0] * scale,
            cam.principal_point[1] * h / cfg.height,
        ]
    out.width, out.height = w, h
    return out
