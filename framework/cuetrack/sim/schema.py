"""Structured config of the simulator: ``cuetrack-simulate`` and ``conf/scenario/*.yaml``.

The dataclasses are stored in Hydra's ConfigStore (``schema/simulate``), so a misspelt key or a
wrong type in a scenario file or on the command line fails at compose time. Values Hydra cannot
check (ranges, names of textures, colours) are checked by :func:`cuetrack.sim.config.validate`.

Scenario coordinates are *room* coordinates, chosen for writing scenarios by hand: ``x`` metres to
the right of the left camera, ``y`` metres above the floor, ``z`` metres forward (horizontal
distance from the cameras). Ground truth is written in left-camera coordinates (formats.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from hydra.core.config_store import ConfigStore

# Optional[...] rather than "X | None": OmegaConf's structured configs read the annotations.


@dataclass
class Keyframe:
    """A pose of a person or an object at time ``t``.

    Attributes
    ----------
    t : float
        Seconds from the start of the scene.
    x, y, z : float
        Room coordinates, metres: right, height above the floor, forward. For a person this is
        the head centre; for an object its centre.
    yaw : float
        Degrees about the vertical. 0: facing the cameras; 90: facing the image's right;
        180: back to the cameras.
    head_yaw, head_pitch : float
        Degrees the head turns (left/right) and nods (positive: looks down) relative to the body.
    """

    t: float = 0.0
    x: float = 0.0
    y: float = 1.65
    z: float = 2.5
    yaw: float = 0.0
    head_yaw: float = 0.0
    head_pitch: float = 0.0


@dataclass
class ShirtConfig:
    """Torso and sleeve surface.

    Attributes
    ----------
    pattern : str
        `plain`, `stripes`, `checks` or `noise`.
    colour : str
        `#rrggbb` colour of the pattern.
    colour2 : str
        `#rrggbb` second colour of the pattern.
    period : float
        Metres per stripe / check pair.
    """

    pattern: str = "stripes"
    colour: str = "#2a5cb0"
    colour2: str = "#e8e8e0"
    period: float = 0.08  # metres per stripe / check pair


@dataclass
class PersonConfig:
    """A person: a head whose front is a face photograph, neck, arms, shirt, legs.

    Attributes
    ----------
    keyframes : list of Keyframe
        Head-centre trajectory (interpolated with ``interpolation`` of the scenario).
    head_radius : float
        Ground-truth head radius (metres); the head is an ellipsoid of about this size.
    skin, hair, trousers : str
        ``#rrggbb`` colours.
    shirt : ShirtConfig
    face : bool
        False: the head shows hair all round (a person never seen from the front).
    arm_swing : float
        Degrees the arms and legs swing while walking.
    head_shape : list of float or None
        Head ellipsoid semi-axes (width, height, depth) as multiples of ``head_radius``; None:
        the default shape (0.95, 1.15, 1.0). Scene families vary it so that no cue can rely on
        one head shape.
    face_image : str or None
        Face photograph on the front of the head, one of ``cuetrack.sim.textures.list_faces()``
        (``face``, ``hopper``, ...), shown inside this person's hair; None: ``face`` (the
        astronaut portrait) as it is, with its own hair.
    """

    keyframes: list[Keyframe] = field(default_factory=lambda: [Keyframe()])
    head_radius: float = 0.1
    skin: str = "#d2a68e"  # close to the face photograph's skin
    hair: str = "#7a6444"  # and its hair
    trousers: str = "#2b2b33"
    shirt: ShirtConfig = field(default_factory=ShirtConfig)
    face: bool = True
    arm_swing: float = 18.0
    head_shape: Optional[list[float]] = None
    face_image: Optional[str] = None


@dataclass
class ObjectConfig:
    """A rigid object: an occluder, a skin-coloured distractor, a face poster.

    Attributes
    ----------
    shape : str
        ``box`` (``size`` = full width, height, depth), ``sphere`` (``size[0]`` = radius),
        ``poster`` (a flat rectangle facing the cameras, ``size`` = width, height).
    size : list of float
        Metres.
    texture : str
        plain | stripes | checks | noise | wood | face (``face``: the face photograph).
    colour, colour2 : str
        ``#rrggbb``.
    period : float
        Metres per stripe / check pair of the texture.
    keyframes : list of Keyframe
        Centre and yaw over time; one keyframe is a static object.
    face_image : str or None
        The photograph of a ``face`` texture (as :attr:`PersonConfig.face_image`).
    """

    shape: str = "box"
    size: list[float] = field(default_factory=lambda: [0.6, 1.8, 0.4])
    texture: str = "plain"
    colour: str = "#7a6a5a"
    colour2: str = "#3a3a3a"
    period: float = 0.1
    keyframes: list[Keyframe] = field(default_factory=lambda: [Keyframe(y=0.9)])
    face_image: Optional[str] = None


@dataclass
class LightKey:
    """Scene illumination at time ``t``: overall ``gain`` and an RGB colour ``cast``.

    Attributes
    ----------
    t : float
        Seconds from the start of the scene.
    gain : float
        Overall illumination gain.
    cast : list of float
        RGB colour-cast multipliers.
    """

    t: float = 0.0
    gain: float = 1.0
    cast: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])


@dataclass
class LightingConfig:
    """Illumination.

    Attributes
    ----------
    keys : list of LightKey
        Gain and colour-cast keyframes (linear in between); empty: constant.
    flicker : float
        Standard deviation of a random per-frame gain factor (mains flicker, auto exposure).
    ambient, diffuse : float
        Lambert shading ``albedo * (ambient + diffuse * max(0, n . l))``.
    direction : list of float
        Direction the light travels, room coordinates (x right, y up, z forward).
    """

    keys: list[LightKey] = field(default_factory=list)
    flicker: float = 0.01
    ambient: float = 0.5
    diffuse: float = 0.6
    direction: list[float] = field(default_factory=lambda: [0.35, -1.0, 0.6])


@dataclass
class FaultConfig:
    """A camera fault from ``t0`` to ``t1`` seconds.

    ``kind``: ``black`` (all-zero image), ``frozen`` (repeats the last image before ``t0``),
    ``missing`` (no image: ``None`` in the Python source; an unreadable zero-byte file in a folder).

    Attributes
    ----------
    camera : int
        Index of the faulty camera.
    kind : str
        `black`, `frozen` or `missing`.
    t0 : float
        Start of the fault, seconds.
    t1 : float
        End of the fault, seconds.
    """

    camera: int = 0
    kind: str = "black"
    t0: float = 0.0
    t1: float = 0.0


@dataclass
class RoomConfig:
    """An axis-aligned room (metres); the cameras stand ``back`` metres in front of its back wall.

    Attributes
    ----------
    width : float
        Room width, metres.
    depth : float
        Room depth, metres.
    height : float
        Room height, metres.
    back : float
        The cameras stand this many metres in front of the back wall.
    floor : str
        Floor texture.
    walls : str
        Wall texture.
    wall_colour : str or None
        ``#rrggbb`` colour of the walls (each wall a slightly different shade of it); None keeps
        the default shades.
    floor_colour : str or None
        ``#rrggbb`` colour of the floor; None keeps the default.
    """

    width: float = 7.0
    depth: float = 7.5
    height: float = 2.8
    back: float = 0.6
    floor: str = "tiles"
    walls: str = "wallpaper"
    wall_colour: Optional[str] = None
    floor_colour: Optional[str] = None


@dataclass
class ScenarioConfig:
    """One scene: the target person, other people, objects, lighting, faults.

    Attributes
    ----------
    name : str
        Name of the scene (shown in reports).
    description : str
        One line describing the scene.
    duration : float
        Seconds; the default number of frames is ``round(duration * fps)``.
    interpolation : str
        ``pchip`` (smooth, no overshoot: stops only where the motion reverses) or ``linear``
        (sudden direction changes).
    jitter : float
        Standard deviation (metres) of a seed-dependent offset of every keyframe's x and z, so
        each seed is a different instance of the scenario.
    person : PersonConfig
        The tracked person (ground truth is its head).
    people : list of PersonConfig
        Other people (distractors, occluders).
    objects : list of ObjectConfig
        Rigid objects in the room: occluders, skin-coloured distractors, face posters.
    lighting : LightingConfig
    faults : list of FaultConfig
        Camera faults over time (black, frozen or missing images).
    room : RoomConfig
    """

    name: str = "custom"
    description: str = ""
    duration: float = 6.0
    interpolation: str = "pchip"
    jitter: float = 0.0
    person: PersonConfig = field(default_factory=PersonConfig)
    people: list[PersonConfig] = field(default_factory=list)
    objects: list[ObjectConfig] = field(default_factory=list)
    lighting: LightingConfig = field(default_factory=LightingConfig)
    faults: list[FaultConfig] = field(default_factory=list)
    room: RoomConfig = field(default_factory=RoomConfig)


#: Focal length per pixel of image width when ``camera.focal`` is None (525 / 640).
DEFAULT_FOCAL_RATIO = 525.0 / 640.0


@dataclass
class CameraConfig:
    """The stereo rig.

    Attributes
    ----------
    focal : float or None
        fx = fy, pixels. None: ``DEFAULT_FOCAL_RATIO * width`` (525 at 640 pixels, a 62 degree
        horizontal field of view, as a typical webcam), so a smaller image sees the same scene.
    principal_point : list of float or None
        (cx, cy); None: the image centre.
    baseline : float
        Metres from the left to the right camera centre, along the left camera's x axis.
    distortion : list of float
        OpenCV coefficients (k1, k2, p1, p2, k3), both cameras.
    height : float
        Height of the cameras above the floor, metres.
    pitch : float
        Degrees the cameras look down.
    right_rotation : list of float
        Small rotation (degrees, about x, y, z of the left camera) of the right camera relative
        to the left: real rigs are never exactly parallel.
    right_focal : float or None
        The right camera's focal length (None: ``focal``).
    yaw : float
        Degrees the left camera is turned to the right (a toed-in rig: the right camera's
        ``right_rotation`` turns it back to the left).
    roll : float
        Degrees the left camera is rolled about its optical axis (clockwise in the image).
    right_distortion : list of float or None
        The right camera's distortion (None: ``distortion``).
    """

    focal: Optional[float] = None
    principal_point: Optional[list[float]] = None
    baseline: float = 0.2
    distortion: list[float] = field(default_factory=lambda: [-0.05, 0.0, 0.0, 0.0, 0.0])
    height: float = 1.6
    pitch: float = 5.0
    right_rotation: list[float] = field(default_factory=lambda: [0.2, -0.5, 0.1])
    right_focal: Optional[float] = None
    yaw: float = 0.0
    roll: float = 0.0
    right_distortion: Optional[list[float]] = None


@dataclass
class NoiseConfig:
    """Sensor model.

    Attributes
    ----------
    std : float
        Sensor noise, grey levels (Gaussian standard deviation).
    blur : float
        Optical blur, Gaussian sigma in pixels.
    right_gain : list of float
        The right camera's colour response (RGB multipliers).
    """

    std: float = 2.0
    blur: float = 0.6
    right_gain: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])


@dataclass
class CameraResponse:
    """One camera's colour response, applied to the rendered radiance.

    Attributes
    ----------
    gain : list of float
        RGB multipliers: exposure gain times white balance (real webcams never agree).
    gamma : float
        Output ``255 * (v / 255) ** (1 / gamma)``; 1: linear.
    vignetting : float
        Fraction of brightness lost in the image corners (``cos^4``-like radial falloff).
    noise : float or None
        Sensor noise, grey levels (None: ``noise.std``).
    """

    gain: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])
    gamma: float = 1.0
    vignetting: float = 0.0
    noise: Optional[float] = None


@dataclass
class EffectsConfig:
    """Camera effects beyond :class:`NoiseConfig` (identity by default).

    Attributes
    ----------
    left, right : CameraResponse
        Each camera's response (the right camera's ``noise.right_gain`` still applies).
    motion_blur : float
        Exposure time, seconds: moving people and objects are smeared along their image motion
        over it (0: sharp).
    jpeg_quality : int
        Each image goes through JPEG compression at this quality (1-100); 0: none.
    """

    left: CameraResponse = field(default_factory=CameraResponse)
    right: CameraResponse = field(default_factory=CameraResponse)
    motion_blur: float = 0.0
    jpeg_quality: int = 0


@dataclass
class TimingConfig:
    """Frame timing of a real camera: jitter and dropped frames (timestamps.csv shows them).

    Attributes
    ----------
    jitter : float
        Standard deviation of each frame's time offset, in frame periods (clipped to +-0.4).
    drop : float
        Probability that the camera drops a frame: the next frame comes one period later.
    """

    jitter: float = 0.0
    drop: float = 0.0


@dataclass
class SimulateConfig:
    """``cuetrack-simulate``: render a scenario into a sequence folder.

    Attributes
    ----------
    seed : int
        Every random stream (textures, jitter, noise, flicker) derives from it.
    n_frames : int or None
        None: ``round(scenario.duration * fps)``.
    fps : float
        Frame rate of the rendered scene (the paper's cameras ran at 15 fps).
    width, height : int
        Image size, pixels.
    camera : CameraConfig
    noise : NoiseConfig
    scenario : ScenarioConfig
    effects : EffectsConfig
        Per-camera colour response, motion blur, JPEG compression.
    timing : TimingConfig
        Timestamp jitter and dropped frames.
    family : str or None
        A scene family (:func:`cuetrack.sim.families.list_families`): the scene is drawn from
        ``seed`` by :func:`cuetrack.sim.families.draw_scene` instead of ``scenario``.
    out : str or None
        Sequence folder to write; None: ``sequence/`` in the run folder.
    overwrite : bool
        Replace an existing sequence in ``out``.
    progress : bool
        Show a progress bar (only on a terminal).
    """

    seed: int = 0
    n_frames: Optional[int] = None
    fps: float = 15.0
    width: int = 640
    height: int = 480
    camera: CameraConfig = field(default_factory=CameraConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    effects: EffectsConfig = field(default_factory=EffectsConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)
    family: Optional[str] = None
    out: Optional[str] = None
    overwrite: bool = False
    progress: bool = True


@dataclass
class SimulateCommandConfig(SimulateConfig):
    """``cuetrack-simulate``'s command line: :class:`SimulateConfig` and the scene seed's name.

    Attributes
    ----------
    seed : int
        The scene seed's older name in this command (deprecated: give ``scene_seed``).
    scene_seed : int or None
        The scene's seed, by the name every command gives it (``cuetrack-track``,
        ``cuetrack-eval``); None: ``seed``. ``seed`` is its older name here, still accepted with
        a deprecation warning.
    """

    scene_seed: Optional[int] = None


def store_schemas() -> None:
    """Store ``schema/simulate`` and ``schema/scenario`` in Hydra's ConfigStore. Idempotent."""
    cs = ConfigStore.instance()
    cs.store(group="schema", name="simulate", node=SimulateCommandConfig)
    cs.store(group="schema", name="scenario", node=ScenarioConfig)
