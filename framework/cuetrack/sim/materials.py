"""Surface colours of primitives: ``albedo(prim, local, metric) -> (colours, labels)``.

``local`` (K, 3) is the hit point in unit-shape coordinates, ``metric`` (K, 3) the same in metres
(texture coordinates that do not stretch with the shape), ``footprint`` (K,) the metres one pixel
covers there (to pick a prefiltered texture level, so small faces do not alias). Colours are BGR float32 in [0, 1].
``labels`` refines the primitive's label per pixel, or is None. ``flat`` (K,) in [0, 1], or None,
is how much of a pixel is a photograph that carries its own shading: it is lit with one factor
for the whole primitive (from its facing direction) instead of per-pixel Lambert shading, which
would darken a photographed face twice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cuetrack.sim import textures
from cuetrack.sim.textures import ValueNoise


def _texels_per_pixel(footprint: np.ndarray, texels: int, metres: float) -> float:
    """Texture texels one pixel covers: ``footprint`` (K,) metres per pixel on the surface."""
    if footprint.size == 0:
        return 1.0
    return float(np.median(footprint)) * texels / float(metres)


def _c(colour: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    return np.asarray(colour, dtype=np.float32)


@dataclass
class Plain:
    """One colour with a faint noise so that surfaces are not perfectly flat."""

    colour: np.ndarray
    noise: ValueNoise
    variation: float = 0.08
    scale: float = 20.0  # noise cells per metre

    def albedo(self, prim, local, metric, footprint):
        n = self.noise.fbm(
            metric[:, 0] * self.scale + metric[:, 2] * 0.7 * self.scale,
            metric[:, 1] * self.scale,
            2,
        )
        shade = 1.0 + self.variation * (2 * n - 1)
        return _c(self.colour)[None, :] * shade[:, None], None, None


@dataclass
class Striped:
    """Stripes across local y (horizontal bands on an upright shape), with weave noise."""

    colour: np.ndarray
    colour2: np.ndarray
    period: float
    noise: ValueNoise
    axis: int = 1

    def albedo(self, prim, local, metric, footprint):
        colour = textures.stripes(metric[:, self.axis], self.period, self.colour, self.colour2)
        weave = 0.92 + 0.16 * self.noise.fbm(metric[:, 0] * 60, metric[:, 1] * 60, 2)
        return colour * weave[:, None], None, None


@dataclass
class Checked:
    """A 3-D checkerboard (works on any surface)."""

    colour: np.ndarray
    colour2: np.ndarray
    period: float
    noise: ValueNoise

    def albedo(self, prim, local, metric, footprint):
        colour = textures.checks(
            metric[:, 0], metric[:, 1], metric[:, 2], self.period, self.colour, self.colour2
        )
        weave = 0.92 + 0.16 * self.noise.fbm(metric[:, 0] * 60, metric[:, 1] * 60, 2)
        return colour * weave[:, None], None, None


@dataclass
class Mottled:
    """Two colours mixed by fractal noise (camouflage-like, heathered cloth, stone)."""

    colour: np.ndarray
    colour2: np.ndarray
    noise: ValueNoise
    scale: float = 8.0

    def albedo(self, prim, local, metric, footprint):
        w = self.noise.fbm(
            metric[:, 0] * self.scale + metric[:, 2] * self.scale, metric[:, 1] * self.scale, 2
        )
        return textures.mix(self.colour, self.colour2, np.clip(1.6 * (w - 0.2), 0, 1)), None, None


@dataclass
class Wooden:
    """Wood planks along local y."""

    colour: np.ndarray
    colour2: np.ndarray
    noise: ValueNoise

    def albedo(self, prim, local, metric, footprint):
        return (
            textures.wood(
                self.noise, metric[:, 0] + metric[:, 2], metric[:, 1], self.colour, self.colour2
            ),
            None,
            None,
        )


@dataclass
class Split:
    """``below`` where local y < ``at`` (unit coordinates), else ``above``: a short sleeve."""

    below: object
    above: object
    at: float
    label_below: int
    label_above: int

    def albedo(self, prim, local, metric, footprint):
        lower = local[:, 1] < self.at
        out = np.empty((local.shape[0], 3), dtype=np.float32)
        labels = np.where(lower, self.label_below, self.label_above).astype(np.uint8)
        for mask, material in ((lower, self.below), (~lower, self.above)):
            if np.any(mask):
                out[mask] = material.albedo(prim, local[mask], metric[mask], footprint[mask])[0]
        return out, labels, None


@dataclass
class Hair:
    """Hair: the base colour with fine strands (noise stretched along local y) and sheen."""

    colour: np.ndarray
    noise: ValueNoise

    def albedo(self, prim, local, metric, footprint):
        angle = np.arctan2(local[:, 0], local[:, 2]).astype(np.float32)
        strands = self.noise.fbm(angle * 40.0, local[:, 1] * 4.0, 3)
        shade = 0.65 + 0.6 * strands
        return _c(self.colour)[None, :] * shade[:, None], None, None


@dataclass
class Head:
    """A head: the face photograph on the front (orthographic along the facing direction, local
    +z), hair everywhere else. Labels face pixels ``face_label`` and the rest ``hair_label``.

    ``face_name`` picks the photograph (:func:`cuetrack.sim.textures.list_faces`). With
    ``blend`` the photo shows only inside its soft face oval and the person's own hair around
    it (so every identity can have any hair colour); without it, the whole photo as it is (the
    shipped scenarios' look).
    """

    hair: Hair
    face_label: int
    hair_label: int
    show_face: bool = True
    tint: np.ndarray | None = None  # (3,) BGR multipliers of the whole photo (the scenarios')
    face_name: str | None = None
    blend: bool = False
    # The photo's skin recoloured to this BGR colour (textures.recolour_face), eyes and teeth
    # kept; None: the photo's own skin.
    skin: tuple[float, float, float] | None = None

    def albedo(self, prim, local, metric, footprint):
        colour, _, _ = self.hair.albedo(prim, local, metric, footprint)
        labels = np.full(local.shape[0], self.hair_label, dtype=np.uint8)
        flat = np.zeros(local.shape[0], dtype=np.float32)
        if not self.show_face:
            return colour, labels, None
        _, mask = textures.face_texture(self.face_name)
        front = local[:, 2] > 0
        if np.any(front):
            h, w = mask.shape
            photo = textures.face_mip(
                _texels_per_pixel(footprint[front], w, 2 * prim.scale[0]), self.face_name, self.skin
            )
            # Local x is the image's right when the person faces the cameras, local y is up.
            col = (local[front, 0] + 1) * 0.5 * (w - 1)
            row = (1 - local[front, 1]) * 0.5 * (h - 1)
            face = textures.sample_bilinear(photo, col, row)
            if self.tint is not None:
                face = face * np.asarray(self.tint, dtype=np.float32)[None, :]
            # Fade the photo out towards the silhouette seen from the side, into the hair.
            fade = np.clip(local[front, 2] / 0.25, 0, 1)[:, None].astype(np.float32)
            if self.blend:
                alpha = textures.sample_bilinear(
                    textures.face_alpha(self.face_name)[..., None], col, row
                )
                fade = fade * alpha
            colour[front] = face * fade + colour[front] * (1 - fade)
            flat[front] = fade[:, 0]
            on_face = textures.sample_bilinear(mask[..., None], col, row)[:, 0] > 0.5
            labels[np.flatnonzero(front)[on_face]] = self.face_label
        return colour, labels, flat


@dataclass
class FacePicture:
    """A face photograph on a flat rectangle (a poster): local x, y in [-1, 1]."""

    face_name: str | None = None

    def albedo(self, prim, local, metric, footprint):
        photo, _ = textures.face_texture(self.face_name)
        h, w = photo.shape[:2]
        photo = textures.face_mip(
            _texels_per_pixel(footprint, w, 2 * prim.scale[0]), self.face_name
        )
        col = (local[:, 0] + 1) * 0.5 * (w - 1)
        row = (1 - local[:, 1]) * 0.5 * (h - 1)
        return textures.sample_bilinear(photo, col, row), None, np.ones(local.shape[0], np.float32)
