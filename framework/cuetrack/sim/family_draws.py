"""The nuisances a family seed draws: camera rig, camera response, timing, lighting, room,
the person's look and the clutter (everything but the motion, :mod:`cuetrack.sim.family_motions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cuetrack.sim.family_ranges import (
    COOL_CAST,
    FLOORS,
    HAIR_COLOURS,
    PATTERNS,
    SKIN_TONES,
    WALLS,
    WARM_CAST,
    Interval,
    Ranges,
    face_names,
    hex_colour,
    integer,
    random_colour,
    rgb,
    rounded,
    uniform,
)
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
    ShirtConfig,
    SimulateConfig,
    TimingConfig,
)


def monotone_k2(k1: float, k2: float, rd_max: float) -> float:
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
class Rig:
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
            z = uniform(rng, distance)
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


def draw_rig(cfg: SimulateConfig, rng: np.random.Generator, ranges: Ranges) -> Rig:
    from cuetrack.sim.scene import Scene

    width, height = ranges.sizes[int(rng.integers(len(ranges.sizes)))]
    cfg.width, cfg.height = int(width), int(height)
    hfov = math.radians(uniform(rng, ranges.hfov))
    focal = (width / 2.0) / math.tan(hfov / 2.0)
    cam = CameraConfig()
    cam.focal = rounded(focal, 2)
    cam.right_focal = rounded(focal * uniform(rng, ranges.right_focal_ratio), 2)
    # Largest distorted normalised radius in the image (a corner), for the lens check.
    rd_max = math.hypot(width / 2.0, height / 2.0) / focal
    k1 = uniform(rng, ranges.k1)
    k2 = monotone_k2(k1, uniform(rng, ranges.k2), rd_max)
    rk1 = k1 + uniform(rng, ranges.right_k1_offset)
    cam.distortion = [rounded(k1), rounded(k2), 0.0, 0.0, 0.0]
    cam.right_distortion = [rounded(rk1), rounded(monotone_k2(rk1, k2, rd_max)), 0.0, 0.0, 0.0]
    cam.baseline = rounded(uniform(rng, ranges.baseline), 3)
    # Toe-in: both axes turned towards each other, meeting no nearer than min_fixation.
    cap = math.degrees(2.0 * math.atan(cam.baseline / 2.0 / ranges.min_fixation))
    vergence = min(uniform(rng, ranges.vergence), cap)
    cam.height = rounded(uniform(rng, ranges.camera_height), 3)
    # Look at a standing head 2.8 m away, give or take a few degrees.
    look = math.degrees(math.atan2(cam.height - 1.65, 2.8))
    cam.pitch = rounded(look + uniform(rng, ranges.pitch_error), 2)
    cam.yaw = rounded(vergence / 2.0, 3)
    cam.roll = rounded(uniform(rng, ranges.roll), 2)
    mis = [uniform(rng, ranges.right_misalignment) for _ in range(3)]
    cam.right_rotation = [rounded(mis[0], 3), rounded(vergence + mis[1], 3), rounded(mis[2], 3)]
    cfg.camera = cam
    _, poses = Scene._make_rig(cfg)
    return Rig(cfg, poses)


def draw_camera_response(cfg: SimulateConfig, rng: np.random.Generator, ranges: Ranges) -> None:
    def response() -> CameraResponse:
        exposure = uniform(rng, ranges.exposure_gain)
        red, blue = uniform(rng, ranges.white_balance), uniform(rng, ranges.white_balance)
        return CameraResponse(
            gain=[rounded(exposure * red), rounded(exposure), rounded(exposure * blue)],
            gamma=rounded(uniform(rng, ranges.gamma), 3),
            vignetting=rounded(uniform(rng, ranges.vignetting), 3),
            noise=rounded(uniform(rng, ranges.noise_std), 2),
        )

    left, right = response(), response()
    exposure = min(uniform(rng, ranges.exposure_time), 1.0 / cfg.fps)
    jpeg = 0
    if rng.random() < ranges.jpeg_probability:
        jpeg = int(round(uniform(rng, ranges.jpeg_quality)))
    cfg.effects = EffectsConfig(left, right, rounded(exposure, 4), jpeg)
    cfg.noise = NoiseConfig(
        std=left.noise or 0.0, blur=rounded(uniform(rng, ranges.optical_blur), 3)
    )


def draw_timing(cfg: SimulateConfig, rng: np.random.Generator, ranges: Ranges) -> None:
    cfg.fps = float(ranges.fps_choices[int(rng.integers(len(ranges.fps_choices)))])
    cfg.timing = TimingConfig(
        jitter=rounded(uniform(rng, ranges.timing_jitter)),
        drop=rounded(uniform(rng, ranges.frame_drop)),
    )


def fit_budget(cfg: SimulateConfig, duration: float, ranges: Ranges) -> float:
    """Lower ``cfg.fps`` (to another of the offered rates), then the duration, until the scene
    fits :attr:`Ranges.frame_budget`; returns the duration (seconds)."""
    megapixels = cfg.width * cfg.height / 1e6
    rates = sorted(set(ranges.fps_choices))
    while megapixels * cfg.fps * duration > ranges.frame_budget and cfg.fps > rates[0]:
        cfg.fps = max(r for r in rates if r < cfg.fps)
    longest = ranges.frame_budget / (megapixels * cfg.fps)
    return rounded(max(ranges.min_duration, min(duration, longest)), 2)


def colour_cast(temperature: float) -> list[float]:
    cast = WARM_CAST * (1.0 - temperature) + COOL_CAST * temperature
    return [rounded(c, 3) for c in cast]


def draw_lighting(rng: np.random.Generator, ranges: Ranges, duration: float) -> LightingConfig:
    gain = uniform(rng, ranges.light_gain)
    temperature = uniform(rng, ranges.colour_temperature)
    keys = [LightKey(0.0, rounded(gain, 3), colour_cast(temperature))]
    n_changes = integer(rng, ranges.light_changes)
    times = np.sort(rng.uniform(0.3 * duration, duration, n_changes))
    for t in times:
        gain = float(np.clip(gain * uniform(rng, ranges.light_change_gain), 0.2, 2.0))
        temperature = float(np.clip(temperature + rng.normal(0.0, 0.3), 0.0, 1.0))
        keys.append(LightKey(rounded(float(t), 3), rounded(gain, 3), colour_cast(temperature)))
    # Keyframe times must increase strictly.
    keys = [k for i, k in enumerate(keys) if i == 0 or k.t > keys[i - 1].t + 1e-3]
    elevation = math.radians(uniform(rng, ranges.light_elevation))
    azimuth = rng.uniform(0.0, 2.0 * math.pi)
    horizontal = math.cos(elevation)
    direction = [
        rounded(horizontal * math.sin(azimuth), 3),
        rounded(-math.sin(elevation), 3),
        rounded(horizontal * math.cos(azimuth), 3),
    ]
    return LightingConfig(
        keys=keys,
        flicker=rounded(uniform(rng, ranges.flicker)),
        ambient=rounded(uniform(rng, ranges.ambient), 3),
        diffuse=rounded(uniform(rng, ranges.diffuse), 3),
        direction=direction,
    )


def draw_room(rng: np.random.Generator, ranges: Ranges) -> RoomConfig:
    return RoomConfig(
        width=rounded(uniform(rng, ranges.room_width), 2),
        depth=rounded(uniform(rng, ranges.room_depth), 2),
        height=rounded(uniform(rng, ranges.room_height), 2),
        back=rounded(uniform(rng, ranges.room_back), 2),
        floor=FLOORS[int(rng.integers(len(FLOORS)))],
        walls=WALLS[int(rng.integers(len(WALLS)))],
        wall_colour=random_colour(rng, (0.05, 0.35), (0.55, 0.9)),
        floor_colour=random_colour(rng, (0.05, 0.3), (0.25, 0.7)),
    )


def draw_person(
    rng: np.random.Generator, ranges: Ranges, keyframes: list[Keyframe], face: str | None = None
) -> PersonConfig:
    skin = rgb(SKIN_TONES[int(rng.integers(len(SKIN_TONES)))])
    skin = skin * (1.0 + rng.uniform(-ranges.skin_jitter, ranges.skin_jitter))
    faces = face_names()
    return PersonConfig(
        keyframes=keyframes,
        head_radius=rounded(uniform(rng, ranges.head_radius)),
        skin=hex_colour(skin),
        hair=HAIR_COLOURS[int(rng.integers(len(HAIR_COLOURS)))],
        trousers=random_colour(rng, (0.0, 0.6), (0.1, 0.55)),
        shirt=ShirtConfig(
            pattern=PATTERNS[int(rng.integers(len(PATTERNS)))],
            colour=random_colour(rng, (0.0, 0.9), (0.15, 0.95)),
            colour2=random_colour(rng, (0.0, 0.9), (0.15, 0.95)),
            period=rounded(uniform(rng, ranges.shirt_period), 3),
        ),
        arm_swing=rounded(float(rng.uniform(8.0, 25.0)), 2),
        head_shape=[
            rounded(uniform(rng, ranges.head_width), 3),
            rounded(uniform(rng, ranges.head_height), 3),
            rounded(uniform(rng, ranges.head_depth), 3),
        ],
        face_image=face if face is not None else faces[int(rng.integers(len(faces)))],
    )


def draw_clutter(
    rng: np.random.Generator, ranges: Ranges, room: RoomConfig, rig: Rig
) -> list[ObjectConfig]:
    """Furniture, balls on stands and pictures away from the person's working area."""
    objects: list[ObjectConfig] = []
    far = room.depth - room.back
    x_mid = 0.5 * rig.cfg.camera.baseline
    for _ in range(integer(rng, ranges.clutter)):
        kind = rng.choice(["box", "box", "picture", "sphere"])
        colour = random_colour(rng, (0.05, 0.8), (0.2, 0.9))
        colour2 = random_colour(rng, (0.05, 0.8), (0.1, 0.7))
        texture = str(rng.choice(["plain", "stripes", "checks", "noise", "wood"]))
        if kind == "picture":  # on the far wall
            w, h = uniform(rng, (0.4, 1.4)), uniform(rng, (0.3, 1.0))
            x = x_mid + uniform(rng, (-room.width / 2 + w, room.width / 2 - w))
            objects.append(
                ObjectConfig(
                    shape="poster",
                    size=[rounded(w, 3), rounded(h, 3)],
                    texture=texture,
                    colour=colour,
                    colour2=colour2,
                    period=rounded(uniform(rng, (0.05, 0.3)), 3),
                    keyframes=[
                        Keyframe(
                            x=rounded(x, 3), y=rounded(uniform(rng, (1.0, 2.0)), 3), z=far - 0.02
                        )
                    ],
                )
            )
            continue
        # Beside the working area (|x| > 1.4 m) or behind it (z > 4.6 m).
        if rng.random() < 0.5 and far > 5.2:
            z = uniform(rng, (4.6, far - 0.5))
            x = x_mid + uniform(rng, (-room.width / 2 + 0.6, room.width / 2 - 0.6))
        else:
            z = uniform(rng, (1.5, far - 0.5))
            side = 1.0 if rng.random() < 0.5 else -1.0
            x = x_mid + side * uniform(rng, (1.5, room.width / 2 - 0.5))
        if kind == "sphere":
            r = uniform(rng, (0.08, 0.2))
            top = uniform(rng, (0.6, 1.6))
            objects.append(
                ObjectConfig(
                    shape="sphere",
                    size=[rounded(r, 3)],
                    texture=texture,
                    colour=colour,
                    colour2=colour2,
                    keyframes=[Keyframe(x=rounded(x, 3), y=rounded(top + r, 3), z=rounded(z, 3))],
                )
            )
            objects.append(stand(x, z, top))
        else:
            w, h, d = uniform(rng, (0.3, 1.4)), uniform(rng, (0.3, 1.9)), uniform(rng, (0.3, 0.8))
            objects.append(
                ObjectConfig(
                    shape="box",
                    size=[rounded(w, 3), rounded(h, 3), rounded(d, 3)],
                    texture=texture,
                    colour=colour,
                    colour2=colour2,
                    period=rounded(uniform(rng, (0.05, 0.3)), 3),
                    keyframes=[
                        Keyframe(
                            x=rounded(x, 3),
                            y=rounded(h / 2, 3),
                            z=rounded(z, 3),
                            yaw=rounded(uniform(rng, (-40, 40)), 2),
                        )
                    ],
                )
            )
    return objects


def stand(x: float, z: float, top: float) -> ObjectConfig:
    return ObjectConfig(
        shape="box",
        size=[0.05, rounded(top, 3), 0.05],
        texture="plain",
        colour="#3c3c3c",
        keyframes=[Keyframe(x=rounded(x, 3), y=rounded(top / 2, 3), z=rounded(z, 3))],
    )
