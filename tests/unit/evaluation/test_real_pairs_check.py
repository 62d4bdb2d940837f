"""The cross-view check of real_pairs on a synthetic three-camera rig with known faces."""

from __future__ import annotations

import numpy as np

from cuetrack.evaluation.real_pairs import cross_view_check, to_markdown
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig


def three_cameras() -> Rig:
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 640, 480)
    # camera 2 at (1.5, 0, 1.5) looking along -x at the head: its z axis is -x
    R3 = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    T3 = -R3 @ np.array([1.5, 0.0, 1.5])
    return Rig(
        (cam, cam, cam),
        np.stack([np.eye(3), np.eye(3), R3]),
        np.stack([np.zeros(3), [-0.2, 0, 0], T3]),
    )


def box_at(rig: Rig, cam: int, point: np.ndarray, width: float) -> np.ndarray:
    (u, v) = rig.project(point[None])[0][cam, 0]
    return np.array([[u - (width - 1) / 2, v - (width - 1) / 2, width, width]])


def test_on_the_face_off_the_face_behind_and_too_near():
    rig = three_cameras()
    head = np.array([0.0, 0.0, 1.5])
    positions = np.array(
        [
            head,  # on the face in camera 2
            head + [0.0, 0.0, 0.5],  # 0.5 m deeper: off the face seen from the side
            [0.0, 0.0, -1.0],  # behind the tracking cameras
            [0.0, 0.0, 0.1],  # 10 cm from camera 0
            [np.nan] * 3,  # no estimate
        ]
    )
    face = box_at(rig, 2, head, 40.0)
    boxes = [[None, None, face] for _ in positions]
    check = cross_view_check(rig, positions, boxes, [0, 1])
    assert check["coverage"] == 0.8 and check["events"] == 4
    d = check["distances"]
    assert d[0] < 0.05 and d[1] > 1.0
    assert check["implausible"] == 3  # off the face, behind, too near
    assert check["within_half"] == 0.25


def test_the_markdown_lists_unusable_pairs():
    from cuetrack.evaluation.real_pairs import PairResult

    rows = [PairResult("rec", "0,1", "-", False, 48, 1, note="not usable: 1 frames")]
    assert "| 0,1 | not usable: 1 frames | 48 | 1 |" in to_markdown(rows)
