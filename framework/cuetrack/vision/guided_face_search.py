"""Face boxes for the detect-and-triangulate trackers: fast near a prediction, never losing a face.

The paper's detection phase (:class:`~cuetrack.vision.face_search.FaceSearch`) runs Viola-Jones
only inside skin-coloured regions. That is fast and drops false faces on non-skin texture, but a
camera whose colour response the skin model does not fit (another white balance, a strong
lighting tint) has no skin regions on the face, and the face is lost although the detector
finds it in the whole image. :class:`GuidedFaceSearch` adds, per camera:

- :meth:`~GuidedFaceSearch.near`: the detector on a window around a predicted face (the
  tracker's prediction), resized so that the expected face is about ``near_face_px`` wide and
  restricted to face sizes around the expected one: a few thousand windows instead of a whole
  pyramid over the image;
- :meth:`~GuidedFaceSearch.whole`: the detector over the whole image (reduced to
  ``max_detect_width``, or further when the expected face is large);
- :meth:`~GuidedFaceSearch.full`: the skin-gated boxes, and the whole image's in every camera
  where the skin-gated search finds nothing.

Boxes are cached in the frame (keys distinct from :class:`FaceSearch`'s, whose behaviour this
module leaves unchanged).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np

from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame
from cuetrack.vision.face_search import FaceMatch, FaceSearch, detector_image, valid_matches
from cuetrack.vision.face_search_config import FaceSearchConfig
from cuetrack.vision.faces import DUPLICATE_IOU, box_iou, search_reduced

# The near search looks for faces from NEAR_SIZE_RANGE[0] to NEAR_SIZE_RANGE[1] times the expected
# width: a head approaching at 2.5 m/s from 1 m grows by 17 % in a 15 fps frame interval, and the
# box widths of one face jitter by about 10 %.
NEAR_SIZE_RANGE = (0.6, 1.6)


def add_new_boxes(kept: np.ndarray, extra: np.ndarray, iou: float = DUPLICATE_IOU) -> np.ndarray:
    """``kept`` ``(K, 4)`` followed by the boxes of ``extra`` ``(M, 4)`` that overlap none of them."""
    kept = np.asarray(kept, dtype=np.int32).reshape(-1, 4)
    extra = np.asarray(extra, dtype=np.int32).reshape(-1, 4)
    if kept.shape[0] == 0 or extra.shape[0] == 0:
        return np.concatenate([kept, extra])
    new = box_iou(extra, kept).max(axis=1) <= iou
    return np.concatenate([kept, extra[new]])


def predicted_windows(
    rig: Rig, position: np.ndarray, cov: np.ndarray, radius: float, extent: float
) -> tuple[list[np.ndarray], list[float], list[float]]:
    """Where a predicted head's face is to be searched in every camera.

    Parameters
    ----------
    rig : Rig
    position : (3,) float64
        Predicted head centre, metres.
    cov : (3, 3) float64
        Its covariance.
    radius : float
        Head radius, metres (a face box is about a head diameter wide).
    extent : float
        Half the window's side in expected face widths, plus three standard deviations of the
        position projected into the image.

    Returns
    -------
    centres : list of (2,) float64
        Predicted box centre per camera, pixels (NaN behind the camera).
    widths : list of float
        Expected box width per camera, pixels (NaN behind the camera).
    half_sides : list of float
        Half the window's side per camera, pixels.
    """
    # Three standard deviations along each principal axis of the position's covariance,
    # projected: the image spread per camera (the depth axis, the longest after a start,
    # moves a face little in the image).
    values, vectors = np.linalg.eigh(cov)
    offsets = (3.0 * np.sqrt(np.maximum(values, 0.0)) * vectors).T  # (3, 3) rows
    points = np.concatenate([position[None], position + offsets, position - offsets])
    projected, _, _ = rig.project(points)  # (C, 7, 2)
    distances = np.linalg.norm(projected[:, 1:] - projected[:, :1], axis=2)  # (C, 6)
    image_spread = np.nan_to_num(np.fmax.reduce(distances, axis=1), nan=0.0)
    centres, widths, half_sides = [], [], []
    for c, cam in enumerate(rig.cameras):
        depth = float(rig.to_camera(position[None], c)[0, 2])
        if depth <= 0:
            centres.append(np.full(2, np.nan))
            widths.append(float("nan"))
            half_sides.append(float("nan"))
            continue
        width = 2.0 * radius * cam.focal / depth
        centres.append(projected[c, 0])
        widths.append(width)
        half_sides.append(extent * width + float(image_spread[c]))
    return centres, widths, half_sides


def best_match(matches: list[FaceMatch]) -> FaceMatch | None:
    """The match with the most views, then the lowest geometric cost (None for no matches)."""
    if not matches:
        return None
    return min(matches, key=lambda m: (-m.n_views, m.cost))


class GuidedFaceSearch:
    """Per-camera face boxes: skin-gated, whole-image and near-a-prediction searches.

    Parameters
    ----------
    config : FaceSearchConfig
        The detector, skin-region and matching parameters.
    skin_model : object with ``skin_mask(bgr, threshold)``, optional
        As :class:`FaceSearch`.
    whole_image_fallback : bool
        :meth:`full` searches the whole image of a camera where the skin-gated search finds no
        face. False: the paper's skin-gated search alone.
    rig : Rig, optional
        With a rig and ``config.search_budget_px > 0`` the searches without a prediction fit a
        frame (:mod:`cuetrack.vision.budgeted_search`): :meth:`full` and :meth:`union` search
        one camera in turn within the budget (its skin regions, then its whole image where they
        hold no face) and the other cameras along the epipolar segments of its boxes.
    gated : FaceSearch, optional
        The face search of skin regions to use (a caller that has one shares its detector and
        per-frame boxes); default: a new one of ``config``. The near search's window size is
        ``config.near_face_px``.
    """

    def __init__(
        self,
        config: FaceSearchConfig,
        skin_model: Any = None,
        whole_image_fallback: bool = True,
        rig: Rig | None = None,
        gated: FaceSearch | None = None,
    ) -> None:
        self.config = config
        self.gated = FaceSearch(config, skin_model=skin_model, rig=rig) if gated is None else gated
        self.detector = self.gated.detector
        self.whole_image_fallback = bool(whole_image_fallback) and config.use_skin_roi
        self._whole_key = ("whole_image_boxes", dataclasses.astuple(config))

    # -- searches of one camera -------------------------------------------------------------

    def whole(self, frame: Frame, cam: int, expected_width: float | None = None) -> np.ndarray:
        """``(K, 4) int32`` face boxes over the whole image of camera ``cam``; cached.

        The image is searched at ``max_detect_width`` at most, and reduced further when the
        ``expected_width`` (pixels) of the face is more than twice the detector's smallest face
        (halving a 60-pixel face costs it nothing and the search a quarter of its time).
        """
        image = frame.images[cam]
        if image is None:
            return np.zeros((0, 4), np.int32)
        if self.gated.budgeted:
            return self.gated.whole_boxes(frame, cam)
        width = image.shape[1]
        scale = 1.0
        if 0 < self.config.max_detect_width < width:
            scale = self.config.max_detect_width / width
        if expected_width is not None and np.isfinite(expected_width) and expected_width > 0:
            smallest = max(self.config.min_size, 24)
            scale = min(scale, 2.0 * smallest / (NEAR_SIZE_RANGE[0] * expected_width))
        scale = float(np.clip(scale, 0.05, 1.0))
        key = (*self._whole_key, round(scale, 3), cam)
        return frame.cache.get(
            key, lambda: search_reduced(image, scale, lambda img: self.detector.detect(img))
        )

    def near(
        self, frame: Frame, cam: int, centre: np.ndarray, width: float, half_side: float
    ) -> np.ndarray:
        """``(K, 4) int32`` faces in a square window around ``centre`` (pixels) of camera ``cam``.

        Parameters
        ----------
        centre : (2,) float64
            Predicted face-box centre, pixels.
        width : float
            Expected face-box width, pixels.
        half_side : float
            Half the window's side, pixels (the window is clipped to the image).
        """
        image = frame.images[cam]
        empty = np.zeros((0, 4), np.int32)
        if image is None or not (np.all(np.isfinite(centre)) and np.isfinite(width) and width > 0):
            return empty
        height, image_width = image.shape[:2]
        x0 = int(max(0, np.floor(centre[0] - half_side)))
        y0 = int(max(0, np.floor(centre[1] - half_side)))
        x1 = int(min(image_width, np.ceil(centre[0] + half_side) + 1))
        y1 = int(min(height, np.ceil(centre[1] + half_side) + 1))
        if x1 - x0 < NEAR_SIZE_RANGE[0] * width or y1 - y0 < NEAR_SIZE_RANGE[0] * width:
            return empty  # the window is (nearly) outside the image
        scale = min(1.0, self.config.near_face_px / width)
        pixels = detector_image(frame, cam, self.detector)
        assert pixels is not None
        crop = pixels[y0:y1, x0:x1]
        if scale < 1.0:
            crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        min_side = max(self.config.min_size, int(np.floor(NEAR_SIZE_RANGE[0] * width * scale)))
        max_side = int(np.ceil(NEAR_SIZE_RANGE[1] * width * scale))
        found = self.detector.detect(crop, min_size=min_side, max_size=max_side)
        if found.shape[0] == 0:
            return empty
        boxes = np.round(found / scale).astype(np.int32)
        boxes[:, 0] += x0
        boxes[:, 1] += y0
        return boxes

    # -- all cameras --------------------------------------------------------------------------

    def full(
        self, frame: Frame, expected_widths: Sequence[float | None] | None = None
    ) -> list[np.ndarray | None]:
        """Skin-gated boxes per camera, the whole image's where those are empty (None: no image).

        ``expected_widths`` (pixels, per camera) size the whole-image search (:meth:`whole`).
        """
        gated = self.gated.boxes(frame)
        if not self.whole_image_fallback:
            return gated
        if self.gated.budgeted:
            p = self.gated.primary(frame)
            if p is None or len(gated[p]):  # type: ignore[arg-type]
                return gated
            key = ("budgeted_full", *self._whole_key, id(self))
            return frame.cache.get(
                key, lambda: self.gated.with_others(frame, p, self.gated.whole_boxes(frame, p))
            )
        out: list[np.ndarray | None] = []
        for cam, boxes in enumerate(gated):
            if boxes is not None and len(boxes) == 0:
                expected = None if expected_widths is None else expected_widths[cam]
                boxes = self.whole(frame, cam, expected)
            out.append(boxes)
        return out

    def union(
        self, frame: Frame, expected_widths: Sequence[float | None] | None = None
    ) -> list[np.ndarray | None]:
        """Per camera the skin-gated boxes and the whole image's that overlap none of them.

        Where a skin-gated box is not the face (a hand) but the whole image has the face, the
        face is still among these.
        """
        gated = self.gated.boxes(frame)
        if self.gated.budgeted and self.whole_image_fallback:
            p = self.gated.primary(frame)
            if p is None:
                return gated

            def compute() -> list[np.ndarray | None]:
                assert p is not None
                both = add_new_boxes(
                    self.gated.region_boxes(frame, p), self.gated.whole_boxes(frame, p)
                )
                return self.gated.with_others(frame, p, both)

            return frame.cache.get(("budgeted_union", *self._whole_key, id(self)), compute)
        out: list[np.ndarray | None] = []
        for cam, boxes in enumerate(gated):
            if boxes is not None and self.whole_image_fallback:
                expected = None if expected_widths is None else expected_widths[cam]
                boxes = add_new_boxes(boxes, self.whole(frame, cam, expected))
            out.append(boxes)
        return out

    def find(self, frame: Frame, rig: Rig) -> tuple[FaceMatch | None, int]:
        """The best consistent face of ``frame`` without a prediction, and the search used.

        :meth:`full` boxes first (level 1); if they make no consistent face, :meth:`union`'s
        (level 2: the whole images' boxes added in every camera).
        """
        match = best_match(valid_matches(rig, self.full(frame), self.config))
        if match is not None or not self.whole_image_fallback:
            return match, 1
        return best_match(valid_matches(rig, self.union(frame), self.config)), 2
