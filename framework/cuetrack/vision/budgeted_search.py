"""Face search that fits a frame: a pixel budget per frame, and the other cameras along epipolar lines.

Viola-Jones over a whole 640 x 480 image costs tens of milliseconds, most of it on the smallest
faces, and the faces of a person a few metres away are 30-50 pixels wide: searching a reduced
copy loses them. So the search keeps the full resolution and bounds the area instead:

- **One primary camera per frame** (in turn, by frame index) is searched in its regions (the
  skin regions, or the whole image where the skin search finds nothing), cut into tiles
  (:func:`tiles`: ``search_tile_px`` squares overlapping by ``search_overlap_px``, so that every
  face up to that size lies whole in one tile) plus one coarse item per region for larger faces
  (the region reduced until the overlap is the cascade's base size). When the items cost more
  than ``search_budget_px`` pixels (counted at the size searched), one frame searches as many as
  the budget allows and the next frame goes on from there (:class:`Rotation`): the whole region
  is covered within a few frames instead of all of it in each.
- **Every other camera is searched only where a face of the primary one can be**
  (:func:`epipolar_window`): along the epipolar segment of each primary box's point between the
  nearest and farthest depth at which its metric width is plausible, for faces of about the
  width that depth gives, with the window reduced so that the smallest of them is near the
  cascade's base size. A face found in the primary camera is matched in the same frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cuetrack.geometry.rig import Rig
from cuetrack.vision.face_search_config import FaceSearchConfig
from cuetrack.vision.faces import FaceBoxDetector, merge_duplicates

#: The default frontal cascade's window side (pixels): its smallest face.
CASCADE_BASE_PX = 24
#: A face in another camera is searched from SIZE_RANGE[0] to SIZE_RANGE[1] times the width the
#: primary box implies there (box widths of one face jitter by about 10 %; the depths of the
#: segment's ends differ).
SIZE_RANGE = (0.6, 1.6)
#: The window is reduced so that the face expected in it is about this wide (pixels): smaller is
#: faster and less precise (the baseline's ``near_face_px``: 56 gave the most precise boxes).
EXPECTED_FACE_PX = 56
#: Depths sampled along the epipolar segment (its projection bends with lens distortion).
SEGMENT_SAMPLES = 9


@dataclass(frozen=True)
class SearchItem:
    """One rectangle of an image to search, at a scale, for faces in a size range (pixels).

    ``x, y, w, h`` in full-image pixels; ``scale`` (<= 1) the reduction before the cascade runs;
    ``min_side, max_side`` the face sizes in full-image pixels (``max_side = 0``: no limit).
    """

    x: int
    y: int
    w: int
    h: int
    scale: float
    min_side: int
    max_side: int

    @property
    def cost(self) -> float:
        """Pixels the cascade sees (its cost grows with them)."""
        return self.w * self.h * self.scale**2


def tiles(rect: np.ndarray, tile: int, overlap: int) -> list[tuple[int, int, int, int]]:
    """Cut ``rect`` ``(x, y, w, h)`` into tiles of side ``tile + overlap`` stepping by ``tile``.

    A face up to ``overlap`` pixels wide lies whole in at least one tile. A rectangle no larger
    than ``tile + overlap`` is one tile.
    """
    x, y, w, h = (int(v) for v in rect)
    side = tile + overlap
    out = []
    ys = [y] if h <= side else list(range(y, y + h - overlap, tile))
    xs = [x] if w <= side else list(range(x, x + w - overlap, tile))
    for y0 in ys:
        for x0 in xs:
            out.append((x0, y0, min(side, x + w - x0), min(side, y + h - y0)))
    return out


def region_items(
    rects: np.ndarray, config: FaceSearchConfig, image_scale: float = 1.0
) -> list[SearchItem]:
    """The search items of regions ``(R, 4)``: tiles for faces up to the overlap, and one
    reduced item per region larger than a tile for the faces larger than that.

    ``image_scale`` (<= 1) is the size the image is searched at (``max_detect_width``); tile
    sides and face sizes are in pixels of that size, as the detector's ``min_size``.
    """
    s0 = float(image_scale)
    tile, overlap = (
        int(round(config.search_tile_px / s0)),
        int(round(config.search_overlap_px / s0)),
    )
    min_side = int(np.ceil(max(int(config.min_size), 1) / s0))
    max_side = int(np.floor(int(config.max_size) / s0))
    items: list[SearchItem] = []
    for rect in np.asarray(rects, dtype=np.int64).reshape(-1, 4):
        cut = tiles(rect, tile, overlap)
        if len(cut) == 1:
            items.append(SearchItem(*cut[0], s0, min_side, max_side))
            continue
        items += [SearchItem(*t, s0, min_side, overlap) for t in cut]
        scale = min(s0, CASCADE_BASE_PX / overlap)
        x, y, w, h = (int(v) for v in rect)
        items.append(SearchItem(x, y, w, h, scale, overlap, max_side))
    return items


def search_items(
    detector: FaceBoxDetector, image: np.ndarray, items: list[SearchItem]
) -> np.ndarray:
    """``(K, 4) int32`` faces of the items in one image (as the detector reads it: grey or
    BGR), duplicates merged, largest first."""
    found = []
    for it in items:
        crop = image[it.y : it.y + it.h, it.x : it.x + it.w]
        if it.scale < 1.0:
            crop = cv2.resize(crop, None, fx=it.scale, fy=it.scale, interpolation=cv2.INTER_AREA)
        min_side = max(CASCADE_BASE_PX, int(np.floor(it.min_side * it.scale)))
        max_side = int(np.ceil(it.max_side * it.scale)) if it.max_side > 0 else 0
        if max_side and max_side < min_side:
            continue
        hits = detector.detect(crop, min_size=min_side, max_size=max_side)
        if hits.shape[0]:
            boxes = np.round(hits / it.scale).astype(np.int32)
            boxes[:, :2] += np.array([it.x, it.y], dtype=np.int32)
            found.append(boxes)
    if not found:
        return np.zeros((0, 4), np.int32)
    return merge_duplicates(np.concatenate(found))


class Rotation:
    """Which items of a region list a frame searches: all of them within the budget, else the
    next run of items from where the previous frame stopped (at least one item per frame)."""

    def __init__(self) -> None:
        self._next: dict[object, int] = {}

    def reset(self) -> None:
        self._next.clear()

    def take(self, key: object, items: list[SearchItem], budget: float) -> list[SearchItem]:
        if budget <= 0 or sum(it.cost for it in items) <= budget:
            return items
        start = self._next.get(key, 0) % len(items)
        chosen: list[SearchItem] = []
        spent, i = 0.0, start
        while len(chosen) < len(items) and (not chosen or spent + items[i].cost <= budget):
            chosen.append(items[i])
            spent += items[i].cost
            i = (i + 1) % len(items)
        self._next[key] = i
        return chosen


def epipolar_window(
    rig: Rig, src: int, box: np.ndarray, dst: int, config: FaceSearchConfig, shape: tuple
) -> SearchItem | None:
    """Where in camera ``dst`` the face of ``box`` ``(4,)`` of camera ``src`` can be (or None).

    The box's point (:func:`~cuetrack.vision.face_search.eye_points`) is moved along its ray
    between the depths at which the box's metric width lies within ``min/max_face_width`` and
    ``min/max_depth``; the window holds the projections into ``dst`` padded by the largest
    expected face and the matching's reprojection tolerance, searched for faces of
    :data:`SIZE_RANGE` times the width each depth gives there, reduced so that the expected face
    is about :data:`EXPECTED_FACE_PX` wide. ``shape`` is ``dst``'s image shape.
    """
    from cuetrack.vision.face_search import eye_points, normalised_widths

    box = np.asarray(box, dtype=np.float64).reshape(1, 4)
    angular = float(normalised_widths(rig.cameras[src], box)[0])  # w / f
    if not angular > 0:
        return None
    near = max(config.min_depth, config.min_face_width / angular)
    far = min(config.max_depth, config.max_face_width / angular)
    if near > far:
        return None
    depths = np.geomspace(near, far, SEGMENT_SAMPLES)
    ray = rig.cameras[src].undistort_pixels(eye_points(box, config.eye_height))[0]  # (2,)
    in_src = np.column_stack([np.outer(depths, ray), depths])  # (S, 3) camera coordinates
    points = (in_src - rig.T[src]) @ rig.R[src]  # reference frame: R^T (x - T)
    depth_dst = rig.to_camera(points, dst)[:, 2]
    ahead = depth_dst > 0
    if not np.any(ahead):
        return None
    centres = rig.project(points[ahead])[0][dst]  # (S', 2)
    widths = angular * depths[ahead] * rig.cameras[dst].focal / depth_dst[ahead]
    w_min, w_max = float(widths.min()), float(widths.max())
    pad = (SIZE_RANGE[1] / 2 + config.max_reprojection_error) * w_max
    height, width = shape[:2]
    x0 = int(max(0, np.floor(centres[:, 0].min() - pad)))
    y0 = int(max(0, np.floor(centres[:, 1].min() - pad)))
    x1 = int(min(width, np.ceil(centres[:, 0].max() + pad) + 1))
    y1 = int(min(height, np.ceil(centres[:, 1].max() + pad) + 1))
    min_side = max(int(config.min_size), int(np.floor(SIZE_RANGE[0] * w_min)))
    if x1 - x0 < min_side or y1 - y0 < min_side:
        return None
    max_side = int(np.ceil(SIZE_RANGE[1] * w_max))
    scale = min(1.0, EXPECTED_FACE_PX / float(np.median(widths)))
    return SearchItem(x0, y0, x1 - x0, y1 - y0, scale, min_side, max_side)


def primary_camera(index: int, available: list[bool]) -> int | None:
    """The camera searched in full on frame ``index``: in turn over the cameras with an image."""
    cams = [c for c, ok in enumerate(available) if ok]
    return cams[index % len(cams)] if cams else None
