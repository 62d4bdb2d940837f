"""Real scenes for the cue contract: a stereo rig and rendered images of a person.

Two scenes: cuetrack's simulator (the first frame of its ``walk`` scenario, when
``cuetrack.sim`` is available) and, always, a minimal ray-caster of this module. Its images are
rendered, not drawn per camera: every pixel's ray (through the lens model, so
distortion is real) is intersected with a head sphere, a torso panel below it and a background
wall, each with a texture that is a function of the 3D surface point. So both cameras see the
same surfaces, as they would a real person, and every kind of cue (colour, edges, cross-camera
consistency) has something true to measure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from cuetrack.filtering.particle_filter import project_particles
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, ParticleViews, TargetInfo
from cuetrack.sim.true_target import true_target
from cuetrack.state import make_states

WIDTH, HEIGHT, FOCAL = 320, 240, 300.0
HEAD = np.array([0.05, -0.05, 2.4])  # reference-camera metres (x right, y down, z forward)
HEAD_RADIUS = 0.1
SKIN_BGR = np.array([120.0, 150.0, 210.0])  # a skin colour (the UCI model rates it skin)
SHIRT_BGR = np.array([170.0, 80.0, 40.0])
WALL_BGR = np.array([95.0, 110.0, 100.0])
WALL_Z = 5.0


def stereo_rig() -> Rig:
    """Two 320 x 240 cameras 20 cm apart, with a little barrel distortion, slightly converged."""
    K = np.array([[FOCAL, 0.0, WIDTH / 2 - 0.5], [0.0, FOCAL * 1.01, HEIGHT / 2 - 0.5], [0, 0, 1]])
    cam = Camera(K, np.array([-0.05, 0.01, 0.0, 0.0, 0.0]), WIDTH, HEIGHT)
    angle = np.deg2rad(2.0)  # the right camera turns towards the left one
    R = np.array([[np.cos(angle), 0, -np.sin(angle)], [0, 1, 0], [np.sin(angle), 0, np.cos(angle)]])
    return Rig.stereo(cam, cam, R, np.array([-0.2, 0.0, 0.0]))


def _texture(points: np.ndarray, frequency: float) -> np.ndarray:
    """``(M,)`` smooth pattern in [-1, 1] of 3D points ``(M, 3)`` (the same surface in every view)."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    return np.sin(frequency * x + 1.3 * np.sin(0.7 * frequency * y)) * np.cos(
        0.8 * frequency * y + z
    )


def render_view(
    rig: Rig, cam: int, head: np.ndarray = HEAD, radius: float = HEAD_RADIUS
) -> np.ndarray:
    """Ray-cast camera ``cam``'s ``(H, W, 3) uint8`` BGR image of the scene."""
    camera = rig.cameras[cam]
    v, u = np.mgrid[0 : camera.height, 0 : camera.width]
    uv = np.stack([u.ravel(), v.ravel()], axis=1).astype(np.float64)
    xy = camera.undistort_pixels(uv)
    rays_cam = np.column_stack([xy, np.ones(len(xy))])
    directions = rays_cam @ rig.R[cam]  # R^T d for each row: camera -> reference axes
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    origin = rig.camera_centre(cam)

    n = len(directions)
    depth = np.full(n, np.inf)
    colour = np.zeros((n, 3))

    # Background wall z = WALL_Z.
    t_wall = (WALL_Z - origin[2]) / directions[:, 2]
    hit = origin + t_wall[:, None] * directions
    depth = np.where(t_wall > 0, t_wall, depth)
    colour[:] = WALL_BGR * (0.8 + 0.2 * _texture(hit, 9.0))[:, None]

    # Torso: a panel 40 cm wide from 12 to 65 cm below the head centre, just behind it.
    z_torso = head[2] + 0.03
    t_torso = (z_torso - origin[2]) / directions[:, 2]
    hit = origin + t_torso[:, None] * directions
    on_torso = (
        (t_torso > 0)
        & (t_torso < depth)
        & (np.abs(hit[:, 0] - head[0]) < 0.2)
        & (hit[:, 1] > head[1] + 0.12)
        & (hit[:, 1] < head[1] + 0.65)
    )
    depth = np.where(on_torso, t_torso, depth)
    colour[on_torso] = SHIRT_BGR * (0.8 + 0.2 * _texture(hit[on_torso], 30.0))[:, None]

    # Head: a sphere, lit from the front, with a faint texture.
    oc = origin - head
    b = directions @ oc
    disc = b * b - (oc @ oc - radius * radius)
    with np.errstate(invalid="ignore"):
        t_head = -b - np.sqrt(disc)
    on_head = (disc > 0) & (t_head > 0) & (t_head < depth)
    hit = origin + t_head[on_head, None] * directions[on_head]
    normal = (hit - head) / radius
    shade = 0.75 + 0.25 * np.clip(-normal[:, 2], 0.0, 1.0)
    colour[on_head] = SKIN_BGR * (shade * (0.92 + 0.08 * _texture(hit, 60.0)))[:, None]

    image = np.clip(np.rint(colour), 0, 255).astype(np.uint8)
    return image.reshape(camera.height, camera.width, 3)


@dataclass(frozen=True)
class Scene:
    """The rig, its images of the person, and where the person is."""

    rig: Rig
    images: tuple[np.ndarray, ...]
    head: np.ndarray
    radius: float

    def frame(self, missing: int | None = None) -> Frame:
        """A fresh frame (empty cache); camera ``missing`` delivered no image."""
        images = tuple(None if c == missing else img for c, img in enumerate(self.images))
        return Frame(index=0, timestamp=0.0, images=images)

    def views(self, states: np.ndarray, frame: Frame) -> ParticleViews:
        """The particle filter's own projection of ``states`` for ``frame``."""
        return project_particles(self.rig, states, frame)

    def target(self) -> TargetInfo:
        """What a face detector would report: the projected head's box in every camera."""
        return true_target(self.rig, self.head, self.radius)

    def start_states(self, rng: np.random.Generator, n: int = 50) -> np.ndarray:
        """``(n, 7)`` an initialiser's cloud: around the head, 3 cm spread."""
        return make_states(self.head + rng.normal(0.0, 0.03, (n, 3)), radius=self.radius)

    def awkward_states(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``(n, 7)`` particles: most near the head, some behind the cameras, outside the images,
        almost touching a camera (a huge projected head) and with odd radii."""
        pos = self.head + rng.normal(0.0, 0.15, (n, 3))
        radius = np.clip(rng.normal(self.radius, 0.02, n), 0.03, None)
        states = make_states(pos, rng.normal(0.0, 0.3, (n, 3)), radius)
        if n >= 10:
            states[0, 0:3] = (0.0, 0.0, -1.0)  # behind both cameras
            states[1, 0:3] = (5.0, 0.0, 2.4)  # far outside both images
            states[2, 0:3] = (0.0, 0.0, 0.02)  # 2 cm in front of the left camera
            states[3, 0:3] = (-0.1, 0.0, 0.02)  # behind the right camera's image plane
            states[4, 6] = 1e-4  # a point-sized head
            states[5, 6] = 2.0  # a giant head covering the images
            states[6, 0:3] = (0.9, 0.0, 2.4)  # inside the right image only (edge of the left one)
        return states


def raycast_scene() -> Scene:
    rig = stereo_rig()
    return Scene(
        rig, tuple(render_view(rig, c) for c in range(rig.n_cameras)), HEAD.copy(), HEAD_RADIUS
    )


def simulator_scene() -> Scene:
    """The first frame of cuetrack's simulator's ``walk`` scene at 320 x 240 (skips without it)."""
    try:
        from cuetrack.sim import SimulatedSource
    except ImportError as exc:
        pytest.skip(f"cuetrack.sim.SimulatedSource is not available: {exc}")
    source = SimulatedSource("walk", seed=0, n_frames=1, width=320, height=240)
    truth = source.truth_at(0)
    images = source.frame(0).images
    assert all(image is not None for image in images)
    return Scene(
        source.rig, tuple(images), np.asarray(truth[:3], dtype=np.float64), float(truth[3])
    )


@pytest.fixture(scope="session", params=["raycast", "simulator"])
def scene(request) -> Scene:
    """The scene every contract test runs on: the ray-cast person above, and the simulator's."""
    return raycast_scene() if request.param == "raycast" else simulator_scene()


@pytest.fixture(scope="session")
def facing_scene() -> Scene:
    """The simulator's ``walk`` at 640 x 480, first frame: a person facing the cameras at 2.5 m
    (faces big enough for a face detector, unlike the 320 x 240 scenes)."""
    try:
        from cuetrack.sim import SimulatedSource
    except ImportError as exc:
        pytest.skip(f"cuetrack.sim.SimulatedSource is not available: {exc}")
    source = SimulatedSource("walk", seed=0, n_frames=1)
    truth = np.asarray(source.truth_at(0), dtype=np.float64)
    return Scene(source.rig, tuple(source.frame(0).images), truth[:3], float(truth[3]))
