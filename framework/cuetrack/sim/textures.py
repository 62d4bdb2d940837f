"""Procedural textures (value noise, tiles, stripes, wood) and the face photograph.

Every texture is a pure function of surface coordinates and a noise table drawn once from the
scene's seed, so a scene renders the same bytes every time.
"""

from __future__ import annotations

import importlib.resources
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

#: Noise lattice side: coordinates wrap every NOISE_SIZE units.
NOISE_SIZE = 256
_MASK = NOISE_SIZE - 1

#: Face photograph (prepared crop of NASA's public-domain astronaut portrait), see assets/NOTICE.
FACE_ASSET = "face.png"
# Crop of astronaut.png (x0, x1, y0, y1) used for the asset: hair, forehead to chin, cheek to cheek.
FACE_CROP = (170, 280, 50, 182)


class ValueNoise:
    """Smooth 2-D value noise in [0, 1] from a random lattice.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws the lattice once.
    """

    def __init__(self, rng: np.random.Generator) -> None:
        self.table = rng.random((NOISE_SIZE, NOISE_SIZE), dtype=np.float32)

    def __call__(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Noise at lattice coordinates ``u, v`` (any equal shapes, float) -> same shape float32."""
        u = np.asarray(u, dtype=np.float32)
        v = np.asarray(v, dtype=np.float32)
        iu = np.floor(u)
        iv = np.floor(v)
        fu = u - iu
        fv = v - iv
        # Smoothstep weights: C1 across lattice cells, no visible grid.
        fu = fu * fu * (3 - 2 * fu)
        fv = fv * fv * (3 - 2 * fv)
        # NOISE_SIZE is a power of two: wrap with a bit mask (also right for negative cells).
        i0 = iu.astype(np.int32) & _MASK
        j0 = iv.astype(np.int32) & _MASK
        i1 = (i0 + 1) & _MASK
        j1 = (j0 + 1) & _MASK
        t = self.table
        top = t[j0, i0] * (1 - fu) + t[j0, i1] * fu
        bottom = t[j1, i0] * (1 - fu) + t[j1, i1] * fu
        return top * (1 - fv) + bottom * fv

    def fbm(self, u: np.ndarray, v: np.ndarray, octaves: int = 3) -> np.ndarray:
        """Fractal sum of ``octaves`` noise layers, in [0, 1]."""
        total = np.zeros(np.shape(u), dtype=np.float32)
        amplitude, norm = 1.0, 0.0
        u = np.asarray(u, dtype=np.float32)
        v = np.asarray(v, dtype=np.float32)
        for k in range(octaves):
            # Offsets decorrelate octaves that would otherwise share lattice points.
            total += amplitude * self(u * (2**k) + 17.3 * k, v * (2**k) + 5.1 * k)
            norm += amplitude
            amplitude *= 0.5
        return total / norm

    def cell(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """A random value in [0, 1) per integer cell ``(i, j)`` (tile-to-tile variation)."""
        return self.table[
            np.asarray(j).astype(np.int32) & _MASK, np.asarray(i).astype(np.int32) & _MASK
        ]


def mix(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``a (3,)`` and ``b (3,)`` colours mixed by weights ``w (K,)`` -> ``(K, 3)`` float32."""
    a = np.asarray(a, dtype=np.float32)
    b = np.asarray(b, dtype=np.float32)
    w = np.asarray(w, dtype=np.float32)[:, None]
    return a * (1 - w) + b * w


def tiles(
    noise: ValueNoise, u: np.ndarray, v: np.ndarray, base: np.ndarray, size: float = 0.5
) -> np.ndarray:
    """Square floor tiles of ``size`` metres with dark grout and per-tile shade, ``(K, 3)``."""
    su, sv = u / size, v / size
    iu, iv = np.floor(su), np.floor(sv)
    fu, fv = su - iu, sv - iv
    grout_w = 0.012 / size
    grout = (np.minimum(fu, 1 - fu) < grout_w) | (np.minimum(fv, 1 - fv) < grout_w)
    shade = 0.85 + 0.25 * noise.cell(iu + 31, iv + 7)
    speckle = 0.9 + 0.2 * noise.fbm(u * 25, v * 25, 2)
    colour = np.asarray(base, dtype=np.float32)[None, :] * (shade * speckle)[:, None]
    colour[grout] = np.asarray(base, dtype=np.float32) * 0.45
    return colour


def wood(
    noise: ValueNoise,
    u: np.ndarray,
    v: np.ndarray,
    light: np.ndarray,
    dark: np.ndarray,
    plank: float = 0.16,
) -> np.ndarray:
    """Wooden planks ``plank`` metres wide running along ``v``: rings and grain, ``(K, 3)``."""
    row = np.floor(u / plank)
    offset = noise.cell(row, row + 3) * 9.0
    grain = noise.fbm((u / plank) * 2.0, (v + offset) * 1.5, 3)
    rings = 0.5 + 0.5 * np.sin((grain * 12.0 + u * 40.0).astype(np.float32))
    colour = mix(light, dark, 0.6 * rings + 0.25 * noise.cell(row, 11))  # type: ignore[arg-type]
    seam = np.minimum(u / plank - row, 1 - (u / plank - row)) < 0.03
    colour[seam] *= 0.55
    return colour


def stripes(
    u: np.ndarray, period: float, a: np.ndarray, b: np.ndarray, duty: float = 0.5
) -> np.ndarray:
    """Stripes across ``u`` with ``period`` metres, colours ``a`` then ``b``, ``(K, 3)``."""
    phase = np.mod(u / period, 1.0)
    return np.where((phase < duty)[:, None], np.asarray(a, np.float32), np.asarray(b, np.float32))


def checks(
    u: np.ndarray, v: np.ndarray, w: np.ndarray, period: float, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """3-D checkerboard (any surface) with squares ``period / 2`` metres, ``(K, 3)``."""
    half = period / 2
    parity = (np.floor(u / half) + np.floor(v / half) + np.floor(w / half)) % 2
    return np.where((parity > 0)[:, None], np.asarray(b, np.float32), np.asarray(a, np.float32))


def sample_bilinear(image: np.ndarray, col: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Bilinear lookup of ``image`` (H, W, C) float32 at fractional ``col, row`` (K,) -> (K, C)."""
    h, w = image.shape[:2]
    col = np.clip(col, 0, w - 1.001)
    row = np.clip(row, 0, h - 1.001)
    c0 = col.astype(np.int64)
    r0 = row.astype(np.int64)
    fc = (col - c0).astype(np.float32)[:, None]
    fr = (row - r0).astype(np.float32)[:, None]
    top = image[r0, c0] * (1 - fc) + image[r0, c0 + 1] * fc
    bottom = image[r0 + 1, c0] * (1 - fc) + image[r0 + 1, c0 + 1] * fc
    return top * (1 - fr) + bottom * fr


def _asset_path(name: str) -> Path:
    return Path(str(importlib.resources.files("cuetrack.sim").joinpath("assets", name)))


#: The default face (``face.png``); the others are ``face_<name>.png`` (see assets/NOTICE.txt).
DEFAULT_FACE = "face"


def list_faces() -> list[str]:
    """Names of the face photographs in the assets: ``face`` (the default) and the others."""
    folder = importlib.resources.files("cuetrack.sim").joinpath("assets")
    files = [p.name for p in folder.iterdir()]
    others = sorted(f[len("face_") : -len(".png")] for f in files if f.startswith("face_"))
    return [DEFAULT_FACE, *(n for n in others if f"face_{n}.png" in files)]


def _face_file(name: str | None) -> str:
    if name is None or name == DEFAULT_FACE:
        return FACE_ASSET
    return f"face_{name}.png"


@lru_cache(maxsize=32)
def face_texture(name: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A face photograph as ``(H, W, 3) float32`` BGR in [0, 1] and its face mask ``(H, W)``.

    ``name``: one of :func:`list_faces` (None: the default). Every face asset has the layout of
    the default one (hair above, the face oval from 19 % of the height to the chin at the bottom
    edge, cheek to cheek 80 % of the width), so one mask formula serves them all.

    The mask is 1 on the face (skin, eyes, mouth) and 0 on hair, from the photo's colours: the
    label image calls the first ``FACE``, the second ``HAIR``.
    """
    path = _asset_path(_face_file(name))
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:  # pragma: no cover - a broken installation
        raise FileNotFoundError(f"face texture missing: {path}")
    texture = image.astype(np.float32) / 255.0
    h, w = image.shape[:2]
    rows, cols = np.mgrid[0:h, 0:w]
    # The face is the central oval below the hairline (about 30 % from the top of the crop).
    u = (cols - (w - 1) / 2) / (0.40 * w)
    v = (rows - 0.60 * (h - 1)) / (0.41 * h)
    mask = (u * u + v * v <= 1.0).astype(np.float32)
    return texture, mask


# Prefiltered copies of the face photo: MIP_STEP apart in scale, at most MIP_LEVELS.
MIP_STEP = 2**0.5
MIP_LEVELS = 10


@lru_cache(maxsize=32)
def face_alpha(name: str | None = None) -> np.ndarray:
    """``(H, W) float32`` soft face oval of a photo: 1 inside, 0 on its hair and background."""
    _, mask = face_texture(name)
    h, w = mask.shape
    # Slightly larger than the label mask (the forehead up to the hairline), with a soft edge.
    grown = cv2.dilate(mask, np.ones((max(3, h // 12),) * 2, np.uint8))
    return cv2.GaussianBlur(grown, (0, 0), max(1.0, h / 40.0)).astype(np.float32)


def _cheeks(image: np.ndarray) -> np.ndarray:
    """``(K, C)`` pixels of the cheeks and nose of a face asset (every asset has one layout)."""
    h, w = image.shape[:2]
    return image[int(0.55 * h) : int(0.75 * h), int(0.3 * w) : int(0.7 * w)].reshape(
        -1, image.shape[2]
    )


def _soft_boxes(h: int, w: int, boxes: tuple[tuple[float, float, float, float], ...]) -> np.ndarray:
    """``(H, W) float32``: 1 inside any of ``boxes`` (rows y0-y1, columns x0-x1 as fractions of
    the image), falling to 0 over 4 % of the image outside them."""
    y = np.arange(h, dtype=np.float32)[:, None] / (h - 1)
    x = np.arange(w, dtype=np.float32)[None, :] / (w - 1)
    out = np.zeros((h, w), np.float32)
    for y0, y1, x0, x1 in boxes:
        fy = np.clip(np.minimum(y - y0, y1 - y) / 0.04 + 0.5, 0, 1)
        fx = np.clip(np.minimum(x - x0, x1 - x) / 0.04 + 0.5, 0, 1)
        out = np.maximum(out, fy * fx)
    return out


#: Where a face asset's eyes and mouth are (rows y0-y1, columns x0-x1 as fractions): every asset
#: is cropped around its Haar face box alike (:mod:`cuetrack.sim.face_assets`), which puts the
#: eyes at about 40 % and the mouth at about 70 % of the height.
EYES_AND_MOUTH = ((0.30, 0.52, 0.12, 0.88), (0.62, 0.86, 0.22, 0.78))


@lru_cache(maxsize=32)
def face_skin_weight(name: str | None = None) -> np.ndarray:
    """``(H, W) float32`` soft skin mask of a face photo, from the photo's own colours.

    1 where a pixel's hue and saturation are those of the photo's cheeks (a hue-saturation
    distance, so shading does not matter), falling off smoothly outside them: eye whites,
    teeth, highlights (unsaturated) and the hair beside the face (outside the face oval) get
    low weights. Pixels too dark to have a hue (pupils, nostrils) get 0.
    """
    photo, _ = face_texture(name)
    hsv = cv2.cvtColor(photo, cv2.COLOR_BGR2HSV)  # float32 input: hue in degrees, S and V 0-1
    cheeks = _cheeks(hsv)
    hue0, sat0 = float(np.median(cheeks[:, 0])), float(np.median(cheeks[:, 1]))
    d_hue = (hsv[..., 0] - hue0 + 180.0) % 360.0 - 180.0
    # Spreads from the cheeks' own spread (1.5 median absolute deviations), with floors so a
    # very even photo does not make the mask a knife edge.
    hue_spread = max(8.0, 1.5 * float(np.median(np.abs((cheeks[:, 0] - hue0 + 180) % 360 - 180))))
    sat_spread = max(0.06, 1.5 * float(np.median(np.abs(cheeks[:, 1] - sat0))))
    d2 = (d_hue / hue_spread) ** 2 + ((hsv[..., 1] - sat0) / sat_spread) ** 2
    weight = np.exp(-0.25 * np.maximum(0.0, d2 - 1.0))
    weight *= np.clip((hsv[..., 2] - 0.08) / 0.1, 0.0, 1.0)
    weight *= face_alpha(name) > 0.5
    return cv2.GaussianBlur(weight.astype(np.float32), (0, 0), 0.8)


@lru_cache(maxsize=16)
def recolour_face(name: str | None, skin: tuple[float, float, float]) -> np.ndarray:
    """The face photo ``name`` with its skin in the colour ``skin`` (BGR in [0, 1]): (H, W, 3).

    Only the skin changes colour. In CIE Lab, every pixel's lightness is moved so that the
    skin's mean (over :func:`face_skin_weight`) becomes the target's, its deviation from that
    mean scaled by ``k = (L_target + 16) / (L_skin + 16)``, and the skin pixels' chroma (a, b)
    gets the target's mean, its deviations scaled by ``k`` too: what a change of albedo under
    the same light does to Lab values, which are cube roots of linear light. Shading, wrinkles,
    brows and pupils keep their place relative to the skin. Eye whites and
    teeth (unsaturated pixels brighter than the skin, where the eyes and mouth are) keep their
    own lightness when the skin darkens: multiplying the whole photo by the skin colour instead
    dims them with it and the face loses its eye and mouth contrast.
    """
    photo, _ = face_texture(name)
    weight = face_skin_weight(name)
    lab = cv2.cvtColor(photo, cv2.COLOR_BGR2Lab)  # float32: L 0-100, a and b about -128..127
    target = cv2.cvtColor(np.asarray(skin, np.float32).reshape(1, 1, 3), cv2.COLOR_BGR2Lab)[0, 0]
    total = float(weight.sum())
    mean = (lab * weight[..., None]).reshape(-1, 3).sum(axis=0) / total
    std = np.sqrt((((lab - mean) ** 2) * weight[..., None]).reshape(-1, 3).sum(axis=0) / total)
    light = lab[..., 0]
    k = (float(target[0]) + 16.0) / (float(mean[0]) + 16.0)
    moved = target[0] + (light - mean[0]) * k
    brighter = np.clip((light - mean[0]) / max(float(std[0]), 1.0), 0.0, 1.0)
    h, w = light.shape
    keep = (1.0 - weight) * brighter * _soft_boxes(h, w, EYES_AND_MOUTH)
    out = np.empty_like(lab)
    out[..., 0] = np.clip(moved + keep * np.maximum(0.0, light - moved), 0.0, 100.0)
    chroma = target[1:] + (lab[..., 1:] - mean[1:]) * k
    out[..., 1:] = lab[..., 1:] + weight[..., None] * (chroma - lab[..., 1:])
    return np.clip(cv2.cvtColor(out, cv2.COLOR_Lab2BGR), 0.0, 1.0).astype(np.float32)


@lru_cache(maxsize=16)
def _face_pyramid(
    name: str | None = None, skin: tuple[float, float, float] | None = None
) -> tuple[np.ndarray, ...]:
    photo = face_texture(name)[0] if skin is None else recolour_face(name, skin)
    h, w = photo.shape[:2]
    levels = [photo]
    for k in range(1, MIP_LEVELS):
        scale = MIP_STEP ** (-k)
        small = cv2.resize(
            photo,
            (max(2, round(w * scale)), max(2, round(h * scale))),
            interpolation=cv2.INTER_AREA,
        )
        # Back to full size so that lookups use the same coordinates at every level.
        levels.append(cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR))
    return tuple(levels)


def face_mip(
    texels_per_pixel: float,
    name: str | None = None,
    skin: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """The face photo prefiltered for ``texels_per_pixel`` (>= 1 means minification), (H, W, 3).

    ``skin``: the photo recoloured to this skin colour (:func:`recolour_face`); None: as it is.
    """
    pyramid = _face_pyramid(name, skin)
    if not texels_per_pixel > 1.0:
        return pyramid[0]
    level = int(round(np.log(texels_per_pixel) / np.log(MIP_STEP)))
    return pyramid[min(max(level, 0), len(pyramid) - 1)]


def make_face_asset(astronaut: str | Path, target: str | Path) -> np.ndarray:
    """Recreate ``assets/face.png`` from scikit-image's ``astronaut.png`` (NASA, public domain).

    Crops :data:`FACE_CROP` (hair, forehead to chin, cheek to cheek) and paints the photo's
    light-grey studio background, which would otherwise show on the sides of the head, with the
    neighbouring hair or skin colour. Returns the written ``(H, W, 3) uint8`` image.
    """
    image = cv2.imread(str(astronaut), cv2.IMREAD_COLOR)
    if image is None:
        raise FileNotFoundError(str(astronaut))
    x0, x1, y0, y1 = FACE_CROP
    crop = image[y0:y1, x0:x1].copy()
    hsv = cv2.cvtColor(crop, cv2.COLOR_BGR2HSV)
    background = (hsv[..., 1] < 40) & (hsv[..., 2] > 150)
    # Keep background only where it touches the crop border (not the highlights on skin/teeth).
    n, labels = cv2.connectedComponents(background.astype(np.uint8), connectivity=4)
    border = set(np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])))
    fill = np.isin(labels, [b for b in border if b != 0]) & background
    # Hair colour beside the face down to the jaw, darker skin below (the jaw's shadowed side);
    # softened so the fill has no hard edge against the photo.
    h = crop.shape[0]
    hair = np.median(crop[: h // 8].reshape(-1, 3), axis=0)
    skin = np.median(
        crop[h // 2 : h // 2 + h // 8, crop.shape[1] // 3 : 2 * crop.shape[1] // 3].reshape(-1, 3),
        axis=0,
    )
    rows = np.arange(h)[:, None, None]
    colour = np.where(rows < int(0.8 * h), hair * 0.8, skin * 0.7)
    filled = np.where(fill[..., None], colour, crop).astype(np.uint8)
    smooth = cv2.GaussianBlur(filled, (0, 0), 2.0)
    near = cv2.dilate(fill.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    painted = np.where(near[..., None], smooth, filled).astype(np.uint8)
    cv2.imwrite(str(target), painted, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return painted
