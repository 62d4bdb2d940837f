"""Recreate the face photographs of the scene families (``assets/face_<name>.png``).

The crops come from the shared photos (``../shared/data/faces`` and ``dlib_faces``; licences in
``assets/NOTICE.txt``): each face box below is what OpenCV's Haar frontal-face cascade
(``haarcascade_frontalface_default``, scale 1.1, 4 neighbours) found on the photo. A crop has
the layout of the default face (``face.png``, the astronaut): the Haar box widened by
:data:`CROP_MARGINS` of its size, as the astronaut's crop is around its own Haar box, resized to
110 x 132 pixels, so one face-oval mask (:func:`cuetrack.sim.textures.face_texture`) fits all.

    python -m cuetrack.sim.face_assets ../shared/data framework/cuetrack/sim/assets
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

#: (name, photo relative to the shared data folder, Haar face box x, y, w, h).
FACES: tuple[tuple[str, str, tuple[int, int, int, int]], ...] = (
    ("hopper", "faces/grace_hopper.jpg", (155, 105, 222, 222)),
    ("voc_2506a", "dlib_faces/2008_002506.jpg", (319, 62, 134, 134)),
    ("voc_2506b", "dlib_faces/2008_002506.jpg", (112, 49, 114, 114)),
    ("voc_2506c", "dlib_faces/2008_002506.jpg", (221, 91, 94, 94)),
    ("voc_4587", "dlib_faces/2009_004587.jpg", (144, 31, 95, 95)),
    ("voc_1009", "dlib_faces/2008_001009.jpg", (124, 205, 89, 89)),
    ("voc_1322", "dlib_faces/2008_001322.jpg", (97, 148, 91, 91)),
)
# Not used: Tom_Cruise_avp_2014_4.jpg and bald_guys.jpg are press photos of public figures whose
# own licence is unknown (the dlib repository's Boost licence covers dlib, not these photos).

#: Crop around a Haar box as fractions of its size: left, right, top, bottom (the astronaut's
#: crop x 170-280, y 50-182 around its Haar box 177, 66, 95, 95).
CROP_MARGINS = (0.08, 0.08, 0.17, 0.22)
#: Size of every face asset (the default face.png's), pixels.
ASSET_SIZE = (110, 132)


def crop_face(photo: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """The asset crop of ``photo`` (H, W, 3 uint8) around Haar ``box``: (132, 110, 3) uint8."""
    x, y, w, h = box
    left, right, top, bottom = CROP_MARGINS
    x0, x1 = x - left * w, x + w + right * w
    y0, y1 = y - top * h, y + h + bottom * h
    # Sub-pixel crop and resize in one affine map (edges replicated if the crop leaves the photo).
    sx, sy = ASSET_SIZE[0] / (x1 - x0), ASSET_SIZE[1] / (y1 - y0)
    m = np.array([[sx, 0.0, -x0 * sx], [0.0, sy, -y0 * sy]])
    if sx < 1.0:  # prefilter a large photo before sampling it
        photo = cv2.GaussianBlur(photo, (0, 0), 0.5 / sx)
    return cv2.warpAffine(
        photo, m, ASSET_SIZE, flags=cv2.INTER_AREA, borderMode=cv2.BORDER_REPLICATE
    )


def make_face_assets(shared: str | Path, target: str | Path) -> list[Path]:
    """Write ``face_<name>.png`` for every entry of :data:`FACES`; returns the written paths."""
    shared, target = Path(shared), Path(target)
    written = []
    for name, relative, box in FACES:
        photo = cv2.imread(str(shared / relative), cv2.IMREAD_COLOR)
        if photo is None:
            raise FileNotFoundError(str(shared / relative))
        path = target / f"face_{name}.png"
        cv2.imwrite(str(path), crop_face(photo, box), [cv2.IMWRITE_PNG_COMPRESSION, 9])
        written.append(path)
    return written


if __name__ == "__main__":  # pragma: no cover - a maintainer's tool
    for written_path in make_face_assets(sys.argv[1], sys.argv[2]):
        print(written_path)
