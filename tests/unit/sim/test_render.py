"""Rendered scenes agree with the calibration and ground truth they come with, and each scenario
shows what it promises (occlusion, a turned back, leaving the views, fast motion, ...)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.io.calibration import read_calibration
from cuetrack.io.groundtruth import read_groundtruth
from cuetrack.io.sequence import SequenceFolder, check_sequence
from cuetrack.sim import SimulatedSource, compose_config, face_mask, head_mask, render_sequence
from cuetrack.sim.labels import Label, Part, person_label

SCENARIOS = [
    "walk",
    "occlusion",
    "turn_away",
    "lighting",
    "distractor",
    "fast",
    "crouch",
    "leave_return",
]
SMALL = {"width": 320, "height": 240}


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.filterwarnings("ignore:.*frames per second:cuetrack.errors.SequenceWarning")
@pytest.mark.filterwarnings("ignore:.*median step between frames:cuetrack.errors.SequenceWarning")
def test_folder_passes_check_and_truth_lands_on_the_head(name, tmp_path):
    """Render a few frames spread over the scenario into a folder; project its groundtruth.csv
    through its calibration.yml and look the pixel up in the renderer's label image."""
    full = SimulatedSource(name, seed=0, **SMALL)
    # Four frames spread over the whole scenario: the same scene at a quarter of the frame count.
    fps = 3 * full.fps / (len(full) - 1)
    out = tmp_path / name
    source = SimulatedSource(name, seed=0, n_frames=4, fps=fps, **SMALL)
    rendered_frames = {}
    render_sequence(source, out, progress=False, on_frame=rendered_frames.__setitem__)
    check_sequence(out)
    rig = read_calibration(out / "calibration.yml")
    truth = read_groundtruth(out / "groundtruth.csv")
    assert len(SequenceFolder(out)) == 4 and len(truth) == 4
    checked = 0
    for k in range(4):
        xyzr = truth.at(k)
        np.testing.assert_allclose(xyzr, full.scene.truth(k / fps), atol=1e-9)
        rendered = rendered_frames[k]
        centres, radii, visible = rig.project(xyzr[None, :3], np.array([xyzr[3]]))
        for cam in range(2):
            mask = head_mask(rendered.labels[cam])
            if not visible[cam, 0] or mask.sum() < 0.5 * rendered.head_area[cam]:
                continue  # outside the image or hidden: nothing to land on
            u, v = centres[cam, 0]
            assert mask[int(round(v)), int(round(u))], f"{name} frame {k} camera {cam}"
            ys, xs = np.nonzero(mask)
            # The visible head's centroid is the projected centre to about a pixel.
            if mask.sum() > 0.95 * rendered.head_area[cam]:
                assert abs(xs.mean() - u) < 1.0 and abs(ys.mean() - v) < 1.5
                assert np.sqrt(mask.sum() / np.pi) == pytest.approx(radii[cam, 0], rel=0.2)
            checked += 1
    if name != "occlusion":
        assert checked >= 3


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path):
    def files(folder):
        return {
            p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
        }

    kw = {"n_frames": 3, "width": 96, "height": 72}
    a = files(render_sequence(compose_config("distractor", seed=5, **kw), tmp_path / "a"))
    b = files(render_sequence(compose_config("distractor", seed=5, **kw), tmp_path / "b"))
    c = files(render_sequence(compose_config("distractor", seed=6, **kw), tmp_path / "c"))
    assert a == b
    assert (
        a.keys() == c.keys()
        and a[next(k for k in a if k.suffix == ".png")]
        != c[next(k for k in c if k.suffix == ".png")]
    )


def _haar():
    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
    return lambda image: cascade.detectMultiScale(
        cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), scaleFactor=1.1, minNeighbors=4
    )


def test_haar_finds_the_face_in_both_images_of_walks_first_frame():
    detect = _haar()
    source = SimulatedSource("walk", seed=0)
    rendered = source.render(0)
    centres, _, _ = source.rig.project(source.truth_at(0)[None, :3])
    for cam in range(2):
        boxes = detect(rendered.images[cam])
        assert len(boxes) == 1, f"camera {cam}: {boxes}"
        x, y, w, h = boxes[0]
        u, v = centres[cam, 0]
        assert x <= u <= x + w and y <= v <= y + h  # on the head, not elsewhere


def test_haar_finds_the_face_from_1_5_to_3_5_m():
    """The face photo is detectable over the issue's range (one scene, retimed: one frame per
    distance)."""
    detect = _haar()
    keys = [{"t": float(i), "x": 0.1, "y": 1.65, "z": z} for i, z in enumerate((1.5, 2.5, 3.5))]
    source = SimulatedSource(
        {"name": "distances", "duration": 3, "person": {"keyframes": keys}}, fps=1.0, n_frames=3
    )
    for k in range(3):
        rendered = source.render(k)
        found = [len(detect(image)) for image in rendered.images]
        assert found == [1, 1], f"{keys[k]['z']} m: {found}"


def test_haar_finds_no_face_while_the_back_is_turned():
    detect = _haar()
    source = SimulatedSource("turn_away", seed=0)
    for t in (3.5, 4.5, 5.5):
        k = int(round(t * source.fps))
        assert source.scene.facing(source.timestamp(k)) < -0.9
        rendered = source.render(k)
        for cam in range(2):
            assert len(detect(rendered.images[cam])) == 0, f"t={t} camera {cam}"
            assert not face_mask(rendered.labels[cam]).any()
            assert head_mask(rendered.labels[cam]).sum() > 100  # the back of the head is seen


def _head_pixels(source, frames):
    return np.array([source.render(int(k)).head_pixels for k in frames])


def test_occlusion_hides_the_head_in_both_views_for_over_a_second():
    source = SimulatedSource("occlusion", seed=0, width=160, height=120)
    frames = np.arange(int(3.5 * source.fps), int(8 * source.fps))
    hidden = (_head_pixels(source, frames) == 0).all(axis=1)
    longest = max(len(run) for run in "".join("1" if h else "0" for h in hidden).split("0"))
    assert longest / source.fps >= 1.0
    assert _head_pixels(source, [0]).min() > 0  # visible before


def test_turn_away_keeps_the_back_turned_for_two_seconds():
    source = SimulatedSource("turn_away", seed=0, width=64, height=48)
    facing = np.array([source.scene.facing(source.timestamp(k)) for k in range(len(source))])
    assert facing[0] > 0.99 and facing[-1] > 0.9
    assert np.count_nonzero(facing < -0.9) / source.fps >= 2.0


def test_leave_return_leaves_every_view_and_comes_back():
    source = SimulatedSource("leave_return", seed=0, width=160, height=120)
    frames = np.arange(0, len(source), 5)
    pixels = _head_pixels(source, frames)
    out = (pixels == 0).all(axis=1)
    assert pixels[0].min() > 0 and pixels[-1].min() > 0 and out.sum() * 5 / source.fps >= 2.0
    # Out of sight because out of the views, not hidden: the rendered head has no pixel at all.
    k = int(frames[np.flatnonzero(out)[0]])
    assert source.render(k).head_area.max() == 0


def test_motion_ranges_of_walk_fast_and_crouch():
    def truth(name):
        return SimulatedSource(name, seed=0, width=64, height=48).truth_table()

    walk = truth("walk")
    assert walk[:, 2].min() >= 1.5 and walk[:, 2].max() <= 4.0
    assert np.ptp(walk[:, 0]) > 1.0 and np.ptp(walk[:, 2]) > 1.5
    fast = SimulatedSource("fast", seed=0, width=64, height=48)
    path = fast.scene.trajectories[0]
    times = np.arange(0, 8, 0.05)
    v = np.array([path.velocity(t) for t in times])
    speed = np.hypot(v[:, 0], v[:, 2])
    assert speed.max() >= 1.5
    # Sudden direction changes: the velocity turns by more than 90 degrees within 0.1 s.
    cos = np.einsum("ij,ij->i", v[:-2], v[2:]) / (
        np.linalg.norm(v[:-2], axis=1) * np.linalg.norm(v[2:], axis=1) + 1e-9
    )
    assert np.count_nonzero((cos < 0) & (speed[:-2] > 1.0)) >= 3
    crouch = truth("crouch")
    assert np.ptp(crouch[:, 1]) > 0.5  # y is down in camera coordinates: the head drops 0.6 m


def test_lighting_ramps_gain_and_colour():
    source = SimulatedSource("lighting", seed=0, width=64, height=48)
    gains = np.array([source.scene.lighting(t).gain_bgr for t in (0.0, 4.0, 7.0)])
    assert gains[1].mean() < 0.5 < 1.2 < gains[2].mean()
    assert gains[1][2] > gains[1][0] and gains[2][0] > gains[2][2]  # warm (R > B), then cool
    means = [source.render(int(t * source.fps)).images[0].mean() for t in (0.0, 4.0, 7.0)]
    assert means[1] < 0.6 * means[0] and means[2] > 1.2 * means[0]


def test_distractor_shows_a_second_person_skin_objects_and_a_poster():
    source = SimulatedSource("distractor", seed=0, width=320, height=240)
    labels = source.render(int(6 * source.fps)).labels[0]
    assert (labels == person_label(1, Part.SHIRT)).sum() > 200
    assert (labels == person_label(1, Part.FACE)).sum() > 20  # facing the cameras at t = 6 s
    assert (labels == Label.POSTER).sum() > 100 and (labels == Label.OBJECT).sum() > 100
