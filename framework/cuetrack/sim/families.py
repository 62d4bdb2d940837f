"""Scene families: each family is a kind of scene whose seed draws every nuisance factor.

``draw_scene("walk", 10007)`` returns the full :class:`~cuetrack.sim.schema.SimulateConfig` of
one scene of the family ``walk``: the camera rig (image size, focal length, lens distortion,
baseline, vergence, height, roll), each camera's colour response, noise, blur and compression,
the frame rate and its timing jitter and dropped frames, the room, clutter, the lighting and its
changes, the person's look (face photograph, skin, hair, head size and shape, clothes) and the
motion of the family. The renderer then gives exact ground truth as for any scenario.

Seeds are split (:func:`split_of`): 0-999 are the *development* split (tuning, tests, figures),
10,000 and above the *held-out* split (reported, never tuned on); 1,000-9,999 are unused.

Every range is a field of :class:`Ranges` (one place for each); a family is a function of the
random generator that builds the motion and the family's special objects, and may narrow or
widen some ranges (:data:`FAMILY_RANGES`). The generator of a scene is
``np.random.default_rng(SeedSequence(seed, spawn_key=(crc32(family),)))``: the same seed draws
a different scene in each family, and the same (family, seed) always the same scene.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.sim.schema import (
    CameraConfig,
    CameraResponse,
    EffectsConfig,
    Keyframe,
    LightingConfig,
    LightKey,
    NoiseConfig,
    ObjectConfig,
    PersonConfig,
    RoomConfig,
    ScenarioConfig,
    ShirtConfig,
    SimulateConfig,
    TimingConfig,
)

#: Development seeds (tuning, tests, figures in issues and docs).
DEV_SEEDS = range(0, 1000)
#: The first held-out seed; every seed from here up is held out (reported, never tuned on).
HELDOUT_START = 10_000

Interval = tuple[float, float]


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
class Ranges:
    """The range of every nuisance factor a family seed draws (uniform unless noted).

    Angles in degrees, lengths in metres, times in seconds.
    """

    # Scene length and the frontal still period at the start.
    duration: Interval = (5.0, 8.0)
    # Rendering budget, megapixel-frames per camera: a large image gets a lower frame rate
    # (as real webcams deliver 1280x720 at a few fps) and at 6 fps a shorter scene, so that a
    # sweep of every family renders in minutes (about 1 s of CPU per megapixel-frame pair).
    frame_budget: float = 25.0
    min_duration: float = 4.0
    still: Interval = (0.4, 1.2)
    # Frame timing: frame rates real cameras offer, jitter (frame periods), drop probability.
    fps_choices: tuple[float, ...] = (6.0, 10.0, 12.0, 15.0, 15.0, 20.0, 24.0, 25.0, 30.0, 60.0)
    timing_jitter: Interval = (0.0, 0.12)
    frame_drop: Interval = (0.0, 0.05)
    # Image size (width, height) and horizontal field of view.
    sizes: tuple[tuple[int, int], ...] = (
        (320, 240),
        (424, 240),
        (640, 360),
        (640, 480),
        (800, 600),
        (960, 540),
        (1280, 720),
    )
    hfov: Interval = (50.0, 80.0)
    right_focal_ratio: Interval = (0.96, 1.04)
    # Lens: k1 and k2 (k2 is raised where the lens would fold over inside the image).
    k1: Interval = (-0.3, 0.1)
    k2: Interval = (-0.05, 0.1)
    right_k1_offset: Interval = (-0.03, 0.03)
    # Rig.
    baseline: Interval = (0.1, 1.0)
    vergence: Interval = (0.0, 45.0)
    min_fixation: float = 1.5  # vergence is capped so the optical axes meet no nearer than this
    camera_height: Interval = (1.2, 2.2)
    pitch_error: Interval = (-3.0, 3.0)  # around the pitch that looks at a standing head
    roll: Interval = (-5.0, 5.0)
    right_misalignment: Interval = (-0.7, 0.7)  # each angle of the right camera
    # Camera response.
    exposure_gain: Interval = (0.75, 1.25)
    white_balance: Interval = (0.85, 1.15)  # red and blue against green
    gamma: Interval = (0.75, 1.35)
    vignetting: Interval = (0.0, 0.4)
    noise_std: Interval = (1.0, 6.0)
    optical_blur: Interval = (0.3, 1.0)
    exposure_time: Interval = (0.0, 0.03)  # motion blur (at most one frame period)
    jpeg_probability: float = 0.6
    jpeg_quality: Interval = (45.0, 95.0)
    # Lighting.
    light_gain: Interval = (0.55, 1.3)
    colour_temperature: Interval = (0.0, 1.0)  # 0 warm (tungsten) .. 1 cool (daylight)
    light_changes: tuple[int, int] = (0, 2)  # gain/cast keyframes after the start
    light_change_gain: Interval = (0.8, 1.25)  # factor of each change
    flicker: Interval = (0.0, 0.02)
    ambient: Interval = (0.35, 0.65)
    diffuse: Interval = (0.4, 0.8)
    light_elevation: Interval = (30.0, 80.0)  # degrees below the horizontal
    # The person.
    head_radius: Interval = (0.08, 0.11)
    head_width: Interval = (0.85, 1.05)  # semi-axes as multiples of the radius
    head_height: Interval = (1.05, 1.3)
    head_depth: Interval = (0.92, 1.12)
    standing_head_height: Interval = (1.5, 1.85)
    skin_jitter: float = 0.06  # relative brightness jitter of the drawn skin tone
    shirt_period: Interval = (0.04, 0.2)
    # Motion.
    distance: Interval = (1.4, 4.0)  # head distance from the cameras
    walk_speed: Interval = (0.3, 1.2)  # mean speed of a leg (the smooth peak is up to 1.5 x)
    waypoints: tuple[int, int] = (2, 4)
    body_turn: Interval = (-35.0, 35.0)
    head_turn: Interval = (-20.0, 20.0)
    head_nod: Interval = (-10.0, 15.0)
    # The room and its clutter.
    room_width: Interval = (5.0, 9.0)
    room_depth: Interval = (6.0, 9.0)
    room_height: Interval = (2.5, 3.2)
    room_back: Interval = (0.3, 1.0)
    clutter: tuple[int, int] = (0, 4)


DEFAULT_RANGES = Ranges()

SKIN_TONES = (
    "#f3d3bd",
    "#e8bf9f",
    "#d2a68e",
    "#c68863",
    "#a86b4a",
    "#8d5b3d",
    "#6b4230",
    "#4a2e22",
)
HAIR_COLOURS = (
    "#1c1612",
    "#2e2018",
    "#4a3323",
    "#6a4a2e",
    "#7a6444",
    "#a8804f",
    "#c9a878",
    "#8c8a86",
    "#d8d4cc",
    "#8a3c1c",
)
PATTERNS = ("plain", "stripes", "checks", "noise")
FLOORS = ("tiles", "wood", "plain")
WALLS = ("wallpaper", "plain", "stripes")
# Warm (tungsten) to cool (daylight) colour cast, RGB multipliers.
WARM_CAST = np.array([1.18, 1.0, 0.72])
COOL_CAST = np.array([0.86, 0.97, 1.2])


# ---------------------------------------------------------------------------------- helpers


def _u(rng: np.random.Generator, interval: Interval) -> float:
    return float(rng.uniform(interval[0], interval[1]))


def _i(rng: np.random.Generator, bounds: tuple[int, int]) -> int:
    return int(rng.integers(bounds[0], bounds[1] + 1))


def _hex(rgb: np.ndarray) -> str:
    r, g, b = (int(round(float(np.clip(c, 0.0, 1.0)) * 255)) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


def _rgb(text: str) -> np.ndarray:
    return np.array([int(text[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])


def _colour(rng: np.random.Generator, saturation: Interval, value: Interval) -> str:
    """A random colour of hue anywhere, saturation and value in the intervals (HSV)."""
    h, s, v = rng.uniform(0, 1), _u(rng, saturation), _u(rng, value)
    k = (np.array([5.0, 3.0, 1.0]) + h * 6.0) % 6.0
    rgb = v - v * s * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)
    return _hex(rgb)


def _round(value: float, digits: int = 4) -> float:
    return float(round(value, digits))


def _faces() -> list[str]:
    from cuetrack.sim.textures import list_faces

    return list_faces()


def _monotone_k2(k1: float, k2: float, rd_max: float) -> float:
    """The least k2 >= the drawn one for which the lens maps the whole image one-to-one.

    ``rd_max`` is the image corner's distorted normalised radius (pixels / focal). The distorted
    radius ``r (1 + k1 r^2 + k2 r^4)`` must keep increasing until it is 15 % beyond the corner
    (a lens whose image folds over has no inverse there).
    """
    r = np.linspace(0.0, 4.0, 4001)
    for _ in range(200):
        rd = r * (1.0 + k1 * r**2 + k2 * r**4)
        rising = np.diff(rd) > 0
        reach = rd[: int(np.argmin(rising))].max() if not rising.all() else rd.max()
        if reach >= 1.15 * rd_max:
            return k2
        k2 += 0.005
    return k2


# ---------------------------------------------------------------------------------- rig


@dataclass
class _Rig:
    """What the motion needs to know about the drawn rig."""

    cfg: SimulateConfig
    poses: list  # CameraPose of cuetrack.sim.scene

    def in_view(self, x: float, height: float, z: float, margin: float = 0.12) -> bool:
        """Whether the room point is inside both images, ``margin`` (fraction) from the edges."""
        import cv2

        point = np.array([x, -height, z])
        for pose in self.poses:
            pc = pose.R @ (point - pose.centre)
            if pc[2] < 0.5:
                return False
            cam = pose.camera
            uv, _ = cv2.projectPoints(pc[None, :], np.zeros(3), np.zeros(3), cam.K, cam.D)
            u, v = uv.reshape(2)
            mu, mv = margin * cam.width, margin * cam.height
            if not (mu < u < cam.width - mu and mv < v < cam.height - mv):
                return False
        return True

    def out_of_view(self, x: float, height: float, z: float) -> bool:
        """Whether a head (0.25 m to each side) at the room point is outside both images."""
        import cv2

        for pose in self.poses:
            for dx in (-0.25, 0.0, 0.25):
                pc = pose.R @ (np.array([x + dx, -height, z]) - pose.centre)
                if pc[2] <= 0.05:
                    continue
                cam = pose.camera
                uv, _ = cv2.projectPoints(pc[None, :], np.zeros(3), np.zeros(3), cam.K, cam.D)
                u, v = uv.reshape(2)
                if -0.05 * cam.width < u < 1.05 * cam.width and 0 < v < cam.height:
                    return False
        return True

    def sample_point(
        self, rng: np.random.Generator, height: float, distance: Interval, tries: int = 200
    ) -> tuple[float, float]:
        """A random ``(x, z)`` seen by both cameras at head ``height`` (room coordinates)."""
        for _ in range(tries):
            z = _u(rng, distance)
            # Lateral extent the narrower view allows at that distance, then rejection.
            x = float(rng.uniform(-1.2, 1.2)) * z * 0.5 + 0.5 * self.cfg.camera.baseline
            if self.in_view(x, height, z):
                return x, z
        return self.fallback(height)

    def fallback(self, height: float) -> tuple[float, float]:
        """The point both optical axes look towards, at 2.5 m (always in view)."""
        from cuetrack.sim.scene import camera_rotation

        cam = self.cfg.camera
        z = 2.5
        axis = camera_rotation(cam.pitch, cam.yaw / 2.0, 0.0)[2]
        return float(0.5 * cam.baseline + axis[0] / max(axis[2], 0.1) * z * 0.5), z


def _draw_rig(cfg: SimulateConfig, rng: np.random.Generator, ranges: Ranges) -> _Rig:
    from cuetrack.sim.scene import Scene

    width, height = ranges.sizes[int(rng.integers(len(ranges.sizes)))]
    cfg.width, cfg.height = int(width), int(height)
    hfov = math.radians(_u(rng, ranges.hfov))
    focal = (width / 2.0) / math.tan(hfov / 2.0)
    cam = CameraConfig()
    cam.focal = _round(focal, 2)
    cam.right_focal = _round(focal * _u(rng, ranges.right_focal_ratio), 2)
    # Largest distorted normalised radius in the image (a corner), for the lens check.
    rd_max = math.hypot(width / 2.0, height / 2.0) / focal
    k1 = _u(rng, ranges.k1)
    k2 = _monotone_k2(k1, _u(rng, ranges.k2), rd_max)
    rk1 = k1 + _u(rng, ranges.right_k1_offset)
    cam.distortion = [_round(k1), _round(k2), 0.0, 0.0, 0.0]
    cam.right_distortion = [_round(rk1), _round(_monotone_k2(rk1, k2, rd_max)), 0.0, 0.0, 0.0]
    cam.baseline = _round(_u(rng, ranges.baseline), 3)
    # Toe-in: both axes turned towards each other, meeting no nearer than min_fixation.
    cap = math.degrees(2.0 * math.atan(cam.baseline / 2.0 / ranges.min_fixation))
    vergence = min(_u(rng, ranges.vergence), cap)
    cam.height = _round(_u(rng, ranges.camera_height), 3)
    # Look at a standing head 2.8 m away, give or take a few degrees.
    look = math.degrees(math.atan2(cam.height - 1.65, 2.8))
    cam.pitch = _round(look + _u(rng, ranges.pitch_error), 2)
    cam.yaw = _round(vergence / 2.0, 3)
    cam.roll = _round(_u(rng, ranges.roll), 2)
    mis = [_u(rng, ranges.right_misalignment) for _ in range(3)]
    cam.right_rotation = [_round(mis[0], 3), _round(vergence + mis[1], 3), _round(mis[2], 3)]
    cfg.camera = cam
    _, poses = Scene._make_rig(cfg)
    return _Rig(cfg, poses)


def _draw_camera_response(cfg: SimulateConfig, rng: np.random.Generator, ranges: Ranges) -> None:
    def response() -> CameraResponse:
        exposure = _u(rng, ranges.exposure_gain)
        red, blue = _u(rng, ranges.white_balance), _u(rng, ranges.white_balance)
        return CameraResponse(
            gain=[_round(exposure * red), _round(exposure), _round(exposure * blue)],
            gamma=_round(_u(rng, ranges.gamma), 3),
            vignetting=_round(_u(rng, ranges.vignetting), 3),
            noise=_round(_u(rng, ranges.noise_std), 2),
        )

    left, right = response(), response()
    exposure = min(_u(rng, ranges.exposure_time), 1.0 / cfg.fps)
    jpeg = 0
    if rng.random() < ranges.jpeg_probability:
        jpeg = int(round(_u(rng, ranges.jpeg_quality)))
    cfg.effects = EffectsConfig(left, right, _round(exposure, 4), jpeg)
    cfg.noise = NoiseConfig(std=left.noise or 0.0, blur=_round(_u(rng, ranges.optical_blur), 3))


def _draw_timing(cfg: SimulateConfig, rng: np.random.Generator, ranges: Ranges) -> None:
    cfg.fps = float(ranges.fps_choices[int(rng.integers(len(ranges.fps_choices)))])
    cfg.timing = TimingConfig(
        jitter=_round(_u(rng, ranges.timing_jitter)), drop=_round(_u(rng, ranges.frame_drop))
    )


def _fit_budget(cfg: SimulateConfig, duration: float, ranges: Ranges) -> float:
    """Lower ``cfg.fps`` (to another of the offered rates), then the duration, until the scene
    fits :attr:`Ranges.frame_budget`; returns the duration (seconds)."""
    megapixels = cfg.width * cfg.height / 1e6
    rates = sorted(set(ranges.fps_choices))
    while megapixels * cfg.fps * duration > ranges.frame_budget and cfg.fps > rates[0]:
        cfg.fps = max(r for r in rates if r < cfg.fps)
    longest = ranges.frame_budget / (megapixels * cfg.fps)
    return _round(max(ranges.min_duration, min(duration, longest)), 2)


def _cast(temperature: float) -> list[float]:
    cast = WARM_CAST * (1.0 - temperature) + COOL_CAST * temperature
    return [_round(c, 3) for c in cast]


def _draw_lighting(rng: np.random.Generator, ranges: Ranges, duration: float) -> LightingConfig:
    gain = _u(rng, ranges.light_gain)
    temperature = _u(rng, ranges.colour_temperature)
    keys = [LightKey(0.0, _round(gain, 3), _cast(temperature))]
    n_changes = _i(rng, ranges.light_changes)
    times = np.sort(rng.uniform(0.3 * duration, duration, n_changes))
    for t in times:
        gain = float(np.clip(gain * _u(rng, ranges.light_change_gain), 0.2, 2.0))
        temperature = float(np.clip(temperature + rng.normal(0.0, 0.3), 0.0, 1.0))
        keys.append(LightKey(_round(float(t), 3), _round(gain, 3), _cast(temperature)))
    # Keyframe times must increase strictly.
    keys = [k for i, k in enumerate(keys) if i == 0 or k.t > keys[i - 1].t + 1e-3]
    elevation = math.radians(_u(rng, ranges.light_elevation))
    azimuth = rng.uniform(0.0, 2.0 * math.pi)
    horizontal = math.cos(elevation)
    direction = [
        _round(horizontal * math.sin(azimuth), 3),
        _round(-math.sin(elevation), 3),
        _round(horizontal * math.cos(azimuth), 3),
    ]
    return LightingConfig(
        keys=keys,
        flicker=_round(_u(rng, ranges.flicker)),
        ambient=_round(_u(rng, ranges.ambient), 3),
        diffuse=_round(_u(rng, ranges.diffuse), 3),
        direction=direction,
    )


def _draw_room(rng: np.random.Generator, ranges: Ranges) -> RoomConfig:
    return RoomConfig(
        width=_round(_u(rng, ranges.room_width), 2),
        depth=_round(_u(rng, ranges.room_depth), 2),
        height=_round(_u(rng, ranges.room_height), 2),
        back=_round(_u(rng, ranges.room_back), 2),
        floor=FLOORS[int(rng.integers(len(FLOORS)))],
        walls=WALLS[int(rng.integers(len(WALLS)))],
        wall_colour=_colour(rng, (0.05, 0.35), (0.55, 0.9)),
        floor_colour=_colour(rng, (0.05, 0.3), (0.25, 0.7)),
    )


def _draw_person(
    rng: np.random.Generator, ranges: Ranges, keyframes: list[Keyframe], face: str | None = None
) -> PersonConfig:
    skin = _rgb(SKIN_TONES[int(rng.integers(len(SKIN_TONES)))])
    skin = skin * (1.0 + rng.uniform(-ranges.skin_jitter, ranges.skin_jitter))
    faces = _faces()
    return PersonConfig(
        keyframes=keyframes,
        head_radius=_round(_u(rng, ranges.head_radius)),
        skin=_hex(skin),
        hair=HAIR_COLOURS[int(rng.integers(len(HAIR_COLOURS)))],
        trousers=_colour(rng, (0.0, 0.6), (0.1, 0.55)),
        shirt=ShirtConfig(
            pattern=PATTERNS[int(rng.integers(len(PATTERNS)))],
            colour=_colour(rng, (0.0, 0.9), (0.15, 0.95)),
            colour2=_colour(rng, (0.0, 0.9), (0.15, 0.95)),
            period=_round(_u(rng, ranges.shirt_period), 3),
        ),
        arm_swing=_round(float(rng.uniform(8.0, 25.0)), 2),
        head_shape=[
            _round(_u(rng, ranges.head_width), 3),
            _round(_u(rng, ranges.head_height), 3),
            _round(_u(rng, ranges.head_depth), 3),
        ],
        face_image=face if face is not None else faces[int(rng.integers(len(faces)))],
    )


def _draw_clutter(
    rng: np.random.Generator, ranges: Ranges, room: RoomConfig, rig: _Rig
) -> list[ObjectConfig]:
    """Furniture, balls on stands and pictures away from the person's working area."""
    objects: list[ObjectConfig] = []
    far = room.depth - room.back
    x_mid = 0.5 * rig.cfg.camera.baseline
    for _ in range(_i(rng, ranges.clutter)):
        kind = rng.choice(["box", "box", "picture", "sphere"])
        colour = _colour(rng, (0.05, 0.8), (0.2, 0.9))
        colour2 = _colour(rng, (0.05, 0.8), (0.1, 0.7))
        texture = str(rng.choice(["plain", "stripes", "checks", "noise", "wood"]))
        if kind == "picture":  # on the far wall
            w, h = _u(rng, (0.4, 1.4)), _u(rng, (0.3, 1.0))
            x = x_mid + _u(rng, (-room.width / 2 + w, room.width / 2 - w))
            objects.append(
                ObjectConfig(
                    shape="poster",
                    size=[_round(w, 3), _round(h, 3)],
                    texture=texture,
                    colour=colour,
                    colour2=colour2,
                    period=_round(_u(rng, (0.05, 0.3)), 3),
                    keyframes=[
                        Keyframe(x=_round(x, 3), y=_round(_u(rng, (1.0, 2.0)), 3), z=far - 0.02)
                    ],
                )
            )
            continue
        # Beside the working area (|x| > 1.4 m) or behind it (z > 4.6 m).
        if rng.random() < 0.5 and far > 5.2:
            z = _u(rng, (4.6, far - 0.5))
            x = x_mid + _u(rng, (-room.width / 2 + 0.6, room.width / 2 - 0.6))
        else:
            z = _u(rng, (1.5, far - 0.5))
            side = 1.0 if rng.random() < 0.5 else -1.0
            x = x_mid + side * _u(rng, (1.5, room.width / 2 - 0.5))
        if kind == "sphere":
            r = _u(rng, (0.08, 0.2))
            top = _u(rng, (0.6, 1.6))
            objects.append(
                ObjectConfig(
                    shape="sphere",
                    size=[_round(r, 3)],
                    texture=texture,
                    colour=colour,
                    colour2=colour2,
                    keyframes=[Keyframe(x=_round(x, 3), y=_round(top + r, 3), z=_round(z, 3))],
                )
            )
            objects.append(_stand(x, z, top))
        else:
            w, h, d = _u(rng, (0.3, 1.4)), _u(rng, (0.3, 1.9)), _u(rng, (0.3, 0.8))
            objects.append(
                ObjectConfig(
                    shape="box",
                    size=[_round(w, 3), _round(h, 3), _round(d, 3)],
                    texture=texture,
                    colour=colour,
                    colour2=colour2,
                    period=_round(_u(rng, (0.05, 0.3)), 3),
                    keyframes=[
                        Keyframe(
                            x=_round(x, 3),
                            y=_round(h / 2, 3),
                            z=_round(z, 3),
                            yaw=_round(_u(rng, (-40, 40)), 2),
                        )
                    ],
                )
            )
    return objects


def _stand(x: float, z: float, top: float) -> ObjectConfig:
    return ObjectConfig(
        shape="box",
        size=[0.05, _round(top, 3), 0.05],
        texture="plain",
        colour="#3c3c3c",
        keyframes=[Keyframe(x=_round(x, 3), y=_round(top / 2, 3), z=_round(z, 3))],
    )


# ---------------------------------------------------------------------------------- motion


@dataclass
class _Motion:
    """A trajectory under construction: keyframes of the tracked head."""

    rng: np.random.Generator
    ranges: Ranges
    rig: _Rig
    height: float
    keys: list[Keyframe] = dataclasses.field(default_factory=list)

    @property
    def t(self) -> float:
        return self.keys[-1].t if self.keys else 0.0

    def start(self, still: float, distance: Interval | None = None) -> None:
        x, z = self.rig.sample_point(self.rng, self.height, distance or (2.0, 3.2))
        self.keys = [Keyframe(0.0, _round(x, 3), _round(self.height, 3), _round(z, 3))]
        self.hold(still)

    def hold(self, seconds: float, **pose: float) -> None:
        last = self.keys[-1]
        self.keys.append(dataclasses.replace(last, t=_round(last.t + seconds, 3), **pose))

    def move_to(
        self,
        x: float,
        z: float,
        speed: float,
        height: float | None = None,
        yaw: float | None = None,
        head_yaw: float = 0.0,
        head_pitch: float = 0.0,
    ) -> None:
        last = self.keys[-1]
        h = self.height if height is None else height
        dist = math.hypot(x - last.x, z - last.z) + abs(h - last.y)
        dt = max(dist / max(speed, 1e-3), 0.25)
        if yaw is None:
            # Turned partly towards the walking direction (0 faces the cameras).
            sideways = math.degrees(math.atan2(x - last.x, max(abs(z - last.z), 0.3)))
            yaw = float(np.clip(0.5 * sideways, *self.ranges.body_turn))
        self.keys.append(
            Keyframe(
                t=_round(last.t + dt, 3),
                x=_round(x, 3),
                y=_round(h, 3),
                z=_round(z, 3),
                yaw=_round(yaw, 2),
                head_yaw=_round(head_yaw, 2),
                head_pitch=_round(head_pitch, 2),
            )
        )

    def wander(self, until: float, speed: Interval, distance: Interval | None = None) -> None:
        """Walk between random visible points until time ``until``."""
        rng, ranges = self.rng, self.ranges
        while self.t < until:
            x, z = self.rig.sample_point(rng, self.height, distance or ranges.distance)
            self.move_to(
                x,
                z,
                _u(rng, speed),
                head_yaw=_u(rng, ranges.head_turn),
                head_pitch=_u(rng, ranges.head_nod),
            )
            if rng.random() < 0.3:
                self.hold(_u(rng, (0.3, 1.0)))


def _walk(ctx: _Context) -> None:
    m = ctx.motion
    m.start(ctx.still)
    m.wander(ctx.duration, ctx.ranges.walk_speed)


def _occlusion(ctx: _Context) -> None:
    """A panel (or a pillar the person passes behind) hides the head in both views."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still, (2.6, 3.6))
    m.wander(ctx.duration, (0.2, 0.6), (2.6, 3.8))
    # The panel crosses between the cameras and the person, centred on the person's path.
    t_pass = _u(rng, (0.35, 0.65)) * ctx.duration
    head = ctx.head_at(t_pass)
    z = _u(rng, (1.0, 1.8))
    x_mid = 0.5 * ctx.cfg.camera.baseline
    # Panel centre on the line of sight from the rig's middle to the head at t_pass.
    x_pass = x_mid + (head[0] - x_mid) * z / head[2]
    width = _u(rng, (0.7, 1.4))
    speed = _u(rng, (0.4, 1.2))
    direction = 1.0 if rng.random() < 0.5 else -1.0
    travel = 2.5
    t0, t1 = t_pass - travel / speed, t_pass + travel / speed
    texture = str(rng.choice(["noise", "plain", "wood", "stripes"]))
    ctx.objects.append(
        ObjectConfig(
            shape="box",
            size=[_round(width, 3), _round(max(2.2, head[1] + 0.5), 3), 0.06],
            texture=texture,
            colour=_colour(rng, (0.05, 0.6), (0.2, 0.7)),
            colour2=_colour(rng, (0.05, 0.6), (0.1, 0.5)),
            period=_round(_u(rng, (0.1, 0.3)), 3),
            keyframes=[
                Keyframe(
                    t=_round(t0, 3), x=_round(x_pass - direction * travel, 3), y=1.1, z=_round(z, 3)
                ),
                Keyframe(
                    t=_round(t1, 3), x=_round(x_pass + direction * travel, 3), y=1.1, z=_round(z, 3)
                ),
            ],
        )
    )


def _turn_away(ctx: _Context) -> None:
    """The person turns their back for 1-4 s, once or twice."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    for _ in range(_i(rng, (1, 2))):
        if m.t > ctx.duration - 1.5:
            break
        m.wander(m.t + _u(rng, (0.5, 1.5)), ctx.ranges.walk_speed)
        back = _u(rng, (150.0, 210.0)) * (1 if rng.random() < 0.5 else -1)
        m.hold(_u(rng, (0.4, 0.9)), yaw=_round(back, 2), head_yaw=0.0)
        x, z = m.rig.sample_point(rng, m.height, ctx.ranges.distance)
        m.move_to(x, z, _u(rng, (0.2, 0.6)), yaw=back)
        m.hold(max(0.0, _u(rng, (1.0, 4.0)) - 0.5), yaw=_round(back, 2))
        m.hold(_u(rng, (0.4, 0.9)), yaw=_round(_u(rng, (-20, 20)), 2))
    m.wander(ctx.duration, ctx.ranges.walk_speed)


def _lighting(ctx: _Context) -> None:
    """Strong brightness and colour changes (and flicker) while the person walks slowly."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    m.wander(ctx.duration, (0.2, 0.7))
    gain = ctx.lighting.keys[0].gain
    keys = [
        LightKey(0.0, gain, ctx.lighting.keys[0].cast),
        LightKey(ctx.still, gain, ctx.lighting.keys[0].cast),
    ]
    t = ctx.still
    while t < ctx.duration:
        t += _u(rng, (1.0, 2.5))
        keys.append(
            LightKey(_round(t, 3), _round(_u(rng, (0.3, 1.6)), 3), _cast(_u(rng, (0.0, 1.0))))
        )
    ctx.lighting.keys = keys
    ctx.lighting.flicker = _round(_u(rng, (0.02, 0.06)))


def _distractor(ctx: _Context) -> None:
    """Skin-coloured objects, face pictures and posters in view, maybe a second person."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    m.wander(ctx.duration, ctx.ranges.walk_speed)
    far = ctx.room.depth - ctx.room.back
    x_mid = 0.5 * ctx.cfg.camera.baseline
    faces = [f for f in _faces() if f != ctx.person.face_image]
    for _ in range(_i(rng, (1, 3))):  # face pictures: posters on the far wall or on a stand
        w = _u(rng, (0.25, 0.6))
        face = faces[int(rng.integers(len(faces)))]
        if rng.random() < 0.5:
            x, y, z = x_mid + _u(rng, (-1.8, 1.8)), _u(rng, (1.2, 1.9)), far - 0.02
        else:
            x, y, z = x_mid + _u(rng, (-2.0, 2.0)), _u(rng, (1.0, 1.8)), _u(rng, (4.0, far - 0.5))
            ctx.objects.append(_stand(x, z, y - w * 0.6))
        ctx.objects.append(
            ObjectConfig(
                shape="poster",
                size=[_round(w, 3), _round(w * 1.2, 3)],
                texture="face",
                face_image=face,
                keyframes=[Keyframe(x=_round(x, 3), y=_round(y, 3), z=_round(z, 3))],
            )
        )
    for _ in range(_i(rng, (1, 4))):  # skin-coloured things: balls on stands, boxes, wood
        skin = _rgb(SKIN_TONES[int(rng.integers(len(SKIN_TONES)))]) * _u(rng, (0.85, 1.15))
        x = x_mid + _u(rng, (-2.2, 2.2))
        z = _u(rng, (3.2, far - 0.4))
        if abs(x - x_mid) < 1.0 and z < 4.2:
            z += 1.0
        if rng.random() < 0.6:
            r = _u(rng, (0.07, 0.14))
            top = _u(rng, (0.9, 1.7))
            ctx.objects.append(
                ObjectConfig(
                    shape="sphere",
                    size=[_round(r, 3)],
                    texture="plain",
                    colour=_hex(skin),
                    keyframes=[Keyframe(x=_round(x, 3), y=_round(top + r, 3), z=_round(z, 3))],
                )
            )
            ctx.objects.append(_stand(x, z, top))
        else:
            w, h = _u(rng, (0.3, 0.9)), _u(rng, (0.3, 1.0))
            ctx.objects.append(
                ObjectConfig(
                    shape="box",
                    size=[_round(w, 3), _round(h, 3), 0.4],
                    texture=str(rng.choice(["plain", "wood"])),
                    colour=_hex(skin),
                    colour2=_hex(skin * 0.7),
                    keyframes=[Keyframe(x=_round(x, 3), y=_round(h / 2, 3), z=_round(z, 3))],
                )
            )
    if rng.random() < 0.5:  # a second person standing further back, facing the cameras
        x = x_mid + _u(rng, (-1.5, 1.5))
        z = _u(rng, (4.0, max(4.1, far - 0.8)))
        ctx.people.append(
            _draw_person(
                rng,
                ctx.ranges,
                [
                    Keyframe(
                        0.0,
                        _round(x, 3),
                        _round(_u(rng, ctx.ranges.standing_head_height), 3),
                        _round(z, 3),
                    )
                ],
                face=faces[int(rng.integers(len(faces)))],
            )
        )


def _fast(ctx: _Context) -> None:
    """Fast zig-zags with sudden reversals (linear interpolation), up to 2.5 m/s."""
    m = ctx.motion
    m.start(ctx.still)
    ctx.interpolation = "linear"
    while m.t < ctx.duration:
        x, z = m.rig.sample_point(ctx.rng, m.height, (1.6, 3.6))
        m.move_to(x, z, _u(ctx.rng, (1.2, 2.5)))


def _crouch(ctx: _Context) -> None:
    """Crouching (head down by 0.45-0.7 m) and sitting down (on a stool) and standing up."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    sat = False
    while m.t < ctx.duration - 1.0:
        m.wander(m.t + _u(rng, (0.5, 1.5)), (0.3, 0.8))
        last = m.keys[-1]
        low = m.height - _u(rng, (0.45, 0.7))
        if not sat and rng.random() < 0.5:  # sit on a stool
            sat = True
            ctx.objects.append(
                ObjectConfig(
                    shape="box",
                    size=[0.4, _round(low - 0.85, 3), 0.4],
                    texture="wood",
                    colour="#8a6240",
                    colour2="#5a3c26",
                    keyframes=[
                        Keyframe(
                            x=last.x, y=_round((low - 0.85) / 2, 3), z=_round(last.z + 0.25, 3)
                        )
                    ],
                )
            )
        m.move_to(
            last.x,
            last.z + 0.02,
            _u(rng, (0.5, 1.0)),
            height=low,
            yaw=0.0,
            head_pitch=_u(rng, (0, 15)),
        )
        m.hold(_u(rng, (0.5, 2.5)))
        m.move_to(last.x, last.z, _u(rng, (0.5, 1.0)), height=m.height, yaw=0.0)
    m.wander(ctx.duration, (0.3, 0.8))


def _leave_return(ctx: _Context) -> None:
    """The person walks out of both views (sideways), stays out 1-3 s, walks back in."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    m.wander(m.t + _u(rng, (0.5, 1.5)), ctx.ranges.walk_speed)
    side = 1.0 if rng.random() < 0.5 else -1.0
    z = _u(rng, (2.0, 3.2))
    x = 0.5 * ctx.cfg.camera.baseline
    while not m.rig.out_of_view(x, m.height, z) and abs(x) < 6:
        x += side * 0.2
    x += side * 0.4
    speed = _u(rng, (0.8, 1.5))
    m.move_to(x, z, speed, yaw=90.0 * side)
    m.hold(_u(rng, (1.0, 3.0)), yaw=-90.0 * side)
    bx, bz = m.rig.sample_point(rng, m.height, (1.8, 3.0))
    m.move_to(bx, bz, speed, yaw=-60.0 * side)
    m.hold(0.5, yaw=0.0)
    m.wander(ctx.duration, ctx.ranges.walk_speed)
    ctx.room.width = max(ctx.room.width, 2 * abs(x) + 2.0)


def _crossing(ctx: _Context) -> None:
    """A second person walks across behind the tracked one (both in view)."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still, (1.8, 2.8))
    m.wander(ctx.duration, (0.2, 0.6), (1.8, 2.8))
    t_pass = _u(rng, (0.3, 0.7)) * ctx.duration
    head = ctx.head_at(t_pass)
    z = head[2] + _u(rng, (0.6, 1.8))
    speed = _u(rng, (0.8, 1.6))
    direction = 1.0 if rng.random() < 0.5 else -1.0
    travel = 3.0
    x_pass = 0.5 * ctx.cfg.camera.baseline + (head[0] - 0.5 * ctx.cfg.camera.baseline) * z / head[2]
    faces = [f for f in _faces() if f != ctx.person.face_image]
    ctx.people.append(
        _draw_person(
            rng,
            ctx.ranges,
            [
                Keyframe(
                    t=_round(t_pass - travel / speed, 3),
                    x=_round(x_pass - direction * travel, 3),
                    y=_round(_u(rng, ctx.ranges.standing_head_height), 3),
                    z=_round(z, 3),
                    yaw=90.0 * direction,
                    head_yaw=-30.0 * direction,
                ),
                Keyframe(
                    t=_round(t_pass + travel / speed, 3),
                    x=_round(x_pass + direction * travel, 3),
                    y=_round(_u(rng, ctx.ranges.standing_head_height), 3),
                    z=_round(z, 3),
                    yaw=90.0 * direction,
                    head_yaw=-30.0 * direction,
                ),
            ],
            face=faces[int(rng.integers(len(faces)))],
        )
    )
    ctx.room.width = max(ctx.room.width, 2 * travel + 2.0)


@dataclass
class _Context:
    """Everything a family function may read and change while a scene is drawn."""

    rng: np.random.Generator
    ranges: Ranges
    cfg: SimulateConfig
    motion: _Motion
    duration: float
    still: float
    room: RoomConfig
    lighting: LightingConfig
    person: PersonConfig
    objects: list[ObjectConfig] = dataclasses.field(default_factory=list)
    people: list[PersonConfig] = dataclasses.field(default_factory=list)
    interpolation: str = "pchip"

    def head_at(self, t: float) -> tuple[float, float, float]:
        """Room ``(x, height, z)`` of the tracked head at ``t`` (from the keyframes so far)."""
        from cuetrack.sim.trajectory import Trajectory

        pose = Trajectory(self.motion.keys, self.interpolation).at(t)
        return float(pose[0]), float(pose[1]), float(pose[2])


@dataclass(frozen=True)
class Family:
    """A scene family: its motion (and special objects), ranges and a one-line description."""

    name: str
    description: str
    build: Callable[[_Context], None]
    ranges: Ranges = DEFAULT_RANGES


FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family("walk", "walking about the room, face mostly towards the cameras", _walk),
        Family("occlusion", "a panel passes between the cameras and the person", _occlusion),
        Family("turn_away", "the person turns their back for 1-4 s, once or twice", _turn_away),
        Family(
            "lighting",
            "strong brightness and colour-temperature changes with flicker",
            _lighting,
        ),
        Family(
            "distractor",
            "skin-coloured objects, face pictures and posters, maybe a second person",
            _distractor,
        ),
        Family(
            "fast",
            "zig-zags at 1.2-2.5 m/s with sudden reversals",
            _fast,
            dataclasses.replace(DEFAULT_RANGES, duration=(4.0, 7.0)),
        ),
        Family("crouch", "crouching and sitting down, standing up again", _crouch),
        Family(
            "leave_return",
            "the person leaves both views for 1-3 s and comes back",
            _leave_return,
            dataclasses.replace(DEFAULT_RANGES, duration=(7.0, 10.0)),
        ),
        Family(
            "lens",
            "strong lens distortion (barrel or pincushion) and wide fields of view",
            _walk,
            dataclasses.replace(DEFAULT_RANGES, k1=(-0.3, -0.15), hfov=(70.0, 95.0)),
        ),
        Family("crossing", "a second person walks across behind the tracked one", _crossing),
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
    _draw_timing(cfg, rng, ranges)
    rig = _draw_rig(cfg, rng, ranges)
    _draw_camera_response(cfg, rng, ranges)
    duration = _fit_budget(cfg, _u(rng, ranges.duration), ranges)
    room = _draw_room(rng, ranges)
    lighting = _draw_lighting(rng, ranges, duration)
    height = _u(rng, ranges.standing_head_height)
    motion = _Motion(rng, ranges, rig, height)
    person = _draw_person(rng, ranges, [])
    ctx = _Context(
        rng=rng,
        ranges=ranges,
        cfg=cfg,
        motion=motion,
        duration=duration,
        still=_u(rng, ranges.still),
        room=room,
        lighting=lighting,
        person=person,
    )
    ctx.objects.extend(_draw_clutter(rng, ranges, room, rig))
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
