"""A run that sees faces in every camera but never tracks: say why (swapped cameras, a wrong rig).

Left and right swapped, or T's sign flipped, pass every check of the calibration file (the
numbers are a valid rig, just not this one). What shows it is the data: a face is found in each
camera, yet the two sightings never triangulate to one point in front of both cameras, so the
tracker never starts. :class:`StereoConsistencyMonitor` watches the frames of a run on which the
tracker has no estimate, runs the face detector on a few of them (at most
:data:`SAMPLES_PER_SECOND` a second, so it costs little) and, when faces were seen in both
cameras over :data:`MIN_SECONDS` without a single estimate of the tracker, gives one warning
naming the likely mistake.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cuetrack.geometry.rig import Rig
from cuetrack.geometry.triangulation import rays

#: Faces seen in both cameras over this many seconds, and no estimate: warn.
MIN_SECONDS = 2.0
#: Frames checked per second of the sequence (only frames without an estimate).
SAMPLES_PER_SECOND = 4.0
#: At least this many checked frames with a face in both cameras.
MIN_SAMPLES = 4


class StereoConsistencyMonitor:
    """Collects face sightings on frames without an estimate; :meth:`warning` sums them up.

    Parameters
    ----------
    rig : Rig
        The rig the run uses (cameras 0 and 1 are compared).
    """

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        self._detector: Any = None  # a FaceDetector, made on first use (loads a cascade)
        self._last_sample = -np.inf
        self._had_estimate = False
        self.seen_times: list[float] = []  # frames with a face in both cameras
        self.behind = 0  # of those, how many triangulate behind a camera

    def observe(self, frame: Any, has_estimate: bool) -> None:
        """Look at one frame of the run (``frame.images``, ``frame.timestamp``)."""
        if has_estimate:
            self._had_estimate = True
        if self._had_estimate or self.rig.n_cameras < 2:
            return
        if frame.timestamp - self._last_sample < 1.0 / SAMPLES_PER_SECOND:
            return
        images = frame.images[:2]
        if any(image is None for image in images):
            return
        self._last_sample = frame.timestamp
        if self._detector is None:
            from cuetrack.vision.faces import FaceDetector

            self._detector = FaceDetector()
        centres = []
        for image in images:
            boxes = self._detector.detect(image)
            if len(boxes) != 1:  # none, or a crowd: no clear sighting
                return
            x, y, w, h = (float(v) for v in boxes[0][:4])
            centres.append((x + w / 2, y + h / 2))
        self.seen_times.append(float(frame.timestamp))
        if self._behind(np.array(centres)):
            self.behind += 1

    def _behind(self, centres: np.ndarray) -> bool:
        """The two rays' closest points lie behind a camera (or the rays diverge)."""
        o1, d1 = rays(self.rig, 0, centres[0:1])
        o2, d2 = rays(self.rig, 1, centres[1:2])
        o1, d1, o2, d2 = o1[0], d1[0], o2[0], d2[0]
        if not (np.all(np.isfinite(d1)) and np.all(np.isfinite(d2))):
            return True
        # Closest points o1 + a d1 and o2 + b d2: the normal equations of |o1 + a d1 - o2 - b d2|.
        w = o1 - o2
        bb, d, e = d1 @ d2, d1 @ w, d2 @ w
        denominator = 1.0 - bb * bb
        if denominator < 1e-9:  # parallel rays: at infinity, never a consistent point
            return True
        a = (bb * e - d) / denominator
        b = (e - bb * d) / denominator
        return bool(a <= 0 or b <= 0)

    def warning(self) -> str | None:
        """The warning for the run so far, or None (the tracker had estimates, or too few faces)."""
        if self._had_estimate or len(self.seen_times) < MIN_SAMPLES:
            return None
        span = self.seen_times[-1] - self.seen_times[0]
        if span < MIN_SECONDS:
            return None
        where = (
            f"they triangulate behind the cameras in {self.behind} of {len(self.seen_times)} "
            f"checked frames"
            if self.behind
            else f"the tracker never found them consistent ({len(self.seen_times)} frames checked)"
        )
        return (
            f"a face was found in each camera for {span:.1f} s but never triangulated "
            f"consistently ({where}): left and right swapped, or a wrong calibration (T's sign, "
            f"R)? no estimate was made"
        )
