"""The ranges of a scene family's nuisance factors, and small helpers that draw from them.

Every range is a field of :class:`Ranges` (one place for each); :mod:`cuetrack.sim.families`
describes the families, :mod:`cuetrack.sim.family_draws` draws the nuisances and
:mod:`cuetrack.sim.family_motions` the families' motions with these helpers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Interval = tuple[float, float]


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


def uniform(rng: np.random.Generator, interval: Interval) -> float:
    return float(rng.uniform(interval[0], interval[1]))


def integer(rng: np.random.Generator, bounds: tuple[int, int]) -> int:
    return int(rng.integers(bounds[0], bounds[1] + 1))


def hex_colour(rgb: np.ndarray) -> str:
    r, g, b = (int(round(float(np.clip(c, 0.0, 1.0)) * 255)) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


def rgb(text: str) -> np.ndarray:
    return np.array([int(text[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])


def random_colour(rng: np.random.Generator, saturation: Interval, value: Interval) -> str:
    """A random colour of hue anywhere, saturation and value in the intervals (HSV)."""
    h, s, v = rng.uniform(0, 1), uniform(rng, saturation), uniform(rng, value)
    k = (np.array([5.0, 3.0, 1.0]) + h * 6.0) % 6.0
    rgb = v - v * s * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)
    return hex_colour(rgb)


def rounded(value: float, digits: int = 4) -> float:
    return float(round(value, digits))


def face_names() -> list[str]:
    from cuetrack.sim.textures import list_faces

    return list_faces()
