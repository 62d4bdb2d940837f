"""Numpy ray casting of a :class:`~cuetrack.sim.scene.Scene` into a stereo pair and label images.

Every pixel's ray comes from the camera's own ``K`` and distortion (undistorted once per camera
with :meth:`Camera.undistort_pixels`), so the images agree with calibration.yml: a scene point
projected with ``cv2.projectPoints`` lands on the pixel whose ray passes through it.

Speed: the room and static objects are rendered once per camera into a background (colour,
depth, labels). Per frame, each moving primitive is intersected only with the rays of its
projected bounding box, against that depth buffer (nearest hit wins), then lighting, optical blur
and sensor noise are applied to the whole image.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.camera import Camera
from cuetrack.sim import textures
from cuetrack.sim.config import parse_colour
from cuetrack.sim.labels import PERSON_BASE, Label, head_mask
from cuetrack.sim.primitives import LocalRays, Primitive, apply_matrix, intersect, surface
from cuetrack.sim.scene import CameraPose, Lighting, Scene

# Samples per edge when mapping a normalised-coordinate box to pixels through the distortion.
_EDGE_SAMPLES = 9
# Extra pixels around a primitive's projected bounding box.
_WINDOW_MARGIN = 2
# Least diffuse light on the room's faces (bounced light; the ceiling would be black otherwise).
ROOM_INDIRECT = 0.45


@dataclass
class RenderedFrame:
    """One rendered stereo frame.

    Attributes
    ----------
    images : list of (H, W, 3) uint8 BGR
        Left, right.
    labels : list of (H, W) uint8
        :mod:`cuetrack.sim.labels` values per pixel, left and right.
    head_pixels : (2,) int
        Pixels of the tracked head visible in each image.
    head_area : (2,) int
        Pixels the head would cover in each image with nothing in front of it.
    """

    images: list[np.ndarray]
    labels: list[np.ndarray]
    head_pixels: np.ndarray
    head_area: np.ndarray


@lru_cache(maxsize=8)
def _pixel_rays(
    K: bytes, D: bytes, width: int, height: int, R: bytes
) -> tuple[np.ndarray, np.ndarray]:
    """Undistorted normalised coordinates ``(H*W, 2)`` and unit scene-frame rays ``(H, W, 3)
    float32`` of every pixel of a camera (cached: many scenes share a rig, and the exact
    undistortion of every pixel is the slowest part of building a renderer).
    """
    camera = Camera(np.frombuffer(K).reshape(3, 3), np.frombuffer(D), width, height)
    cols, rows = np.meshgrid(
        np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64)
    )
    xy = camera.undistort_pixels(np.column_stack([cols.ravel(), rows.ravel()]))
    if not np.all(np.isfinite(xy)):
        raise ConfigError(
            "config 'camera.distortion': the lens model has no inverse inside the image"
        )
    rays = np.column_stack([xy, np.ones(xy.shape[0])])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    # Camera to scene: d_scene = R^T d_cam, i.e. rows @ R.
    dirs = apply_matrix(rays.astype(np.float32), np.frombuffer(R).reshape(3, 3))
    for array in (xy, dirs):
        array.flags.writeable = False  # shared between renderers
    return xy, dirs.reshape(height, width, 3)


class _CameraBuffers:
    """Per-camera constants: pixel rays and the static background."""

    def __init__(self, pose: CameraPose) -> None:
        cam = pose.camera
        self.pose = pose
        self.width, self.height = cam.width, cam.height
        xy, self.dirs = _pixel_rays(
            cam.K.tobytes(),
            cam.D.tobytes(),
            cam.width,
            cam.height,
            np.asarray(pose.R, dtype=np.float64).tobytes(),
        )
        self.xy_min = xy.min(axis=0)
        self.xy_max = xy.max(axis=0)
        self.origin = np.asarray(pose.centre, dtype=np.float64)
        self.pixel_angle = 1.0 / cam.focal  # radians per pixel near the optical axis
        self.depth = np.empty((cam.height, cam.width), np.float32)
        self.radiance = np.empty((cam.height, cam.width, 3), np.float32)
        self.labels = np.empty((cam.height, cam.width), np.uint8)

    @lru_cache(maxsize=4)  # noqa: B019 - one renderer's buffers, a handful of strengths
    def vignette(self, strength: float) -> np.ndarray:
        """``(H, W) float32`` radial brightness falloff: 1 at the centre, ``1 - strength`` in
        the corners (smooth, ``1 - s r^4`` of the normalised radius)."""
        rows, cols = np.mgrid[0 : self.height, 0 : self.width].astype(np.float32)
        cx, cy = (self.width - 1) / 2.0, (self.height - 1) / 2.0
        r2 = ((cols - cx) ** 2 + (rows - cy) ** 2) / (cx * cx + cy * cy)
        return (1.0 - np.float32(strength) * r2 * r2).astype(np.float32)

    def project(self, scene_points: np.ndarray) -> np.ndarray | None:
        """Pixels ``(N, 2)`` of scene-frame points ``(N, 3)``, or None if any is behind."""
        pc = (np.asarray(scene_points, dtype=np.float64) - self.origin) @ self.pose.R.T
        if np.any(pc[:, 2] <= 0.05):
            return None
        cam = self.pose.camera
        uv, _ = cv2.projectPoints(pc, np.zeros(3), np.zeros(3), cam.K, cam.D)
        return uv.reshape(-1, 2)

    def window(self, prim: Primitive) -> tuple[int, int, int, int] | None:
        """Pixel box ``(r0, r1, c0, c1)`` (end exclusive) that contains the primitive, or None."""
        pc = (prim.corners() - self.origin) @ self.pose.R.T
        if np.all(pc[:, 2] <= 0):
            return None  # behind the camera
        if np.any(pc[:, 2] < 0.05):
            return 0, self.height, 0, self.width
        xn = pc[:, :2] / pc[:, 2:3]
        lo = np.maximum(xn.min(axis=0), self.xy_min)
        hi = np.minimum(xn.max(axis=0), self.xy_max)
        if np.any(lo > hi):
            return None
        s = np.linspace(0.0, 1.0, _EDGE_SAMPLES)
        xs = lo[0] + s * (hi[0] - lo[0])
        ys = lo[1] + s * (hi[1] - lo[1])
        edge = np.concatenate(
            [
                np.column_stack([xs, np.full_like(xs, lo[1])]),
                np.column_stack([xs, np.full_like(xs, hi[1])]),
                np.column_stack([np.full_like(ys, lo[0]), ys]),
                np.column_stack([np.full_like(ys, hi[0]), ys]),
            ]
        )
        cam = self.pose.camera
        pts = np.column_stack([edge, np.ones(edge.shape[0])])
        uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.D)
        uv = uv.reshape(-1, 2)
        c0 = max(0, int(np.floor(uv[:, 0].min())) - _WINDOW_MARGIN)
        c1 = min(self.width, int(np.ceil(uv[:, 0].max())) + _WINDOW_MARGIN + 1)
        r0 = max(0, int(np.floor(uv[:, 1].min())) - _WINDOW_MARGIN)
        r1 = min(self.height, int(np.ceil(uv[:, 1].max())) + _WINDOW_MARGIN + 1)
        if c0 >= c1 or r0 >= r1:
            return None
        return r0, r1, c0, c1


def _shade(normal: np.ndarray, light: Lighting, indirect: float = 0.0) -> np.ndarray:
    """Lambert factor ``(K,)``: ambient plus diffuse from a directional light.

    ``indirect`` is the least diffuse factor (light bounced off the room reaches surfaces that
    face away from the lamp, such as the ceiling).
    """
    toward_light = (-light.direction).astype(np.float32)
    lambert = (
        normal[:, 0] * toward_light[0]
        + normal[:, 1] * toward_light[1]
        + normal[:, 2] * toward_light[2]
    )
    lambert = np.maximum(lambert, np.float32(indirect))
    return np.float32(light.ambient) + np.float32(light.diffuse) * lambert


def draw(
    buffers: _CameraBuffers,
    prim: Primitive,
    light: Lighting,
    depth: np.ndarray,
    radiance: np.ndarray,
    labels: np.ndarray,
) -> int:
    """Z-buffer ``prim`` into the buffers; returns the pixels whose ray hits it at all."""
    window = buffers.window(prim)
    if window is None:
        return 0
    r0, r1, c0, c1 = window
    dirs = buffers.dirs[r0:r1, c0:c1].reshape(-1, 3)
    t, rays = intersect(prim, buffers.origin, dirs)
    dwin = depth[r0:r1, c0:c1]
    t_img = t.reshape(dwin.shape)
    wins = t_img < dwin
    hits = int(np.count_nonzero(np.isfinite(t)))
    if not np.any(wins):
        return hits
    flat = np.flatnonzero(wins)
    local, metric, normal = surface(
        prim, LocalRays(rays.origin, rays.dirs[flat]), t[flat], dirs[flat]
    )
    footprint = t[flat] * np.float32(buffers.pixel_angle)
    colour, part_labels, flat = prim.material.albedo(prim, local, metric, footprint)
    shade = _shade(normal, light)
    if flat is not None:
        # A photo is lit as a whole, as if it were a plane facing along the primitive's local z.
        facing = np.asarray(prim.axes, dtype=np.float32)[:, 2][None, :]
        shade = shade * (1 - flat) + _shade(facing, light)[0] * flat
    dwin[wins] = t_img[wins]
    radiance[r0:r1, c0:c1][wins] = colour * shade[:, None]
    labels[r0:r1, c0:c1][wins] = prim.label if part_labels is None else part_labels
    return hits


class Room:
    """The room's six faces as seen from inside, with their textures."""

    def __init__(self, scene: Scene) -> None:
        room = scene.cfg.scenario.room
        x_mid = 0.5 * scene.cfg.camera.baseline
        self.lo = np.array([x_mid - room.width / 2, -room.height, -room.back])
        self.hi = np.array([x_mid + room.width / 2, 0.0, room.depth - room.back])
        self.cfg = room
        self.noise = scene.noise
        self.floor_colour = np.array(parse_colour("#8c877d", "floor"))
        self.wood = (
            np.array(parse_colour("#9a7350", "wood")),
            np.array(parse_colour("#5e4229", "wood")),
        )
        self.walls = {  # (axis, side) -> base colour: far, left, right, behind
            (2, 1): np.array(parse_colour("#a7b8a8", "wall")),
            (0, 0): np.array(parse_colour("#b0b8c8", "wall")),
            (0, 1): np.array(parse_colour("#c4bcae", "wall")),
            (2, 0): np.array(parse_colour("#b8b0a8", "wall")),
        }
        self.ceiling = np.array(parse_colour("#dcdcd6", "ceiling"))
        if room.floor_colour is not None:
            self.floor_colour = np.array(parse_colour(room.floor_colour, "room.floor_colour"))
            self.wood = (self.floor_colour, self.floor_colour * 0.6)
        if room.wall_colour is not None:
            base = np.array(parse_colour(room.wall_colour, "room.wall_colour"))
            # Each wall a slightly different shade, as walls lit from different sides are.
            for k, key in enumerate(self.walls):
                self.walls[key] = np.clip(base * (1.0 - 0.06 * k), 0.0, 1.0)

    def hit(
        self, origin: np.ndarray, dirs: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exit distance ``(K,)``, face axis ``(K,)`` and side ``(K,)`` (0 = low, 1 = high)."""
        o = origin.astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.float32(1.0) / dirs
            t_lo = (self.lo.astype(np.float32) - o) * inv
            t_hi = (self.hi.astype(np.float32) - o) * inv
        t_exit = np.where(dirs > 0, t_hi, t_lo)
        t_exit = np.where(dirs == 0, np.float32(np.inf), t_exit)
        axis = np.argmin(t_exit, axis=1)
        t = t_exit[np.arange(dirs.shape[0]), axis]
        side = (dirs[np.arange(dirs.shape[0]), axis] > 0).astype(np.int64)
        return t, axis, side

    def colour(
        self, points: np.ndarray, axis: np.ndarray, side: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Albedo ``(K, 3)``, inward normals ``(K, 3)`` and labels ``(K,)`` of room hit points."""
        k = points.shape[0]
        albedo = np.empty((k, 3), np.float32)
        normal = np.zeros((k, 3), np.float32)
        normal[np.arange(k), axis] = np.where(side == 1, -1.0, 1.0)
        labels = np.full(k, int(Label.WALL), np.uint8)
        x, y, z = points[:, 0], points[:, 1], points[:, 2]
        height = -y
        floor = (axis == 1) & (side == 1)
        ceiling = (axis == 1) & (side == 0)
        labels[floor] = Label.FLOOR
        labels[ceiling] = Label.CEILING
        if np.any(floor):
            if self.cfg.floor == "tiles":
                albedo[floor] = textures.tiles(self.noise, x[floor], z[floor], self.floor_colour)
            elif self.cfg.floor == "wood":
                albedo[floor] = textures.wood(self.noise, x[floor], z[floor], *self.wood)
            else:
                albedo[floor] = (
                    self.floor_colour
                    * (0.9 + 0.2 * self.noise.fbm(x[floor] * 8, z[floor] * 8))[:, None]
                )
        if np.any(ceiling):
            albedo[ceiling] = (
                self.ceiling
                * (0.95 + 0.1 * self.noise.fbm(x[ceiling] * 3, z[ceiling] * 3))[:, None]
            )
        for (ax, sd), base in self.walls.items():
            m = (axis == ax) & (side == sd)
            if not np.any(m):
                continue
            along = x[m] if ax == 2 else z[m]  # horizontal coordinate on this wall
            h = height[m]
            albedo[m] = self._wall(along + 3.1 * ax + 1.7 * sd, h, base)
        return albedo, normal, labels

    def _wall(self, along: np.ndarray, height: np.ndarray, base: np.ndarray) -> np.ndarray:
        noise = self.noise
        if self.cfg.walls == "plain":
            colour = base[None, :] * (0.93 + 0.14 * noise.fbm(along * 4, height * 4, 3))[:, None]
        else:
            period = 0.3 if self.cfg.walls == "wallpaper" else 0.5
            colour = textures.stripes(along, period, base, base * 0.9, duty=0.55)
            if self.cfg.walls == "wallpaper":
                # A faint repeating motif between the stripes.
                motif = noise.fbm(np.mod(along, period) * 20, np.mod(height, 0.4) * 20, 2)
                colour = colour * (0.94 + 0.1 * motif)[:, None]
            colour = colour * (0.95 + 0.08 * noise.fbm(along * 3, height * 3, 2))[:, None]
        # Skirting board and a dado rail: strong horizontal edges, as in real rooms.
        skirting = height < 0.1
        colour[skirting] = np.array([0.30, 0.33, 0.36], np.float32)
        rail = (height > 0.9) & (height < 0.95)
        colour[rail] = np.array([0.85, 0.86, 0.86], np.float32)
        return colour.astype(np.float32)


class StereoRenderer:
    """Renders a scene's frames; the background is computed once.

    Parameters
    ----------
    scene : Scene
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.cameras = [_CameraBuffers(pose) for pose in scene.poses]
        self.room = Room(scene)
        light = scene.lighting(0.0)
        for buffers in self.cameras:
            self._background(buffers, light)

    def _background(self, buffers: _CameraBuffers, light: Lighting) -> None:
        dirs = buffers.dirs.reshape(-1, 3)
        t, axis, side = self.room.hit(buffers.origin, dirs)
        points = buffers.origin.astype(np.float32)[None, :] + t[:, None] * dirs
        albedo, normal, labels = self.room.colour(points, axis, side)
        shape = (buffers.height, buffers.width)
        buffers.depth[:] = t.reshape(shape)
        buffers.radiance[:] = (albedo * _shade(normal, light, ROOM_INDIRECT)[:, None]).reshape(
            *shape, 3
        )
        buffers.labels[:] = labels.reshape(shape)
        for prim in self.scene.static_primitives():
            draw(buffers, prim, light, buffers.depth, buffers.radiance, buffers.labels)

    def render(self, frame_index: int, rng: np.random.Generator) -> RenderedFrame:
        """Render frame ``frame_index``; ``rng`` draws its flicker and sensor noise."""
        scene = self.scene
        t = scene.time_of(frame_index)
        light = scene.lighting(t, rng)
        prims = scene.dynamic_primitives(t)
        noise_cfg = scene.cfg.noise
        effects = scene.cfg.effects
        images, label_images = [], []
        head_pixels = np.zeros(2, dtype=np.int64)
        head_area = np.zeros(2, dtype=np.int64)
        for c, buffers in enumerate(self.cameras):
            depth = buffers.depth.copy()
            radiance = buffers.radiance.copy()
            labels = buffers.labels.copy()
            for k, prim in enumerate(prims):
                hits = draw(buffers, prim, light, depth, radiance, labels)
                if k == 0:  # the tracked head
                    head_area[c] = hits
            head_pixels[c] = int(np.count_nonzero(head_mask(labels)))
            response = (effects.left, effects.right)[c]
            gain = light.gain_bgr.astype(np.float32) * np.float32(255.0)
            if c == 1:
                gain = gain * np.asarray(noise_cfg.right_gain[::-1], dtype=np.float32)
            if response.gain != [1.0, 1.0, 1.0]:
                gain = gain * np.asarray(response.gain[::-1], dtype=np.float32)
            image = radiance * gain
            if response.vignetting > 0:
                image *= buffers.vignette(response.vignetting)[..., None]
            if effects.motion_blur > 0:
                image = self._motion_blur(buffers, image, labels, t, effects.motion_blur)
            if noise_cfg.blur > 0:
                image = cv2.GaussianBlur(image, (0, 0), float(noise_cfg.blur))
            std = noise_cfg.std if response.noise is None else response.noise
            if std > 0:
                image += rng.standard_normal(image.shape, dtype=np.float32) * np.float32(std)
            if response.gamma != 1.0:
                image = np.float32(255.0) * (np.clip(image, 0, 255) / np.float32(255.0)) ** (
                    np.float32(1.0 / response.gamma)
                )
            out = np.clip(image + np.float32(0.5), 0, 255).astype(np.uint8)
            if effects.jpeg_quality > 0:
                ok, data = cv2.imencode(
                    ".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(effects.jpeg_quality)]
                )
                decoded = cv2.imdecode(data, cv2.IMREAD_COLOR) if ok else None
                assert decoded is not None
                out = decoded.astype(np.uint8, copy=False)
            images.append(out)
            label_images.append(labels)
        return RenderedFrame(images, label_images, head_pixels, head_area)

    def _motion_blur(
        self,
        buffers: _CameraBuffers,
        image: np.ndarray,
        labels: np.ndarray,
        t: float,
        exposure: float,
    ) -> np.ndarray:
        """Smear each person's pixels along the image motion of their head during the exposure
        ``(t - exposure, t]`` (a line kernel; the label images stay sharp)."""
        out = image
        for k, path in enumerate(self.scene.trajectories):
            ends = np.stack([path.at(t - exposure)[:3], path.at(t)[:3]])
            scene_points = np.column_stack([ends[:, 0], -ends[:, 1], ends[:, 2]])
            uv = buffers.project(scene_points)
            if uv is None:
                continue
            step = uv[1] - uv[0]
            length = float(np.hypot(*step))
            if length < 1.0:
                continue
            size = int(np.ceil(length)) | 1
            kernel = np.zeros((size, size), np.float32)
            half = (size - 1) / 2.0
            d = step / length
            cv2.line(
                kernel,
                (int(round(half - d[0] * half)), int(round(half - d[1] * half))),
                (int(round(half + d[0] * half)), int(round(half + d[1] * half))),
                1.0,
                1,
                cv2.LINE_AA,
            )
            kernel /= kernel.sum()
            person = (labels // PERSON_BASE) == k + 1
            if not np.any(person):
                continue
            rows, cols = np.nonzero(person)
            r0, r1 = max(0, rows.min() - size), min(image.shape[0], rows.max() + size + 1)
            c0, c1 = max(0, cols.min() - size), min(image.shape[1], cols.max() + size + 1)
            window = out[r0:r1, c0:c1]
            smeared = cv2.filter2D(window, -1, kernel, borderType=cv2.BORDER_REPLICATE)
            # The smear covers the person and the band it moved through.
            reach = cv2.dilate(person[r0:r1, c0:c1].astype(np.uint8), np.ones((size, size)))
            weight = cv2.GaussianBlur(reach.astype(np.float32), (0, 0), max(0.5, size / 6))
            out = out.copy() if out is image else out
            out[r0:r1, c0:c1] = window * (1 - weight[..., None]) + smeared * weight[..., None]
        return out
