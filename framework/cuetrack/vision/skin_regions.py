"""Skin-coloured regions of interest for face detection (paper Sec. 6, steps 1-3).

A binary skin map is split into connected components ("region growing"), each component gets its
bounding box, boxes that intersect are merged until none do, and Viola-Jones runs only inside them.
"""

from __future__ import annotations

from typing import Protocol

import cv2
import numpy as np

from cuetrack.vision.faces import FaceBoxDetector, pad_boxes


class SkinMasker(Protocol):
    """What :func:`find_faces` needs of a skin model (``cuetrack.vision.skin_model.SkinModel``)."""

    def skin_mask(self, bgr: np.ndarray, threshold: float = 0.006) -> np.ndarray: ...


def _intersect(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(K, M) bool``: box ``a[i]`` and box ``b[j]`` share at least one pixel."""
    ax2, ay2 = a[:, 0] + a[:, 2], a[:, 1] + a[:, 3]
    bx2, by2 = b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    return (
        (a[:, None, 0] < bx2[None, :])
        & (b[None, :, 0] < ax2[:, None])
        & (a[:, None, 1] < by2[None, :])
        & (b[None, :, 1] < ay2[:, None])
    )


def merge_intersecting(boxes: np.ndarray) -> np.ndarray:
    """Replace boxes that intersect by their common bounding box, until no two intersect.

    Merging can make a box reach a third one it did not touch before, hence the repetition.

    Parameters
    ----------
    boxes : (K, 4) int ``x, y, w, h``

    Returns
    -------
    (M, 4) int32, pairwise disjoint, ordered by decreasing area.
    """
    boxes = np.asarray(boxes, dtype=np.int64).reshape(-1, 4)
    corners = np.column_stack([boxes[:, :2], boxes[:, :2] + boxes[:, 2:]])  # x1 y1 x2 y2
    while corners.shape[0] > 1:
        as_boxes = np.column_stack([corners[:, :2], corners[:, 2:] - corners[:, :2]])
        touch = _intersect(as_boxes, as_boxes)
        np.fill_diagonal(touch, False)
        if not touch.any():
            break
        # Merge every box with all the boxes it touches in one pass; repeat until stable.
        merged, used = [], np.zeros(corners.shape[0], dtype=bool)
        for i in range(corners.shape[0]):
            if used[i]:
                continue
            group = (touch[i] | (np.arange(corners.shape[0]) == i)) & ~used
            used |= group
            g = corners[group]
            merged.append([g[:, 0].min(), g[:, 1].min(), g[:, 2].max(), g[:, 3].max()])
        corners = np.asarray(merged, dtype=np.int64)
    out = np.column_stack([corners[:, :2], corners[:, 2:] - corners[:, :2]])
    out = out[np.argsort(-(out[:, 2] * out[:, 3]), kind="stable")]
    return out.astype(np.int32).reshape(-1, 4)


def skin_regions(
    skin_mask: np.ndarray, min_area: int = 100, pad: float = 0.1, open_size: int = 3
) -> np.ndarray:
    """Bounding boxes of the skin-coloured blobs of a binary skin map.

    Parameters
    ----------
    skin_mask : (H, W) bool (or uint8, non-zero = skin)
    min_area : int
        Components with fewer skin pixels (after the opening) are dropped: they cannot hold a face
        the detector would find.
    pad : float
        Each component's box grows by this fraction of its larger side before merging, so that
        pieces of one face split by eyes, glasses or a beard join up.
    open_size : int
        Side of the square structuring element of the morphological opening that removes isolated
        skin-coloured pixels first (0 or 1: no opening).

    Returns
    -------
    (K, 4) int32 ``x, y, w, h``, pairwise disjoint, clipped to the image, largest first.
    """
    mask = (np.asarray(skin_mask) != 0).astype(np.uint8)
    height, width = mask.shape[:2]
    if open_size > 1:
        kernel = np.ones((open_size, open_size), dtype=np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    stats = stats[1:]  # label 0 is the background
    keep = stats[:, cv2.CC_STAT_AREA] >= min_area
    boxes = stats[keep][
        :, [cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT]
    ]
    if boxes.shape[0] == 0:
        return np.zeros((0, 4), dtype=np.int32)
    return merge_intersecting(pad_boxes(boxes, pad, width, height))


def faces_in_skin(
    bgr: np.ndarray,
    skin_mask: np.ndarray,
    detector: FaceBoxDetector,
    min_area: int = 100,
    pad: float = 0.1,
) -> np.ndarray:
    """Viola-Jones faces inside the skin regions of ``skin_mask`` ((H, W) bool).

    Returns
    -------
    (K, 4) int32 face boxes ``x, y, w, h``.
    """
    return detector.detect(bgr, skin_regions(skin_mask, min_area=min_area, pad=pad))


def find_faces(
    bgr: np.ndarray,
    skin_model: SkinMasker | None,
    detector: FaceBoxDetector,
    threshold: float = 0.006,
    use_skin_roi: bool = True,
    min_area: int = 100,
    pad: float = 0.1,
) -> np.ndarray:
    """Faces in one image: Viola-Jones inside skin regions (or everywhere).

    Parameters
    ----------
    bgr : (H, W, 3) uint8 BGR
    skin_model : SkinModel or None
        Needed when ``use_skin_roi``.
    detector : FaceBoxDetector
    threshold : float
        Skin probability threshold of the skin map (paper: 0.006).
    use_skin_roi : bool
        Restrict detection to skin regions (paper Sec. 6); False searches the whole image.
    min_area, pad : see :func:`skin_regions`.

    Returns
    -------
    (K, 4) int32 face boxes ``x, y, w, h``.
    """
    if not use_skin_roi:
        return detector.detect(bgr)
    if skin_model is None:
        raise ValueError("find_faces: use_skin_roi needs a skin model")
    mask = skin_model.skin_mask(bgr, threshold=threshold)
    return faces_in_skin(bgr, mask, detector, min_area=min_area, pad=pad)
