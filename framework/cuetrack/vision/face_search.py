"""Find the one person's face in every camera and triangulate it (paper Sec. 6, steps 1-5).

Shared by the ``face_detection`` initialiser and the ``triangulation_kalman`` baseline so that
both see exactly the same detections:

1. per camera, face boxes from Viola-Jones inside skin regions (:func:`find_faces`);
2. over cameras, the combination of one box per camera (or none, for rigs of three or more) whose
   triangulated centre is geometrically consistent: in front of every camera at a plausible depth,
   reprojecting within a fraction of a face width onto every box, and giving the same, plausible
   metric face size in every view. A face poster in one view and the real face in the other
   triangulate to a point where the two boxes imply different face sizes (or an implausible one),
   so that pair loses.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.geometry.triangulation import reprojection_errors, triangulate_rays
from cuetrack.interfaces import Frame
from cuetrack.vision.budgeted_search import (
    Rotation,
    SearchItem,
    epipolar_window,
    primary_camera,
    region_items,
    search_items,
)
from cuetrack.vision.detectors import make_face_detector
from cuetrack.vision.face_search_config import FaceSearchConfig
from cuetrack.vision.faces import FaceBoxDetector, FaceDetector, pad_boxes, search_reduced
from cuetrack.vision.skin_model import frame_skin_probability
from cuetrack.vision.skin_regions import faces_in_skin, skin_regions


@dataclass
class FaceMatch:
    """One face found in two or more cameras.

    Attributes
    ----------
    position : (3,) float64
        Head centre (face point moved back by ``radius`` if ``centre_offset``), reference metres.
    face_point : (3,) float64
        The point triangulated from the boxes (:func:`eye_points`; by default their centres), on
        the front of the face.
    radius : float
        Head radius estimate ``r0`` (metres).
    boxes : list of ((4,) int32 or None)
        The box used in each camera (None: camera not part of the match).
    rel_errors : (C,) float64
        Reprojection error per camera in face widths (NaN where not used).
    face_widths : (C,) float64
        Metric face-box width ``w z / f`` per camera (NaN where not used).
    directions : (C, 3) float64
        Unit viewing directions from each used camera centre to ``face_point`` (NaN rows unused).
    cost : float
        The selection cost (lower is better).
    """

    position: np.ndarray
    face_point: np.ndarray
    radius: float
    boxes: list[np.ndarray | None]
    rel_errors: np.ndarray
    face_widths: np.ndarray
    directions: np.ndarray
    cost: float

    @property
    def n_views(self) -> int:
        return sum(b is not None for b in self.boxes)

    def covariance(self, centre_std: float, floor_std: float = 0.0) -> np.ndarray:
        """``(3, 3)`` covariance of ``position`` from the viewing geometry.

        Each view constrains the point across its ray with a standard deviation of
        ``centre_std`` face widths (the box-centre jitter in metres at that depth) and not at all
        along it; the views' information matrices add. ``floor_std`` (metres) is added
        isotropically (model error: the head is not a point).
        """
        info = np.zeros((3, 3))
        for d, width in zip(self.directions, self.face_widths):
            if np.all(np.isfinite(d)) and centre_std > 0:
                sigma = centre_std * width
                info += (np.eye(3) - np.outer(d, d)) / sigma**2
        cov = np.linalg.pinv(info) if centre_std > 0 else np.zeros((3, 3))
        return cov + floor_std**2 * np.eye(3)


def box_centres(boxes: np.ndarray) -> np.ndarray:
    """``(K, 2)`` centres of ``(K, 4)`` boxes in pixel coordinates (pixel centres are integers)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return boxes[:, :2] + (boxes[:, 2:] - 1.0) / 2.0


def eye_points(boxes: np.ndarray, eye_height: float) -> np.ndarray:
    """``(K, 2)`` the pixel points triangulated from ``(K, 4)`` upright face boxes.

    The box centre raised by ``eye_height`` box widths (``FaceSearchConfig.eye_height``; 0: the
    centre, 0.116: the eyes).
    """
    points = box_centres(boxes)
    points[:, 1] -= eye_height * np.asarray(boxes, dtype=np.float64).reshape(-1, 4)[:, 2]
    return points


def normalised_widths(camera: Camera, boxes: np.ndarray) -> np.ndarray:
    """``(K,)`` widths of ``(K, 4)`` boxes in undistorted normalised coordinates.

    The distance between the undistorted left and right edge midpoints: ``w / f`` for a lens
    without distortion. Near the corners of a wide-angle lens the image of a face shrinks; this
    keeps the metric size ``width * depth`` right there.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if boxes.shape[0] == 0:
        return np.zeros(0)
    cy = boxes[:, 1] + (boxes[:, 3] - 1.0) / 2.0
    left = np.column_stack([boxes[:, 0] - 0.5, cy])
    right = np.column_stack([boxes[:, 0] + boxes[:, 2] - 0.5, cy])
    ends = camera.undistort_pixels(np.concatenate([left, right]))
    k = boxes.shape[0]
    return np.linalg.norm(ends[k:] - ends[:k], axis=1)


@dataclass
class _Combinations:
    """Every geometrically valid combination of one box per camera, as arrays over ``M``."""

    per_cam: list[np.ndarray]  # (K_c, 4) int32 boxes per camera
    combos: np.ndarray  # (M, C) int64 box index per camera, -1 where unused
    used: np.ndarray  # (C, M) bool
    face_point: np.ndarray  # (M, 3)
    position: np.ndarray  # (M, 3) head centres
    radius: np.ndarray  # (M,)
    rel: np.ndarray  # (C, M) reprojection errors in face widths
    metric_width: np.ndarray  # (C, M)
    directions: np.ndarray  # (C, M, 3), NaN where unused
    geometric_cost: np.ndarray  # (M,)

    def match(self, m: int, cost: float) -> FaceMatch:
        """Combination ``m`` as a :class:`FaceMatch`."""
        C = self.combos.shape[1]
        used = self.used[:, m]
        return FaceMatch(
            position=self.position[m].copy(),
            face_point=self.face_point[m].copy(),
            radius=float(self.radius[m]),
            boxes=[
                self.per_cam[c][self.combos[m, c]].copy() if used[c] else None for c in range(C)
            ],
            rel_errors=np.where(used, self.rel[:, m], np.nan),
            face_widths=np.where(used, self.metric_width[:, m], np.nan),
            directions=self.directions[:, m].copy(),
            cost=float(cost),
        )


def _valid_combinations(
    rig: Rig, boxes: list[np.ndarray | None], config: FaceSearchConfig
) -> _Combinations | None:
    """Triangulate every combination of boxes at once and keep the consistent ones (or None)."""
    C = rig.n_cameras
    if len(boxes) != C:
        raise ValueError(f"match_faces: {len(boxes)} box lists for a rig of {C} cameras")
    per_cam = [
        np.zeros((0, 4), np.int32)
        if b is None
        else np.asarray(b, dtype=np.int32).reshape(-1, 4)[: config.max_faces_per_camera]
        for b in boxes
    ]
    allow_missing = C > 2
    options = [(([-1] if allow_missing else []) + list(range(b.shape[0]))) for b in per_cam]
    if any(len(o) == 0 for o in options):
        return None
    combos = np.array(list(itertools.product(*options)), dtype=np.int64).reshape(-1, C)  # (M, C)
    used = combos >= 0
    combos = combos[used.sum(axis=1) >= 2]
    if combos.shape[0] == 0:
        return None
    used = combos >= 0  # (M, C)
    M = combos.shape[0]

    pixels = np.full((C, M, 2), np.nan)
    widths = np.full((C, M), np.nan)
    angular = np.full((C, M), np.nan)  # box width in undistorted normalised units (w / f, no lens)
    for c in range(C):  # loop over cameras, vectorised over combinations
        sel = used[:, c]
        if np.any(sel):
            box_angular = normalised_widths(rig.cameras[c], per_cam[c])
            chosen = per_cam[c][combos[sel, c]]
            pixels[c, sel] = eye_points(chosen, config.eye_height)
            widths[c, sel] = chosen[:, 2]
            angular[c, sel] = box_angular[combos[sel, c]]
    face_point = triangulate_rays(rig, pixels)  # (M, 3)
    finite = np.all(np.isfinite(face_point), axis=1)
    with np.errstate(invalid="ignore"):
        rel = reprojection_errors(rig, face_point, pixels) / widths  # (C, M)
        depth = np.einsum("cj,mj->cm", rig.R[:, 2, :], face_point) + rig.T[:, 2:3]
        metric_width = angular * depth
        used_t = used.T
        ok_view = (
            (depth >= config.min_depth)
            & (depth <= config.max_depth)
            & (rel <= config.max_reprojection_error)
            & (metric_width >= config.min_face_width)
            & (metric_width <= config.max_face_width)
        )
        valid = finite & np.all(~used_t | ok_view, axis=0)
        # Invalid combinations may hold NaN widths; they are dropped below either way.
        w_max = np.max(np.where(used_t, metric_width, -np.inf), axis=0)
        w_min = np.min(np.where(used_t, metric_width, np.inf), axis=0)
        ratio = w_max / w_min
        valid &= ratio <= config.max_size_ratio
    if not np.any(valid):
        return None

    idx = np.flatnonzero(valid)
    face_point, rel, metric_width, used_t = (
        face_point[idx],
        rel[:, idx],
        metric_width[:, idx],
        used_t[:, idx],
    )
    combos, ratio = combos[idx], ratio[idx]
    mean_width = np.nanmean(np.where(used_t, metric_width, np.nan), axis=0)
    if config.radius_from_faces:
        radius = np.clip(0.5 * mean_width, config.min_radius, config.max_radius)
    else:
        radius = np.full(idx.size, float(config.head_radius))

    centres = np.stack([rig.camera_centre(c) for c in range(C)])  # (C, 3)
    directions = face_point[None, :, :] - centres[:, None, :]  # (C, M', 3)
    directions /= np.linalg.norm(directions, axis=2, keepdims=True)
    directions = np.where(used_t[:, :, None], directions, np.nan)
    position = face_point
    if config.centre_offset:
        mean_dir = np.nanmean(directions, axis=0)
        mean_dir /= np.linalg.norm(mean_dir, axis=1, keepdims=True)
        position = face_point + radius[:, None] * mean_dir

    geometric_cost = np.nanmean(np.where(used_t, rel, np.nan), axis=0) + np.log(ratio)
    return _Combinations(
        per_cam=per_cam, combos=combos, used=used_t, face_point=face_point, position=position,
        radius=radius, rel=rel, metric_width=metric_width, directions=directions,
        geometric_cost=geometric_cost,
    )  # fmt: skip


def match_faces(
    rig: Rig,
    boxes: list[np.ndarray | None],
    config: FaceSearchConfig,
    prior: np.ndarray | None = None,
    prior_cov: np.ndarray | None = None,
) -> FaceMatch | None:
    """Choose one face box per camera and triangulate (paper Sec. 6, step 5).

    Every combination of one box per camera (rigs of 3+ cameras: or no box, with at least two
    views) is triangulated at once (vectorised over combinations) and checked as described in the
    module docstring.

    Parameters
    ----------
    rig : Rig
    boxes : list of ((K_c, 4) int or None), one per camera
    config : FaceSearchConfig
    prior : (3,) float64, optional
        A predicted head centre (tracking): the valid match closest to it wins instead of the
        geometrically best one.
    prior_cov : (3, 3) float64, optional
        Covariance of ``prior``; "closest" is then the Mahalanobis distance.

    Returns
    -------
    FaceMatch or None when no combination passes the checks.
    """
    valid = _valid_combinations(rig, boxes, config)
    if valid is None:
        return None
    position = valid.position
    if prior is not None:
        diff = position - np.asarray(prior, dtype=np.float64).reshape(1, 3)
        if prior_cov is not None:
            cost = np.einsum("mi,ij,mj->m", diff, np.linalg.inv(prior_cov), diff)
        else:
            cost = np.einsum("mi,mi->m", diff, diff)
    else:
        cost = valid.geometric_cost
    best = int(np.argmin(cost))
    # Rigs of 3+ cameras: a 2-view subset of a good 3-view match is nearly as good; take the
    # match with the most views among those of the same face.
    same = np.linalg.norm(position - position[best], axis=1) <= config.same_face_distance
    n_views = valid.used.sum(axis=0)
    candidates = np.flatnonzero(same & (n_views == n_views[same].max()))
    best = int(candidates[np.argmin(cost[candidates])])
    return valid.match(best, cost[best])


def valid_matches(
    rig: Rig, boxes: list[np.ndarray | None], config: FaceSearchConfig
) -> list[FaceMatch]:
    """Every geometrically valid combination of one box per camera, as matches.

    The checks of :func:`match_faces`; ``cost`` is the geometric cost (mean reprojection error in
    face widths plus the log of the face-size ratio). Order: the combinations' (camera-major).
    """
    valid = _valid_combinations(rig, boxes, config)
    if valid is None:
        return []
    return [valid.match(m, valid.geometric_cost[m]) for m in range(valid.combos.shape[0])]


def match_candidates(
    rig: Rig, boxes: list[np.ndarray | None], config: FaceSearchConfig, limit: int
) -> list[FaceMatch]:
    """Up to ``limit`` geometrically valid matches of distinct places, best (lowest cost) first.

    Matches within ``config.same_face_distance`` of a better one are left out (a 2-view subset of
    a 3-view match, or two boxes of one blob).
    """
    valid = _valid_combinations(rig, boxes, config)
    if valid is None:
        return []
    n_views = valid.used.sum(axis=0)
    # More views first, then the geometric cost.
    order = np.lexsort((valid.geometric_cost, -n_views))
    kept: list[int] = []
    for m in order:
        if len(kept) >= limit:
            break
        if all(
            np.linalg.norm(valid.position[m] - valid.position[k]) > config.same_face_distance
            for k in kept
        ):
            kept.append(int(m))
    return [valid.match(m, valid.geometric_cost[m]) for m in kept]


def frame_grey(frame: Frame, cam: int) -> np.ndarray | None:
    """``(H, W) uint8`` grey image of camera ``cam`` (None without an image), memoised per frame."""
    image = frame.images[cam]
    if image is None:
        return None
    return frame.cache.get(("grey", cam), lambda: FaceDetector.grey(image))


def detector_image(frame: Frame, cam: int, detector: FaceBoxDetector) -> np.ndarray | None:
    """Camera ``cam``'s image as ``detector`` reads it (None without an image): the BGR image
    for a detector of colour (MTCNN), else the memoised grey (the Haar cascade)."""
    return frame.images[cam] if detector.wants_colour else frame_grey(frame, cam)


class FaceSearch:
    """Per-frame face boxes in every camera and their cross-camera match.

    Parameters
    ----------
    config : FaceSearchConfig
    skin_model : object with ``skin_mask(bgr, threshold)``, optional
        Needed for ``use_skin_roi`` and :meth:`skin_boxes`; the skin plugin hands over the shipped
        one (``cuetrack_plugins.skin.default_model.default_skin_model``).
    rig : Rig, optional
        With a rig and ``config.search_budget_px > 0`` the search fits a frame
        (:mod:`cuetrack.vision.budgeted_search`: one camera in turn, within the budget, the
        others along the epipolar segments of its boxes); without, every camera in full.

    Raises
    ------
    ValueError
        ``use_skin_roi`` without a ``skin_model``.
    """

    def __init__(
        self, config: FaceSearchConfig, skin_model: Any = None, rig: Rig | None = None
    ) -> None:
        self.config = config
        self.rig = rig
        self.rotation = Rotation()
        self.detector = make_face_detector(config)
        if skin_model is None and config.use_skin_roi:
            raise ValueError("FaceSearch: use_skin_roi needs a skin_model")
        self.skin_model = skin_model
        # Everything the boxes depend on (every setting: none is forgotten when one is added);
        # frames are shared between components via the cache.
        self._cache_key = ("face_boxes", dataclasses.astuple(config), id(skin_model), id(rig))

    @property
    def budgeted(self) -> bool:
        """The search fits a frame (a rig and a budget); else every camera is searched in full."""
        return self.rig is not None and self.config.search_budget_px > 0

    def boxes_in(self, bgr: np.ndarray, skin_mask: np.ndarray | None = None) -> np.ndarray:
        """``(K, 4) int32`` face boxes of one image (``skin_mask``: precomputed skin map)."""
        c = self.config
        if not c.use_skin_roi:
            return self.detector.detect(bgr)
        if skin_mask is None:
            skin_mask = self.skin_model.skin_mask(bgr, threshold=c.skin_threshold)
        return faces_in_skin(
            bgr, skin_mask, self.detector, min_area=c.skin_min_area, pad=c.skin_pad
        )

    def _per_camera(self, frame: Frame, key: tuple, compute: Any) -> list[np.ndarray | None]:
        """``compute(cam, image)`` for every camera with an image (None for the others), cached
        in the frame under ``(*key, cam)`` so that components sharing the frame share the result."""
        return [
            None
            if image is None
            else frame.cache.get((*key, cam), lambda cam=cam, image=image: compute(cam, image))  # type: ignore[misc]
            for cam, image in enumerate(frame.images)
        ]

    def _skin_mask(self, frame: Frame, cam: int, image: np.ndarray, skin_model: Any) -> np.ndarray:
        """``(H, W) bool`` skin map; shares the skin cue's per-frame probability image when it can."""
        if hasattr(skin_model, "probability_image_hsv"):
            return frame_skin_probability(frame, cam, skin_model) >= self.config.skin_threshold  # type: ignore[operator, return-value]
        return skin_model.skin_mask(image, threshold=self.config.skin_threshold)

    def boxes(self, frame: Frame) -> list[np.ndarray | None]:
        """Face boxes per camera of ``frame`` (None where a camera has no image); cached."""
        if self.budgeted:
            return frame.cache.get((*self._cache_key, "budgeted"), lambda: self._budgeted(frame))

        def compute(cam: int, image: np.ndarray) -> np.ndarray:
            width = image.shape[1]
            if 0 < self.config.max_detect_width < width:
                # Large images are searched at a reduced size: a face a few metres away is still
                # tens of pixels wide there.
                return search_reduced(image, self.config.max_detect_width / width, self.boxes_in)
            mask = None
            if self.config.use_skin_roi:
                mask = self._skin_mask(frame, cam, image, self.skin_model)
            return self.boxes_in(image, mask)

        return self._per_camera(frame, self._cache_key, compute)

    # -- the search that fits a frame ---------------------------------------------------------

    def _image_scale(self, image: np.ndarray) -> float:
        width = image.shape[1]
        limit = self.config.max_detect_width
        return limit / width if 0 < limit < width else 1.0

    def _skin_rois(self, image: np.ndarray) -> np.ndarray:
        """``(R, 4)`` padded skin regions of one image from its skin map at ``skin_roi_scale``."""
        c = self.config
        scale = float(np.clip(c.skin_roi_scale, 0.05, 1.0))
        small = image
        if scale < 1.0:
            small = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        mask = self.skin_model.skin_mask(small, threshold=c.skin_threshold)
        min_area = max(1, int(round(c.skin_min_area * scale * scale)))
        regions = skin_regions(mask, min_area=min_area, pad=c.skin_pad) / scale
        regions = np.round(regions).astype(np.int64)
        height, width = image.shape[:2]
        return pad_boxes(regions, c.roi_pad, width, height)

    def _search_regions(self, frame: Frame, cam: int, rects: np.ndarray, mode: str) -> np.ndarray:
        """Faces in the regions ``rects`` of camera ``cam``, within the frame's budget."""
        image, pixels = frame.images[cam], detector_image(frame, cam, self.detector)
        assert image is not None and pixels is not None
        items = region_items(rects, self.config, self._image_scale(image))
        if not items:
            return np.zeros((0, 4), np.int32)
        # One budget per camera and frame, shared by its skin-region and whole-image searches.
        spent = frame.cache.get(("face_search_spent", id(self)), dict)
        left = max(self.config.search_budget_px - spent.get(cam, 0.0), 1.0)
        chosen = self.rotation.take((mode, cam), items, left)
        spent[cam] = spent.get(cam, 0.0) + sum(it.cost for it in chosen)
        return search_items(self.detector, pixels, chosen)

    def primary(self, frame: Frame) -> int | None:
        """The camera searched in full on ``frame`` (in turn), None without images."""
        return primary_camera(frame.index, [im is not None for im in frame.images])

    def region_boxes(self, frame: Frame, cam: int) -> np.ndarray:
        """``(K, 4)`` faces in the skin regions of camera ``cam`` (or its whole image without
        ``use_skin_roi``), within the budget; cached."""
        image = frame.images[cam]
        assert image is not None

        def compute() -> np.ndarray:
            if not self.config.use_skin_roi:
                return self.whole_boxes(frame, cam)
            return self._search_regions(frame, cam, self._skin_rois(image), "skin")

        return frame.cache.get((*self._cache_key, "region_boxes", cam), compute)

    def whole_boxes(self, frame: Frame, cam: int) -> np.ndarray:
        """``(K, 4)`` faces in the whole image of camera ``cam``, within the budget; cached."""
        image = frame.images[cam]
        assert image is not None
        whole = np.array([[0, 0, image.shape[1], image.shape[0]]])
        return frame.cache.get(
            (*self._cache_key, "whole_boxes", cam),
            lambda: self._search_regions(frame, cam, whole, "whole"),
        )

    def epipolar_boxes(self, frame: Frame, src: int, boxes: np.ndarray, dst: int) -> np.ndarray:
        """``(K, 4)`` faces of camera ``dst`` where the faces ``boxes`` of camera ``src`` can be
        (:func:`~cuetrack.vision.budgeted_search.epipolar_window`)."""
        pixels = detector_image(frame, dst, self.detector)
        assert self.rig is not None and pixels is not None
        items: list[SearchItem] = []
        for box in np.asarray(boxes).reshape(-1, 4)[: self.config.max_faces_per_camera]:
            item = epipolar_window(self.rig, src, box, dst, self.config, pixels.shape[:2])
            if item is not None:
                items.append(item)
        return search_items(self.detector, pixels, items)

    def with_others(self, frame: Frame, primary: int, boxes: np.ndarray) -> list[np.ndarray | None]:
        """Per camera: ``boxes`` in ``primary``, the epipolar search's in the others."""
        out: list[np.ndarray | None] = []
        for cam, image in enumerate(frame.images):
            if image is None:
                out.append(None)
            elif cam == primary:
                out.append(boxes)
            else:
                out.append(self.epipolar_boxes(frame, primary, boxes, cam))
        return out

    def _budgeted(self, frame: Frame) -> list[np.ndarray | None]:
        p = self.primary(frame)
        if p is None:
            return [None for _ in frame.images]
        return self.with_others(frame, p, self.region_boxes(frame, p))

    def skin_boxes(self, frame: Frame) -> list[np.ndarray | None]:
        """Skin-region boxes per camera (Sec. 6 steps 1-3, without the face detector); cached.

        The candidates of a person whose face the detector does not find (seen from the side):
        the head's skin blob is among them, next to hands and arms.
        """
        c = self.config
        skin_model = self.skin_model
        if skin_model is None:
            raise ValueError("FaceSearch.skin_boxes needs a skin_model")

        def compute(cam: int, image: np.ndarray) -> np.ndarray:
            mask = self._skin_mask(frame, cam, image, skin_model)
            return skin_regions(mask, min_area=c.skin_min_area, pad=c.skin_pad)

        key = ("skin_boxes", c.skin_threshold, c.skin_min_area, c.skin_pad, id(skin_model))
        return self._per_camera(frame, key, compute)

    def find(
        self,
        frame: Frame,
        rig: Rig,
        prior: np.ndarray | None = None,
        prior_cov: np.ndarray | None = None,
    ) -> tuple[FaceMatch | None, list[np.ndarray | None]]:
        """The face match of ``frame`` (or None) and the per-camera boxes it was chosen from."""
        boxes = self.boxes(frame)
        return match_faces(rig, boxes, self.config, prior=prior, prior_cov=prior_cov), boxes
