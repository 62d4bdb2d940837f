"""Ray intersection with the scene's primitives: ellipsoids, capsules, boxes, rectangles.

Every primitive is a unit shape in its own local frame, placed by a rotation, a per-axis scale
and a centre. A ray ``o + t d`` in the scene frame maps to ``o' + t d'`` in the unit frame with
the *same* ``t``, so the nearest hit over all primitives is a plain minimum over ``t``.

Scene frame ("room frame" of the renderer): x right, y down, z forward (OpenCV axes, right-handed),
origin on the floor below the left camera.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

# Hits closer than this (metres) are ignored: the camera is never inside a primitive.
T_MIN = 1e-4

SHAPES = ("ellipsoid", "capsule", "box", "rect")


@dataclass
class Primitive:
    """A placed unit shape.

    Attributes
    ----------
    shape : str
        ``ellipsoid`` (unit sphere), ``capsule`` (segment ``y in [-half, half]`` swept by the unit
        sphere), ``box`` (``[-1, 1]^3``) or ``rect`` (``z = 0, |x|, |y| <= 1``).
    centre : (3,) float64
        Scene-frame position of the local origin.
    axes : (3, 3) float64
        Columns are the local x, y, z axes in the scene frame (a rotation).
    scale : (3,) float64
        Metres per local unit along each axis (semi-axes of an ellipsoid, half-sizes of a box).
    material : object
        ``material.albedo(prim, local, metric, footprint) -> (colours, labels, flat)``, see
        :mod:`cuetrack.sim.materials`.
    label : int
        Label image value where this primitive is visible (the material may refine it).
    half : float
        Capsule half-length of the segment, in local units.
    """

    shape: str
    centre: np.ndarray
    axes: np.ndarray
    scale: np.ndarray
    material: Any
    label: int
    half: float = 0.0

    def extent(self) -> np.ndarray:
        """``(3,)`` half-sizes (metres) of the primitive's box along its local axes."""
        extent = np.array(self.scale, dtype=np.float64)
        if self.shape == "capsule":
            extent[1] *= 1.0 + self.half
        elif self.shape == "rect":
            extent[2] = 0.0
        return extent

    def corners(self) -> np.ndarray:
        """``(8, 3)`` scene-frame corners of the oriented box that encloses the primitive."""
        signs = np.array(
            [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float
        )
        return (
            np.asarray(self.centre, dtype=np.float64)
            + (signs * self.extent()) @ np.asarray(self.axes).T
        )

    def to_local(self, origin: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ray origin (3,) and directions (K, 3) in unit-shape coordinates (float32)."""
        rot = np.asarray(self.axes, dtype=np.float64)
        inv_scale = 1.0 / np.asarray(self.scale, dtype=np.float64)
        o = ((np.asarray(origin, dtype=np.float64) - self.centre) @ rot) * inv_scale
        m = (rot * inv_scale[None, :]).astype(np.float32)  # d' = (d @ rot) / scale
        return o.astype(np.float32), apply_matrix(dirs, m)

    def normals_to_scene(self, local_normals: np.ndarray) -> np.ndarray:
        """Unit-shape normals (K, 3) to unit scene-frame normals (K, 3) float32."""
        # Normals transform with the inverse transpose of (rot @ diag(scale)).
        m = (np.asarray(self.axes) / np.asarray(self.scale)[None, :]).astype(np.float32)
        n = apply_matrix(local_normals, m.T)
        n /= np.linalg.norm(n, axis=1, keepdims=True) + np.float32(1e-12)
        return n


def apply_matrix(rows: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``rows @ m`` for ``(K, 3) float32`` rows and a ``(3, 3)`` matrix.

    ``cv2.transform`` rather than ``@``: numpy's matmul hands this shape to a multi-threaded BLAS
    whose threads busy-wait, which costs far more CPU than the product on a loaded machine.
    """
    rows = np.ascontiguousarray(rows, dtype=np.float32)
    if rows.shape[0] == 0:
        return rows.copy()
    out = cv2.transform(rows.reshape(-1, 1, 3), np.ascontiguousarray(m.T, dtype=np.float32))
    return out.reshape(-1, 3)


def intersect(
    prim: Primitive, origin: np.ndarray, dirs: np.ndarray
) -> tuple[np.ndarray, LocalRays]:
    """Ray parameter of the first hit, ``(K,) float32`` (``inf`` where the ray misses).

    Parameters
    ----------
    prim : Primitive
    origin : (3,) float64
        Ray origin (the camera centre), scene frame.
    dirs : (K, 3) float32
        Unit ray directions, scene frame; ``t`` is then the distance in metres.

    Returns
    -------
    t : (K,) float32
    rays : LocalRays
        The rays in unit-shape coordinates, for :func:`surface`.
    """
    o, d = prim.to_local(origin, dirs)
    if prim.shape == "ellipsoid":
        t = _sphere(o, d, np.zeros(3, np.float32))
    elif prim.shape == "capsule":
        t = _capsule(o, d, np.float32(prim.half))
    elif prim.shape == "box":
        t = _box(o, d)
    elif prim.shape == "rect":
        t = _rect(o, d)
    else:
        raise ValueError(f"unknown shape {prim.shape!r}")
    return t, LocalRays(o, d)


@dataclass
class LocalRays:
    """Rays in a primitive's unit-shape coordinates: origin (3,) and directions (K, 3) float32."""

    origin: np.ndarray
    dirs: np.ndarray


def _sphere(o: np.ndarray, d: np.ndarray, centre: np.ndarray) -> np.ndarray:
    oc = o - centre
    a = np.einsum("ij,ij->i", d, d)
    b = d[:, 0] * oc[0] + d[:, 1] * oc[1] + d[:, 2] * oc[2]
    c = np.float32(oc @ oc - 1.0)
    disc = b * b - a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / a
    return np.where((disc >= 0) & (t > T_MIN), t, np.float32(np.inf)).astype(np.float32)


def _capsule(o: np.ndarray, d: np.ndarray, half: np.float32) -> np.ndarray:
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    a = dx * dx + dz * dz
    b = o[0] * dx + o[2] * dz
    c = np.float32(o[0] * o[0] + o[2] * o[2] - 1.0)
    disc = b * b - a * c
    inf = np.float32(np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        t_cyl = (-b - np.sqrt(disc)) / a
        y = o[1] + t_cyl * dy
    # Rays along the axis (a ~ 0) can only enter through a cap: the one on the origin's side.
    along = a < 1e-9
    y = np.where(along, np.float32(np.sign(o[1]) * (half + 1)), y)
    body = (~along) & (disc >= 0) & (np.abs(y) <= half) & (t_cyl > T_MIN)
    t = np.where(body, t_cyl, inf)
    # Otherwise the first hit (if any) is on the cap sphere at the end the cylinder entry overshot.
    need_cap = ~body & ((disc >= 0) | along)
    if np.any(need_cap):
        idx = np.flatnonzero(need_cap)
        cap_y = np.where(y[idx] > 0, half, -half).astype(np.float32)
        oc = np.empty((idx.size, 3), dtype=np.float32)
        oc[:, 0] = o[0]
        oc[:, 1] = o[1] - cap_y
        oc[:, 2] = o[2]
        dd = d[idx]
        aa = np.einsum("ij,ij->i", dd, dd)
        bb = np.einsum("ij,ij->i", dd, oc)
        cc = np.einsum("ij,ij->i", oc, oc) - 1.0
        disc2 = bb * bb - aa * cc
        with np.errstate(invalid="ignore"):
            tc = (-bb - np.sqrt(disc2)) / aa
        t[idx] = np.where((disc2 >= 0) & (tc > T_MIN), tc, inf)
    return t.astype(np.float32)


def _box(o: np.ndarray, d: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.float32(1.0) / d
        t1 = (np.float32(-1.0) - o) * inv
        t2 = (np.float32(1.0) - o) * inv
    # A zero direction component gives +-inf: the slab test still works. (NaN, a ray exactly
    # along a face plane, compares False: a miss.)
    lo = np.minimum(t1, t2)
    hi = np.maximum(t1, t2)
    t_near = np.maximum(np.maximum(lo[:, 0], lo[:, 1]), lo[:, 2])
    t_far = np.minimum(np.minimum(hi[:, 0], hi[:, 1]), hi[:, 2])
    hit = (t_near <= t_far) & (t_near > T_MIN)
    return np.where(hit, t_near, np.float32(np.inf)).astype(np.float32)


def _rect(o: np.ndarray, d: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[2] / d[:, 2]
        x = o[0] + t * d[:, 0]
        y = o[1] + t * d[:, 1]
    hit = (t > T_MIN) & (np.abs(x) <= 1) & (np.abs(y) <= 1)
    return np.where(hit, t, np.float32(np.inf)).astype(np.float32)


def surface(
    prim: Primitive, rays: LocalRays, t: np.ndarray, dirs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hit points of rays known to hit ``prim``.

    Parameters
    ----------
    prim : Primitive
    rays : LocalRays
        The hitting rays in unit-shape coordinates (a subset of :func:`intersect`'s).
    t : (K,) float32
        Their hit distances.
    dirs : (K, 3) float32
        The same rays' scene-frame directions.

    Returns
    -------
    local : (K, 3) float32
        Hit point in unit-shape coordinates.
    metric : (K, 3) float32
        Hit point in the local frame in metres (``local * scale``): texture coordinates.
    normal : (K, 3) float32
        Unit scene-frame normal facing the camera.
    """
    local = rays.origin[None, :] + t[:, None] * rays.dirs
    if prim.shape == "ellipsoid":
        n_local = local
    elif prim.shape == "capsule":
        n_local = local.copy()
        n_local[:, 1] -= np.clip(local[:, 1], -prim.half, prim.half)
    elif prim.shape == "box":
        axis = np.argmax(np.abs(local), axis=1)
        n_local = np.zeros_like(local)
        n_local[np.arange(local.shape[0]), axis] = np.sign(local[np.arange(local.shape[0]), axis])
    else:  # rect
        n_local = np.zeros_like(local)
        n_local[:, 2] = 1.0
    normal = prim.normals_to_scene(n_local.astype(np.float32))
    # Face the camera (a rectangle is two-sided).
    flip = np.einsum("ij,ij->i", normal, dirs) > 0
    normal[flip] *= -1
    metric = local * np.asarray(prim.scale, dtype=np.float32)[None, :]
    return local.astype(np.float32), metric.astype(np.float32), normal


def frame_axes(right: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Rotation with local x = ``right``, local y = ``up`` (orthonormalised), z = x cross y."""
    y = np.asarray(up, dtype=np.float64)
    y = y / np.linalg.norm(y)
    x = np.asarray(right, dtype=np.float64)
    x = x - (x @ y) * y
    x = x / np.linalg.norm(x)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


def segment_capsule(
    p0: np.ndarray,
    p1: np.ndarray,
    radius: float,
    material: Any,
    label: int,
    right: np.ndarray,
    depth_radius: float | None = None,
    cap_radius: float | None = None,
) -> Primitive:
    """A capsule from ``p0`` to ``p1`` (scene frame) of ``radius`` (metres).

    Local y runs from ``p0`` (negative) to ``p1``; local x is ``right`` made perpendicular.
    ``depth_radius`` flattens the cross-section along local z; ``cap_radius`` sets the height
    of the rounded ends (default: ``radius``).
    """
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    up = axis / length if length > 1e-9 else np.array([0.0, -1.0, 0.0])
    if abs(float(np.dot(right, up))) > 0.99:  # right parallel to the segment: pick another
        right = np.cross(up, [0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    axes = frame_axes(right, up)
    ry = radius if cap_radius is None else cap_radius
    scale = np.array([radius, ry, radius if depth_radius is None else depth_radius])
    return Primitive("capsule", (p0 + p1) / 2, axes, scale, material, label, half=0.5 * length / ry)
