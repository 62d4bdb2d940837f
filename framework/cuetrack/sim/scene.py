"""A scenario as geometry: the camera rig, the room, people and objects at any time.

Frames: the *scene frame* the renderer works in has OpenCV axes (x right, y down, z forward) with
its origin on the floor below the left camera; a scenario's room coordinates ``(x, height, z)``
are ``(x, -height, z)`` there. The cameras look along +z, pitched down by ``camera.pitch``.
Ground truth is in left-camera coordinates: ``p_left = R_left (p_scene - C_left)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.randomness import rng_for
from cuetrack.sim import materials as mat
from cuetrack.sim.config import focal_of, n_frames_of, parse_colour
from cuetrack.sim.labels import Label
from cuetrack.sim.person import (
    HEAD_SHAPE,
    PersonLook,
    body_axes,
    build_person,
    head_centre_scene,
    make_look,
)
from cuetrack.sim.primitives import Primitive, frame_axes
from cuetrack.sim.schema import ObjectConfig, SimulateConfig
from cuetrack.sim.textures import ValueNoise
from cuetrack.sim.trajectory import Trajectory

UP = np.array([0.0, -1.0, 0.0])


def _rotation_xyz(degrees: list[float]) -> np.ndarray:
    """Rotation ``Rz @ Ry @ Rx`` from angles (degrees) about x, y, z."""
    ax, ay, az = np.deg2rad(np.asarray(degrees, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def pitch_rotation(pitch_deg: float) -> np.ndarray:
    """Scene-to-left-camera rotation of a camera looking down by ``pitch_deg``."""
    p = np.deg2rad(pitch_deg)
    c, s = np.cos(p), np.sin(p)
    # Rows are the camera axes in the scene frame: x = (1,0,0), y = (0,c,-s), z = (0,s,c).
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def camera_rotation(pitch_deg: float, yaw_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """Scene-to-camera rotation: turned right by ``yaw``, then looking down by ``pitch``, then
    rolled by ``roll`` about the optical axis (degrees). Yaw and roll 0: :func:`pitch_rotation`."""
    R = pitch_rotation(pitch_deg)
    if yaw_deg:
        y = np.deg2rad(yaw_deg)
        cy, sy = np.cos(y), np.sin(y)
        # Rows: the yawed camera's x = (cos, 0, -sin) and z = (sin, 0, cos) in the scene frame.
        R = R @ np.array([[cy, 0.0, -sy], [0.0, 1.0, 0.0], [sy, 0.0, cy]])
    if roll_deg:
        r = np.deg2rad(roll_deg)
        cr, sr = np.cos(r), np.sin(r)
        R = np.array([[cr, sr, 0.0], [-sr, cr, 0.0], [0.0, 0.0, 1.0]]) @ R
    return R


def frame_times(cfg: SimulateConfig, n_frames: int) -> np.ndarray | None:
    """``(F,)`` frame times (seconds) with the config's timing jitter and dropped frames, or None
    for exact ``frame / fps`` timing (no jitter, no drops)."""
    timing = cfg.timing
    if timing.jitter <= 0 and timing.drop <= 0:
        return None
    rng = rng_for(cfg.seed, "sim.timing")
    period = 1.0 / float(cfg.fps)
    # A dropped frame: the camera skips one period before the next delivered frame.
    slots = np.arange(n_frames) + np.cumsum(rng.random(n_frames) < timing.drop)
    slots[0] = 0
    offsets = np.clip(rng.normal(0.0, timing.jitter, n_frames), -0.4, 0.4)
    offsets[0] = 0.0
    return (slots + offsets) * period


@dataclass
class CameraPose:
    """Where camera ``index`` is: ``p_cam = R (p_scene - centre)``."""

    camera: Camera
    R: np.ndarray  # (3, 3) scene -> camera
    centre: np.ndarray  # (3,) scene frame


@dataclass
class Lighting:
    """Illumination of one frame."""

    gain_bgr: np.ndarray  # (3,) multipliers (gain * cast), BGR
    direction: np.ndarray  # (3,) unit, scene frame, direction the light travels
    ambient: float
    diffuse: float


class Scene:
    """Everything about a scenario except pixels.

    Parameters
    ----------
    cfg : SimulateConfig
        A validated config (:func:`cuetrack.sim.config.compose_config`).

    Attributes
    ----------
    rig : Rig
        The stereo rig as written to calibration.yml.
    poses : list of CameraPose
        Left, right.
    n_frames : int
    fps : float
    """

    def __init__(self, cfg: SimulateConfig) -> None:
        self.cfg = cfg
        self.fps = float(cfg.fps)
        self.n_frames = n_frames_of(cfg)
        self.times = frame_times(cfg, self.n_frames)
        self.rig, self.poses = self._make_rig(cfg)
        sc = cfg.scenario
        jitter_rng = rng_for(cfg.seed, "sim.jitter")
        self.noise = ValueNoise(rng_for(cfg.seed, "sim.textures"))
        self.people = [sc.person, *sc.people]
        self.trajectories = []
        for person in self.people:
            offset = jitter_rng.normal(0.0, sc.jitter, size=2) if sc.jitter > 0 else None
            self.trajectories.append(Trajectory(person.keyframes, sc.interpolation, offset))
        self.looks: list[PersonLook] = [
            make_look(
                p, i, self.noise, "scenario.person" if i == 0 else f"scenario.people[{i - 1}]"
            )
            for i, p in enumerate(self.people)
        ]
        self.objects = list(sc.objects)
        self.object_paths = [Trajectory(o.keyframes, sc.interpolation) for o in self.objects]
        self.object_materials = [self._object_material(o, i) for i, o in enumerate(self.objects)]
        self.light_direction = self._light_direction()

    # ------------------------------------------------------------------ cameras
    @staticmethod
    def _make_rig(cfg: SimulateConfig) -> tuple[Rig, list[CameraPose]]:
        cam = cfg.camera
        w, h = int(cfg.width), int(cfg.height)
        if cam.principal_point is None:
            cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
        else:
            cx, cy = (float(v) for v in cam.principal_point)
        distortion = np.asarray(cam.distortion, dtype=np.float64)

        def intrinsics(f: float) -> np.ndarray:
            return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])

        focal = focal_of(cfg)
        left = Camera(intrinsics(focal), distortion, w, h)
        right_focal = focal if cam.right_focal is None else cam.right_focal
        right_distortion = (
            distortion
            if cam.right_distortion is None
            else np.asarray(cam.right_distortion, dtype=np.float64)
        )
        right = Camera(intrinsics(right_focal), right_distortion, w, h)
        R_lr = _rotation_xyz(cam.right_rotation)
        centre_right_in_left = np.array([cam.baseline, 0.0, 0.0])
        T_lr = -R_lr @ centre_right_in_left
        rig = Rig.stereo(left, right, R_lr, T_lr)
        R_left = camera_rotation(cam.pitch, cam.yaw, cam.roll)
        C_left = np.array([0.0, -cam.height, 0.0])
        poses = [
            CameraPose(left, R_left, C_left),
            CameraPose(right, R_lr @ R_left, C_left + R_left.T @ centre_right_in_left),
        ]
        return rig, poses

    def scene_to_left(self, points: np.ndarray) -> np.ndarray:
        """Scene-frame points ``(N, 3)`` in left-camera coordinates ``(N, 3)``."""
        pose = self.poses[0]
        return (np.asarray(points, dtype=np.float64) - pose.centre) @ pose.R.T

    # ------------------------------------------------------------------ time
    def time_of(self, frame_index: int) -> float:
        """Timestamp of a frame, seconds (``frame / fps``, or with the config's timing jitter
        and dropped frames)."""
        if self.times is not None and 0 <= frame_index < self.n_frames:
            return float(self.times[frame_index])
        return frame_index / self.fps

    def all_times(self) -> np.ndarray:
        """``(F,)`` every frame's timestamp, seconds."""
        if self.times is not None:
            return self.times.copy()
        return np.arange(self.n_frames) / self.fps

    def truth(self, t: float) -> np.ndarray:
        """``(4,)`` head centre (left-camera metres) and radius of the tracked person at ``t``."""
        centre = head_centre_scene(self.trajectories[0].at(t))
        xyz = self.scene_to_left(centre[None, :])[0]
        return np.array([*xyz, self.people[0].head_radius])

    def facing(self, t: float, camera: int = 0) -> float:
        """Cosine of the angle between the tracked head's facing direction and the direction to
        camera ``camera`` (0: left): 1 looking straight at it, 0 in profile, -1 back turned."""
        pose = self.trajectories[0].at(t)
        head = head_centre_scene(pose)
        _, facing = body_axes(float(pose[3] + pose[4]))
        pitch = float(pose[5])
        facing = facing * np.cos(pitch) - UP * np.sin(pitch)
        to_camera = self.poses[camera].centre - head
        return float(facing @ to_camera / np.linalg.norm(to_camera))

    def face_widths(self, t: float) -> np.ndarray:
        """``(2,)`` projected width (pixels) of the tracked head's face in each camera: the head
        ellipsoid's width at its centre's depth (0 where the centre is behind the camera)."""
        person = self.people[0]
        shape = person.head_shape if person.head_shape is not None else HEAD_SHAPE
        half_width = person.head_radius * float(shape[0])
        centre = head_centre_scene(self.trajectories[0].at(t))
        widths = np.zeros(2)
        for c, pose in enumerate(self.poses):
            depth = float((pose.R @ (centre - pose.centre))[2])
            if depth > 0.05:
                widths[c] = 2.0 * half_width * pose.camera.focal / depth
        return widths

    def truth_table(self) -> np.ndarray:
        """``(F, 4)`` ground truth of every frame."""
        times = self.all_times()
        poses = self.trajectories[0].at(times)
        centres = np.column_stack([poses[:, 0], -poses[:, 1], poses[:, 2]])
        xyz = self.scene_to_left(centres)
        return np.column_stack([xyz, np.full(len(times), self.people[0].head_radius)])

    def check_visible(self) -> None:
        """Raise ConfigError if the tracked head is outside both images in every frame."""
        truth = self.truth_table()
        centres, radii, visible = self.rig.project(truth[:, :3], truth[:, 3])
        # Partly inside counts: the centre within one image radius of the image.
        near = np.zeros_like(visible)
        for c, cam in enumerate(self.rig.cameras):
            margin = np.nan_to_num(radii[c], nan=0.0)
            u, v = centres[c, :, 0], centres[c, :, 1]
            with np.errstate(invalid="ignore"):
                near[c] = (
                    (truth[:, 2] > 0)
                    & (u > -margin)
                    & (u < cam.width - 1 + margin)
                    & (v > -margin)
                    & (v < cam.height - 1 + margin)
                )
        if not np.any(near):
            raise ConfigError(
                f"config 'scenario.person.keyframes': the head is outside both camera views in all "
                f"{self.n_frames} frames of scenario '{self.cfg.scenario.name}'"
            )

    # ------------------------------------------------------------------ lighting
    def _light_direction(self) -> np.ndarray:
        d = np.asarray(self.cfg.scenario.lighting.direction, dtype=np.float64)
        d = np.array([d[0], -d[1], d[2]])
        norm = np.linalg.norm(d)
        return d / norm if norm > 0 else np.array([0.0, 1.0, 0.0])

    def lighting(self, t: float, rng: np.random.Generator | None = None) -> Lighting:
        """Gain, colour cast and light direction at ``t``; ``rng`` draws the frame's flicker."""
        light = self.cfg.scenario.lighting
        if light.keys:
            times = np.array([k.t for k in light.keys])
            gain = float(np.interp(t, times, [k.gain for k in light.keys]))
            cast_rgb = np.array(
                [np.interp(t, times, [k.cast[c] for k in light.keys]) for c in range(3)]
            )
        else:
            gain, cast_rgb = 1.0, np.ones(3)
        if rng is not None and light.flicker > 0:
            gain *= max(0.0, 1.0 + light.flicker * float(rng.standard_normal()))
        return Lighting(gain * cast_rgb[::-1], self.light_direction, light.ambient, light.diffuse)

    # ------------------------------------------------------------------ primitives
    def _object_material(self, obj: ObjectConfig, index: int) -> object:
        where = f"scenario.objects[{index}]"
        c1 = np.array(parse_colour(obj.colour, f"{where}.colour"))
        c2 = np.array(parse_colour(obj.colour2, f"{where}.colour2"))
        if obj.texture == "face":
            return mat.FacePicture(obj.face_image)
        if obj.texture == "stripes":
            return mat.Striped(c1, c2, obj.period, self.noise)
        if obj.texture == "checks":
            return mat.Checked(c1, c2, obj.period, self.noise)
        if obj.texture == "noise":
            return mat.Mottled(c1, c2, self.noise, scale=1.0 / obj.period)
        if obj.texture == "wood":
            return mat.Wooden(c1, c2, self.noise)
        return mat.Plain(c1, self.noise)

    def _object_primitive(self, index: int, t: float) -> Primitive:
        obj = self.objects[index]
        pose = self.object_paths[index].at(t)
        centre = np.array([pose[0], -pose[1], pose[2]])
        yaw = float(pose[3])
        right = np.array([np.cos(yaw), 0.0, np.sin(yaw)])
        axes = frame_axes(right, UP)
        material = self.object_materials[index]
        label = int(Label.POSTER) if obj.texture == "face" else int(Label.OBJECT)
        s = obj.size
        if obj.shape == "box":
            return Primitive("box", centre, axes, np.array([s[0], s[1], s[2]]) / 2, material, label)
        if obj.shape == "sphere":
            return Primitive("ellipsoid", centre, axes, np.full(3, float(s[0])), material, label)
        return Primitive("rect", centre, axes, np.array([s[0] / 2, s[1] / 2, 1.0]), material, label)

    def static_primitives(self) -> list[Primitive]:
        """Objects that never move (rendered once into the background)."""
        return [self._object_primitive(i, 0.0) for i, p in enumerate(self.object_paths) if p.static]

    def dynamic_primitives(self, t: float) -> list[Primitive]:
        """People and moving objects at ``t``; the tracked person's head comes first."""
        prims: list[Primitive] = []
        for person, look, path in zip(self.people, self.looks, self.trajectories):
            prims.extend(build_person(person, look, path.at(t), path.gait(t)))
        prims.extend(
            self._object_primitive(i, t) for i, p in enumerate(self.object_paths) if not p.static
        )
        return prims
