"""The face search that fits a frame: tiles, the per-frame budget, the epipolar windows."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame
from cuetrack.vision.budgeted_search import (
    Rotation,
    SearchItem,
    epipolar_window,
    primary_camera,
    region_items,
    tiles,
)
from cuetrack.vision.face_paste import face_point_of_head
from cuetrack.vision.face_search import FaceSearch
from cuetrack.vision.face_search_config import FaceSearchConfig

F = 500.0


def _camera() -> Camera:
    return Camera(np.array([[F, 0, 319.5], [0, F, 239.5], [0, 0, 1]]), np.zeros(5), 640, 480)


@pytest.fixture
def stereo() -> Rig:
    return Rig.stereo(_camera(), _camera(), np.eye(3), np.array([-0.2, 0.0, 0.0]))


def test_tiles_hold_every_face_up_to_the_overlap_whole():
    rect = (10, 20, 500, 300)
    cut = tiles(np.array(rect), tile=160, overlap=64)
    assert all(w <= 224 and h <= 224 for _, _, w, h in cut)
    covered = np.zeros((340, 520), bool)
    for x, y, w, h in cut:
        covered[y : y + h, x : x + w] = True
    assert covered[20:320, 10:510].all() and not covered[:20].any() and not covered[:, :10].any()
    rng = np.random.default_rng(0)
    for _ in range(200):  # a random 64-px face inside the rectangle lies whole in some tile
        x, y = rng.integers(10, 510 - 64), rng.integers(20, 320 - 64)
        assert any(
            tx <= x and ty <= y and x + 64 <= tx + tw and y + 64 <= ty + th
            for tx, ty, tw, th in cut
        )
    assert tiles(np.array([0, 0, 200, 100]), 160, 64) == [(0, 0, 200, 100)]


def test_large_regions_add_a_reduced_item_for_large_faces():
    config = FaceSearchConfig()
    items = region_items(np.array([[0, 0, 640, 480], [5, 5, 100, 100]]), config)
    full = [it for it in items if it.scale == 1.0]
    reduced = [it for it in items if it.scale < 1.0]
    assert len(reduced) == 1 and (reduced[0].w, reduced[0].h) == (640, 480)
    assert reduced[0].min_side == config.search_overlap_px and reduced[0].max_side == 0
    assert all(it.max_side == config.search_overlap_px for it in full[:-1])
    assert (full[-1].x, full[-1].w, full[-1].max_side) == (5, 100, 0)  # a small region: one item


def test_rotation_stays_within_the_budget_and_covers_every_item_in_turn():
    items = [SearchItem(i * 10, 0, 100, 100, 1.0, 24, 0) for i in range(7)]  # 10,000 px each
    rotation = Rotation()
    assert rotation.take("a", items, 1e9) == items  # within the budget: all of them
    seen: list[SearchItem] = []
    for _ in range(4):
        chosen = rotation.take("a", items, 25_000)
        assert 1 <= len(chosen) <= 2
        seen += chosen
    assert set(seen) == set(items)  # 4 frames of 2 cover the 7 items
    assert len(rotation.take("b", items, 1)) == 1  # always at least one item


def test_epipolar_window_holds_the_face_in_the_other_camera_at_its_size(stereo):
    config = FaceSearchConfig()
    for head in (np.array([0.05, -0.03, 1.5]), np.array([-0.4, 0.2, 3.5])):
        face = face_point_of_head(stereo, head, 0.095)
        centres, widths, _ = stereo.project(face[None], np.array([0.19]))
        w0 = widths[0, 0]
        box = np.array([centres[0, 0, 0] - (w0 - 1) / 2, centres[0, 0, 1] - (w0 - 1) / 2, w0, w0])
        item = epipolar_window(stereo, 0, np.round(box), 1, config, (480, 640))
        assert item is not None
        x, y = centres[1, 0]
        assert item.x <= x <= item.x + item.w and item.y <= y <= item.y + item.h
        assert item.min_side <= widths[1, 0] <= item.max_side
        assert item.h < 3 * widths[1, 0] + 2  # a band along the epipolar line, not the image
        # Reduced so that the expected face is about EXPECTED_FACE_PX wide (or not at all).
        assert item.scale == 1.0 or widths[1, 0] * item.scale == pytest.approx(56, rel=0.3)
    # A box too small for any plausible face at any allowed depth: no window.
    assert epipolar_window(stereo, 0, np.array([300, 200, 2, 2]), 1, config, (480, 640)) is None


def test_primary_camera_takes_turns_over_the_cameras_with_images():
    assert [primary_camera(i, [True, True]) for i in range(4)] == [0, 1, 0, 1]
    assert [primary_camera(i, [False, True]) for i in range(3)] == [1, 1, 1]
    assert primary_camera(0, [False, False]) is None


FACES = Path("/work/shared/data") / "faces"


@pytest.mark.skipif(
    not (FACES / "astronaut.png").is_file(), reason="shared face photos not found at ../shared/data"
)
def test_budgeted_search_finds_a_face_pasted_into_both_views(stereo):
    """Real OpenCV cascade on a real face photo pasted where the rig sees one head: the budgeted
    search (one camera's whole image in tiles, the other along the epipolar segment) finds it in
    both views within a few frames, as the full search does in one."""
    photo = cv2.imread(str(FACES / "astronaut.png"))
    face = cv2.resize(photo[20:220, 140:320], (44, 48), interpolation=cv2.INTER_AREA)
    head = np.array([0.1, 0.0, 2.2])
    centres, _, _ = stereo.project(head[None])
    images = []
    for c in range(2):
        img = np.full((480, 640, 3), 120, np.uint8)
        x, y = np.round(centres[c, 0] - np.array([22, 24])).astype(int)
        img[y : y + 48, x : x + 44] = face
        images.append(img)
    config = dataclasses.replace(FaceSearchConfig(), use_skin_roi=False, search_budget_px=60_000)
    full = FaceSearch(dataclasses.replace(config, search_budget_px=0))
    budgeted = FaceSearch(config, rig=stereo)
    assert all(len(b) for b in full.boxes(Frame(0, 0.0, images)))  # type: ignore[arg-type]
    found = None
    for i in range(12):
        match, _ = budgeted.find(Frame(i, i / 15, images), stereo)
        if match is not None:
            found = i
            break
    assert found is not None and np.linalg.norm(match.face_point - head) < 0.1
