"""Parameters of the face search, shared by every component that detects faces.

Light on purpose (no OpenCV import): plugin parameter dataclasses inherit from it, and plugin
discovery imports those.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any


@dataclass
class FaceSearchConfig:
    """Parameters of :class:`FaceSearch` (plugins' params dataclasses inherit these fields).

    Attributes
    ----------
    skin_threshold : float
        Skin-map threshold on ``p(S | pixel)`` (paper: 0.006).
    use_skin_roi : bool
        Run the face detector only inside skin regions (the paper); False (the default): in the
        whole image. A skin model that does not fit a camera's colour response hides the face
        from the detector: on the frontal views of development family scenes (seeds 1-3 of
        walk, occlusion, turn_away, leave_return; 212 views) the Haar cascade found 31 % of the
        faces inside skin regions and 40 % over the whole image.
    skin_min_area : int
        Smallest skin blob (pixels) that becomes a region of interest.
    skin_pad : float
        Skin boxes grow by this fraction of their side before intersecting boxes are merged.
    detector : str
        The face detector: ``mtcnn`` (the default; :mod:`cuetrack.vision.mtcnn`, three small CNNs
        shipped with the package, its boxes converted to the cascade's box convention) or
        ``haar`` (OpenCV's Viola-Jones cascade, the paper's). On the 212 frontal views above
        MTCNN found 65 % (Haar 40 %), with no false box; on the annotated shared photos
        (``dlib_faces``) 42 of 43 faces and no false box (Haar 39 and 3); on the real recording's
        cameras 0 / 1 the face in both views in 74 of 111 frames (Haar in skin regions 54), with
        5 extra boxes (16). On development family scenes (10 families x seeds 0-2), with the
        search over the whole image, the particle filter's mean capped error went from 42.7 to
        24.7 cm and the baseline's from 41.3 to 33.4 (docs/explanation/measured-defaults.md).
    min_confidence : float
        ``mtcnn``: smallest face probability of its last stage for a box to count.
    local_contrast : bool
        ``mtcnn``: equalise the luminance locally (CLAHE) before detecting, so that a dim or
        dark-skinned face keeps its features. On 248 frontal views of 12 hard development
        family scenes (dim light, dark skin, small faces) it took MTCNN's recall from 47 % to
        58 %, with no false box; on ``dlib_faces`` 43 of 43 faces (42 without), on the real
        recording's cameras 0 / 1 the face in both views in 73 of 111 frames (71).
    cascade : str
        ``haar``: a cascade file path, or a file name in ``cv2.data.haarcascades``.
    scale_factor : float
        Image pyramid step of ``detectMultiScale``.
    min_neighbors : int
        Overlapping raw hits needed to keep a detection.
    min_size, max_size : int
        Smallest / largest face side in pixels (``max_size = 0``: no limit).
    equalise : bool
        Histogram-equalise each searched region (the whole image, or each region of interest).
        Off by default: the cascade normalises each window's contrast anyway, and equalising a
        whole image with a textured background compresses a small face's grey levels (on pasted
        faces 2.5-3 m away global equalisation lost 23 of 60 views that plain grey finds).
    roi_pad : float
        Each region of interest grows by this fraction of its larger side on every side: the skin
        of a face is narrower than the cascade's face box (which holds forehead, hair and ears)
        and the cascade needs room around it. Measured on the simulator's ``walk`` (faces 27-67
        px): 0.25 found the face in 44 of 120 views, 0.5 in 71, 0.75-0.8 in 86, the whole
        image in 81.
    max_detect_width : int
        Images wider than this are searched downscaled to this width (boxes are returned in full
        image pixels); 0: always at full size.
    search_budget_px : int
        The face search of one frame (no prediction) searches one camera in full, in turn, and
        the others only along the epipolar segments of its boxes
        (:mod:`cuetrack.vision.budgeted_search`); of the first camera's regions it searches at
        most this many pixels (at the size searched) per frame, going on from there on the next
        frame. 0 (the default): every camera's regions in full in every frame (the paper's
        search). On development family scenes 80,000 took the detection phase from 98 to 15 ms
        of CPU per frame while the share of frontal frames whose face was found and matched in
        both views fell from 24 % to 16 % (docs/explanation/performance.md): a face is found a
        few frames later, which a tracker that keeps its track can afford.
    search_tile_px, search_overlap_px : int
        Regions larger than ``search_tile_px + search_overlap_px`` are searched in tiles of that
        side overlapping by ``search_overlap_px`` (every face up to that wide lies whole in one
        tile), plus the region reduced for larger faces.
    skin_roi_scale : float
        With a budget, the skin regions of the first camera come from its skin map at this scale
        (the blobs of a face are tens of pixels wide; the map and its connected components cost
        a quarter at half size).
    near_face_px : int
        The search near a predicted face (the baseline while tracking, the particle filter's
        detection proposal): its window is resized so that the expected face is this wide (pixels):
        smaller is faster and less precise. On the simulator's ``walk`` (seed 0, every third
        frame, the truth's projection as the prediction) the face point triangulated from the
        near boxes was off by a mean 3.8 cm at 40 px, 3.3 cm at 56 and 3.5 cm at 72 (the full
        search: 5.7 cm, median 2.8 cm), at about the same cost.
    near_extent : float
        Half the near window's side in expected face widths, plus three standard deviations of
        the predicted position projected into the image.
    max_faces_per_camera : int
        Only the largest this-many boxes of a camera take part in the matching (bounds the
        combinations at ``(max_faces_per_camera + 1) ** C``).
    max_reprojection_error : float
        Largest distance, in face-box widths, between a box centre and the reprojected point.
    min_depth, max_depth : float
        Plausible distance range (metres, along each camera's optical axis).
    min_face_width, max_face_width : float
        Plausible metric face-box width (metres) ``w z / f`` (with the lens distortion undone).
    max_size_ratio : float
        Largest ratio between the metric face widths of two views of one match.
    head_radius : float
        Head radius prior (metres), used when ``radius_from_faces`` is False.
    radius_from_faces : bool
        Radius from the boxes: ``r0 = mean_c(w_c z_c / f_c) / 2`` (box width ~ head diameter).
    min_radius, max_radius : float
        ``r0`` is clipped to this range.
    eye_height : float
        The point triangulated from each face box lies this many box widths above the box's
        centre. 0 (the default) triangulates the box centres: the head centre is then at the
        height of the box centre, the convention of the simulator's heads (the baseline's height
        bias on ``walk`` is 0.4 cm with 0, 2.5 cm with 0.116). 0.116 puts it at eye level, the
        head centre's height by anatomy (the eyes sit halfway between the crown and the chin):
        on the 39 faces of ``dlib_faces`` that the default cascade finds, the mean of the 12
        eye landmarks is 0.116 box widths above the box centre (standard deviation 0.021) and
        0.02 to its left. Choose it by the ground truth's convention for real heads.
    centre_offset : bool
        The boxes' points triangulate to the front of the face; move the point back by ``r0``
        along the viewing direction to the head centre (the tracked state and ground truth).
    same_face_distance : float
        For rigs of three or more cameras: matches within this distance (metres) of the best one
        are the same face, and the one with the most views among them wins.
    """

    skin_threshold: float = 0.006
    use_skin_roi: bool = False
    skin_min_area: int = 100
    skin_pad: float = 0.1
    detector: str = "mtcnn"
    min_confidence: float = 0.9
    local_contrast: bool = True
    cascade: str = "haarcascade_frontalface_default.xml"
    scale_factor: float = 1.1
    min_neighbors: int = 4
    min_size: int = 20
    max_size: int = 0
    equalise: bool = False
    roi_pad: float = 0.75
    max_detect_width: int = 640
    search_budget_px: int = 0
    search_tile_px: int = 160
    search_overlap_px: int = 64
    skin_roi_scale: float = 0.5
    near_face_px: int = 56
    near_extent: float = 1.5
    max_faces_per_camera: int = 6
    max_reprojection_error: float = 0.3
    min_depth: float = 0.2
    max_depth: float = 10.0
    min_face_width: float = 0.08
    max_face_width: float = 0.4
    max_size_ratio: float = 1.5
    head_radius: float = 0.095
    radius_from_faces: bool = True
    min_radius: float = 0.06
    max_radius: float = 0.15
    eye_height: float = 0.0
    centre_offset: bool = True
    same_face_distance: float = 0.1

    @classmethod
    def from_params(cls, params: Any) -> FaceSearchConfig:
        """Take the fields of this class from any object that has attributes of the same names."""
        return cls(
            **{f.name: getattr(params, f.name) for f in fields(cls) if hasattr(params, f.name)}
        )
