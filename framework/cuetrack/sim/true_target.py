"""What a perfect face detector would report for a known head: its box in every camera.

Benchmarks and tests start a tracker or feed a cue from the ground truth instead of a detector
(no detection misses or box jitter in what they measure); this is the one place that turns a
true head into the :class:`~cuetrack.interfaces.TargetInfo` an initialiser returns.
"""

from __future__ import annotations

import numpy as np

from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import TargetInfo


def true_target(rig: Rig, head: np.ndarray, radius: float) -> TargetInfo:
    """The target of a head at ``head`` with ``radius``: its projected box in every camera.

    Parameters
    ----------
    rig : Rig
    head : (3,) float
        Head centre, reference-camera metres.
    radius : float
        Head radius, metres.

    Returns
    -------
    TargetInfo
        ``position`` a float64 copy of ``head``; ``face_boxes`` one ``(4,)`` int array
        ``x, y, w, h`` per camera: the square around the projected head disc, rounded.
    """
    head = np.array(head, dtype=np.float64)
    centres, radii, _ = rig.project(head[None, :], np.array([radius]))
    boxes: list[np.ndarray | None] = [
        np.array(
            [
                centres[c, 0, 0] - radii[c, 0],
                centres[c, 0, 1] - radii[c, 0],
                2 * radii[c, 0],
                2 * radii[c, 0],
            ]
        )
        .round()
        .astype(int)
        for c in range(rig.n_cameras)
    ]
    return TargetInfo(position=head, radius=float(radius), face_boxes=boxes)
