"""Viola-Jones face detection (OpenCV's Haar cascade), optionally restricted to regions of interest.

The paper (Sec. 6) runs the detector only inside skin-coloured regions: that is faster and drops
detections on non-skin texture (a chessboard, a grey face on a poster). :meth:`FaceDetector.detect`
takes those regions as boxes and maps its detections back to full-image coordinates.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.vision.face_search_config import FaceSearchConfig

NO_CASCADE_HINT = (
    "opencv-python-headless 5.x has no Haar cascades (no cv2.CascadeClassifier, no cascade files); "
    "install opencv-python-headless<5"
)

# Detections from overlapping regions of interest are the same face when they overlap this much.
DUPLICATE_IOU = 0.4


def _empty_boxes() -> np.ndarray:
    return np.zeros((0, 4), dtype=np.int32)


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersection over union of every box in ``a`` with every box in ``b``.

    Parameters
    ----------
    a : (K, 4) int or float, ``x, y, w, h``
    b : (M, 4) int or float, ``x, y, w, h``

    Returns
    -------
    (K, M) float64
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    x1 = np.maximum(a[:, None, 0], b[None, :, 0])
    y1 = np.maximum(a[:, None, 1], b[None, :, 1])
    x2 = np.minimum(a[:, None, 0] + a[:, None, 2], b[None, :, 0] + b[None, :, 2])
    y2 = np.minimum(a[:, None, 1] + a[:, None, 3], b[None, :, 1] + b[None, :, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    union = (a[:, None, 2] * a[:, None, 3]) + (b[None, :, 2] * b[None, :, 3]) - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(union > 0, inter / union, 0.0)


def merge_duplicates(boxes: np.ndarray, iou: float = DUPLICATE_IOU) -> np.ndarray:
    """Average boxes that overlap by more than ``iou`` (transitively) into one.

    Parameters
    ----------
    boxes : (K, 4) int, ``x, y, w, h``

    Returns
    -------
    (M, 4) int32, M <= K, ordered by decreasing area.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if boxes.shape[0] <= 1:
        return np.round(boxes).astype(np.int32)
    overlap = box_iou(boxes, boxes) > iou
    # Connected components of the overlap graph (a handful of boxes: a loop is fine here).
    label = np.full(boxes.shape[0], -1)
    for start in range(boxes.shape[0]):
        if label[start] >= 0:
            continue
        stack = [start]
        label[start] = start
        while stack:
            i = stack.pop()
            for j in np.flatnonzero(overlap[i] & (label < 0)):
                label[j] = start
                stack.append(int(j))
    merged = np.array([boxes[label == g].mean(axis=0) for g in np.unique(label)])
    merged = merged[np.argsort(-(merged[:, 2] * merged[:, 3]), kind="stable")]
    return np.round(merged).astype(np.int32)


def pad_boxes(boxes: np.ndarray, pad: float, width: int, height: int) -> np.ndarray:
    """Grow boxes by ``pad`` times their larger side on every side, clipped to the image.

    Parameters
    ----------
    boxes : (K, 4) int, ``x, y, w, h``
    pad : float
        Fraction of ``max(w, h)`` added on each side.
    width, height : int
        Image size.

    Returns
    -------
    (K, 4) int32
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    margin = np.ceil(pad * np.maximum(boxes[:, 2], boxes[:, 3]))
    x1 = np.clip(boxes[:, 0] - margin, 0, width)
    y1 = np.clip(boxes[:, 1] - margin, 0, height)
    x2 = np.clip(boxes[:, 0] + boxes[:, 2] + margin, 0, width)
    y2 = np.clip(boxes[:, 1] + boxes[:, 3] + margin, 0, height)
    return np.column_stack([x1, y1, x2 - x1, y2 - y1]).astype(np.int32)


def _load_cascade(cascade: str) -> cv2.CascadeClassifier:
    if not hasattr(cv2, "CascadeClassifier"):
        raise ConfigError(f"cannot load face cascade '{cascade}': {NO_CASCADE_HINT}")
    path = Path(cascade)
    if not path.is_file():
        data_dir = getattr(getattr(cv2, "data", None), "haarcascades", None)
        if data_dir is not None and (Path(data_dir) / cascade).is_file():
            path = Path(data_dir) / cascade
        else:
            raise ConfigError(
                f"face cascade '{cascade}' not found (neither a file nor in cv2.data.haarcascades); "
                f"{NO_CASCADE_HINT}"
            )
    classifier = cv2.CascadeClassifier(str(path))
    if classifier.empty():
        raise ConfigError(f"face cascade '{path}' could not be read as a Haar cascade")
    return classifier


def search_reduced(
    image: np.ndarray, scale: float, find: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """``find`` on ``image`` reduced by ``scale`` (<= 1), its ``(K, 4)`` boxes back in ``image`` pixels.

    The cascade's cost grows with the pixels searched; a face tens of pixels wide is found as
    well at the reduced size. ``scale >= 1`` searches ``image`` itself.
    """
    if scale >= 1.0:
        return find(image)
    small = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    return np.round(find(small) / scale).astype(np.int32).reshape(-1, 4)


class FaceBoxDetector(Protocol):
    """What the face searches need of a detector (:class:`FaceDetector`, ``MtcnnDetector``)."""

    min_size: int
    roi_pad: float
    #: The detector reads colour: callers that crop images hand it the BGR image, not the grey.
    wants_colour: bool

    def detect(
        self,
        bgr: np.ndarray,
        rois: np.ndarray | None = None,
        min_size: int | None = None,
        max_size: int | None = None,
    ) -> np.ndarray:
        """``(K, 4) int32`` Haar-convention boxes ``x, y, w, h``, largest first."""
        ...


def detect_in_regions(
    image: np.ndarray,
    rois: np.ndarray | None,
    roi_pad: float,
    find: Callable[[np.ndarray], np.ndarray],
) -> np.ndarray:
    """``find`` on the whole ``image`` or on each padded region of interest, merged.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array, the detector's input
    rois : (R, 4) int ``x, y, w, h``, optional
        None searches the whole image, an empty array finds nothing.
    roi_pad : float
        Each region grows by this fraction of its larger side (:func:`pad_boxes`).
    find : callable
        ``(h, w[, 3]) array -> (K, 4) int32`` boxes in the pixels of its input.

    Returns
    -------
    (K, 4) int32 ``x, y, w, h`` in full-image pixels, largest first, duplicates merged.
    """
    if rois is None:
        boxes = find(image)
    else:
        height, width = image.shape[:2]
        padded = pad_boxes(np.asarray(rois).reshape(-1, 4), roi_pad, width, height)
        found = []
        for x, y, w, h in padded:  # one detector run per region (a few per image)
            hits = find(image[y : y + h, x : x + w])
            found.append(hits + np.array([x, y, 0, 0], dtype=np.int32))
        boxes = np.concatenate(found) if found else _empty_boxes()
    return merge_duplicates(boxes)


class FaceDetector:
    """OpenCV's Viola-Jones (Haar cascade) frontal-face detector (``detector: haar``).

    Parameters
    ----------
    config : FaceSearchConfig, optional
        Its detector fields (``cascade``, ``scale_factor``, ``min_neighbors``, ``min_size``,
        ``max_size``, ``equalise``, ``roi_pad``; their defaults and meaning live there); default
        ``FaceSearchConfig()``.

    Raises
    ------
    ConfigError
        When this OpenCV has no ``CascadeClassifier`` or the cascade file is missing (5.x wheels).
    """

    wants_colour = False

    def __init__(self, config: FaceSearchConfig | None = None) -> None:
        config = FaceSearchConfig() if config is None else config
        if config.scale_factor <= 1.0:
            raise ConfigError(f"face detector scale_factor must be > 1, got {config.scale_factor}")
        self.cascade_name = config.cascade
        self.scale_factor = float(config.scale_factor)
        self.min_neighbors = int(config.min_neighbors)
        self.min_size = int(config.min_size)
        self.max_size = int(config.max_size)
        self.equalise = bool(config.equalise)
        self.roi_pad = float(config.roi_pad)
        self._classifier = _load_cascade(config.cascade)

    @staticmethod
    def grey(bgr: np.ndarray) -> np.ndarray:
        """The detector's input: ``(H, W) uint8`` grey."""
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY) if bgr.ndim == 3 else bgr

    def _detect_grey(
        self, grey: np.ndarray, min_size: int | None = None, max_size: int | None = None
    ) -> np.ndarray:
        h, w = grey.shape[:2]
        min_side = self.min_size if min_size is None else int(min_size)
        max_side = self.max_size if max_size is None else int(max_size)
        if min(h, w) < max(min_side, 1):
            return _empty_boxes()
        if self.equalise:
            grey = cv2.equalizeHist(np.ascontiguousarray(grey))
        max_side = min(max_side, min(h, w)) if max_side > 0 else min(h, w)
        found = self._classifier.detectMultiScale(
            grey,
            scaleFactor=self.scale_factor,
            minNeighbors=self.min_neighbors,
            minSize=(min_side, min_side),
            maxSize=(max_side, max_side),
        )
        if len(found) == 0:
            return _empty_boxes()
        return np.asarray(found, dtype=np.int32).reshape(-1, 4)

    def detect(
        self,
        bgr: np.ndarray,
        rois: np.ndarray | None = None,
        min_size: int | None = None,
        max_size: int | None = None,
    ) -> np.ndarray:
        """Find frontal faces.

        Parameters
        ----------
        bgr : (H, W, 3) uint8 BGR (or (H, W) uint8 grey)
        rois : (R, 4) int ``x, y, w, h``, optional
            Regions of interest; None searches the whole image, an empty array finds nothing.
        min_size, max_size : int, optional
            Face side limits (pixels) of this call, instead of the detector's own.

        Returns
        -------
        (K, 4) int32 ``x, y, w, h`` in full-image pixels, largest first.
        """
        return detect_in_regions(
            self.grey(bgr), rois, self.roi_pad, lambda g: self._detect_grey(g, min_size, max_size)
        )
