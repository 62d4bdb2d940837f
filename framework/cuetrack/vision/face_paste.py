"""Composite a real face photo into the views of a rig at a known 3D position.

A flat photo pasted at the projection of a 3D point, scaled to the face's projected size, is what
a face detector sees of a real face at that point (up to perspective within the face). This gives
multi-camera images with exact ground truth from real face pixels: for tests, benchmarks and
demos of the detection-based components.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cuetrack.geometry.rig import Rig
from cuetrack.vision.face_search_config import FaceSearchConfig


@dataclass(frozen=True, eq=False)
class FaceTemplate:
    """A face photo crop and the face box inside it.

    Attributes
    ----------
    image : (h, w, 3) uint8 BGR
        The crop (face with some surrounding head, hair and background).
    box : (4,) float64 ``x, y, w, h``
        The face box in crop pixels (what a detector reports on the original photo).
    """

    image: np.ndarray
    box: np.ndarray

    @classmethod
    def from_photo(cls, bgr: np.ndarray, box: np.ndarray, context: float = 0.5) -> FaceTemplate:
        """Crop ``bgr`` around face ``box`` (``x, y, w, h``), ``context`` box sides on every side.

        The crop is clipped to the photo; the face box is re-expressed in crop coordinates.
        """
        x, y, w, h = (float(v) for v in np.asarray(box).ravel()[:4])
        H, W = bgr.shape[:2]
        x1 = int(max(0, np.floor(x - context * w)))
        y1 = int(max(0, np.floor(y - context * h)))
        x2 = int(min(W, np.ceil(x + w + context * w)))
        y2 = int(min(H, np.ceil(y + h + context * h)))
        crop = np.ascontiguousarray(bgr[y1:y2, x1:x2])
        return cls(crop, np.array([x - x1, y - y1, w, h], dtype=np.float64))

    def grey(self) -> FaceTemplate:
        """The same template in grey levels (three equal channels): a face with no skin colour."""
        g = cv2.cvtColor(self.image, cv2.COLOR_BGR2GRAY)
        return FaceTemplate(cv2.cvtColor(g, cv2.COLOR_GRAY2BGR), self.box.copy())


def paste_face(
    image: np.ndarray, template: FaceTemplate, centre: np.ndarray, face_width: float
) -> np.ndarray:
    """Paste ``template`` so its face box is ``face_width`` pixels wide and centred at ``centre``.

    Parameters
    ----------
    image : (H, W, 3) uint8 BGR
        Background; not modified.
    template : FaceTemplate
    centre : (2,) float
        Pixel position (u, v) of the face-box centre (pixel centres are integers), sub-pixel.
    face_width : float
        Face-box width in pixels.

    Returns
    -------
    (H, W, 3) uint8 BGR: a copy of ``image`` with the face.
    """
    bx, by, bw, bh = template.box
    scale = float(face_width) / bw
    src = template.image
    # Shrink with area averaging first (warpAffine alone would alias), then place sub-pixel.
    pre = min(1.0, scale * 1.25)
    if pre < 1.0:
        src = cv2.resize(src, None, fx=pre, fy=pre, interpolation=cv2.INTER_AREA)
    sx = src.shape[1] / template.image.shape[1]
    sy = src.shape[0] / template.image.shape[0]
    # Face-box centre in the (pre-scaled) source, then the map source -> destination.
    cx = (bx + (bw - 1) / 2.0) * sx
    cy = (by + (bh - 1) / 2.0) * sy
    s_x, s_y = scale / sx, scale / sy
    M = np.array([[s_x, 0.0, centre[0] - s_x * cx], [0.0, s_y, centre[1] - s_y * cy]])
    out = image.copy()
    cv2.warpAffine(
        src,
        M,
        (image.shape[1], image.shape[0]),
        dst=out,
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_TRANSPARENT,
    )
    return out


def render_face_views(
    rig: Rig,
    template: FaceTemplate,
    face_point: np.ndarray,
    face_width_m: float,
    backgrounds: list[np.ndarray],
    eye_height: float = FaceSearchConfig.eye_height,
) -> list[np.ndarray]:
    """Paste the face into every camera's background as seen from a 3D point.

    Parameters
    ----------
    rig : Rig
    template : FaceTemplate
    face_point : (3,) float64
        Where the face's eye point is (``eye_height`` box widths above the face-box centre, the
        point :class:`cuetrack.vision.face_search.FaceSearch` triangulates), reference-camera metres.
    face_width_m : float
        Metric width of the face box (metres); its image width is ``f * face_width_m / z``.
    backgrounds : list of (H, W, 3) uint8 BGR, one per camera
    eye_height : float
        See ``FaceSearchConfig.eye_height``.

    Returns
    -------
    list of (H, W, 3) uint8 BGR (a background copy where the point is behind a camera).
    """
    point = np.asarray(face_point, dtype=np.float64).reshape(1, 3)
    centres, widths, _ = rig.project(point, np.array([face_width_m]))
    out = []
    for c, background in enumerate(backgrounds):
        uv, w = centres[c, 0], widths[c, 0]
        if not (np.all(np.isfinite(uv)) and np.isfinite(w) and w > 0):
            out.append(background.copy())
            continue
        out.append(paste_face(background, template, uv + np.array([0.0, eye_height * w]), w))
    return out


def textured_background(
    height: int,
    width: int,
    rng: np.random.Generator,
    base_bgr: tuple[int, int, int] = (150, 120, 90),
) -> np.ndarray:
    """A smooth random texture of non-skin colour (bluish grey by default).

    Returns
    -------
    (height, width, 3) uint8 BGR
    """
    noise = rng.normal(0.0, 1.0, (height // 8 + 1, width // 8 + 1, 3)).astype(np.float32)
    noise = cv2.resize(noise, (width, height), interpolation=cv2.INTER_CUBIC)  # type: ignore[assignment]
    # One common brightness pattern keeps the hue near the base colour (no skin-coloured blobs).
    shade = 25.0 * noise[..., :1] + 4.0 * noise
    image = np.asarray(base_bgr, dtype=np.float32)[None, None, :] + shade
    return np.clip(image, 0, 255).astype(np.uint8)


def face_point_of_head(rig: Rig, head_centre: np.ndarray, head_radius: float) -> np.ndarray:
    """``(3,)`` front-of-face point: ``head_radius`` from the centre towards the cameras.

    The direction is the mean of the unit vectors from the head centre to every camera centre,
    the convention :class:`cuetrack.vision.face_search.FaceSearch` undoes with ``centre_offset``.
    """
    head_centre = np.asarray(head_centre, dtype=np.float64).reshape(3)
    to_cams = np.stack([rig.camera_centre(c) for c in range(rig.n_cameras)]) - head_centre
    to_cams /= np.linalg.norm(to_cams, axis=1, keepdims=True)
    towards = to_cams.mean(axis=0)
    return head_centre + head_radius * towards / np.linalg.norm(towards)


def render_head_views(
    rig: Rig,
    template: FaceTemplate,
    head_centre: np.ndarray,
    head_radius: float,
    backgrounds: list[np.ndarray],
) -> list[np.ndarray]:
    """Paste the face of a head (sphere) of ``head_radius`` at ``head_centre`` into every view.

    The face box is placed at :func:`face_point_of_head` with a metric width of the head
    diameter ``2 * head_radius`` (the box-width ~ head-diameter convention of the detectors).
    """
    face_point = face_point_of_head(rig, head_centre, head_radius)
    return render_face_views(rig, template, face_point, 2.0 * head_radius, backgrounds)
