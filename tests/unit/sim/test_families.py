"""Scene families: determinism, variety, the ranges of every drawn nuisance, the split rule, the
family command line, and the shipped scenarios left as they were."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from cuetrack.errors import ConfigError
from cuetrack.sim import SimulatedSource, compose_config
from cuetrack.sim.config import config_hash, n_frames_of
from cuetrack.sim.families import (
    FAMILIES,
    draw_scene,
    family_config,
    list_families,
    resized,
    split_of,
)
from cuetrack.sim.sequence import VISIBILITY_HEADER, render_sequence
from cuetrack.sim.textures import list_faces

BIN = Path(sys.executable).parent
TINY = (64, 48)


def first_frame(cfg, size=TINY):
    """Frame 0 (left, right) of ``cfg`` rendered at a tiny size with the same field of view."""
    return SimulatedSource(resized(cfg, *size)).images(0)


def test_families_cover_the_issue():
    assert {
        "walk",
        "occlusion",
        "turn_away",
        "lighting",
        "distractor",
        "fast",
        "crouch",
        "leave_return",
        "lens",
        "crossing",
    } <= set(list_families())


def test_split_rule():
    assert split_of(0) == "dev" and split_of(999) == "dev"
    assert split_of(10_000) == "heldout" and split_of(123_456) == "heldout"
    for seed in (1000, 5000, 9999, -1):
        with pytest.raises(ValueError, match="0-999"):
            split_of(seed)
    with pytest.raises(ConfigError, match="5000 is in no split"):
        draw_scene("walk", 5000)
    with pytest.raises(ConfigError, match="unknown family 'walkk'"):
        draw_scene("walkk", 1)


def test_same_seed_same_scene():
    a, b = draw_scene("distractor", 4), draw_scene("distractor", 4)
    assert a == b
    for left, right in zip(first_frame(a), first_frame(b)):
        np.testing.assert_array_equal(left, right)


def test_two_seeds_differ_visibly():
    a, b = draw_scene("walk", 1), draw_scene("walk", 2)
    assert a.scenario.person != b.scenario.person and a.camera != b.camera
    image_a, image_b = first_frame(a)[0], first_frame(b)[0]
    # Not a few noisy pixels: the room, light and person differ (mean grey-level difference).
    assert np.mean(np.abs(image_a.astype(float) - image_b.astype(float))) > 10
    # The same seed draws a different scene in another family.
    assert draw_scene("fast", 1).scenario.person != a.scenario.person


def test_every_family_draws_valid_scenes_with_the_head_in_view():
    for family in list_families():
        for seed in (0, 10_000):
            cfg = draw_scene(family, seed)
            assert cfg.family == family and cfg.scenario.name == f"{family}@{seed}"
            source = SimulatedSource(cfg)  # validates, and checks the head is seen at all
            truth = source.truth_table()
            assert np.all(np.isfinite(truth)) and np.all(truth[:, 2] > 0.3)


def _within(value, interval, tol=1e-3):
    return interval[0] - tol <= value <= interval[1] + tol


@pytest.mark.parametrize("family", list_families())
def test_every_nuisance_stays_in_its_range(family):
    ranges = FAMILIES[family].ranges
    faces = set(list_faces())
    seen_fps, seen_faces, seen_patterns = set(), set(), set()
    for seed in range(12):
        cfg = draw_scene(family, seed)
        cam, fx, sc = cfg.camera, cfg.effects, cfg.scenario
        person = sc.person
        assert (cfg.width, cfg.height) in ranges.sizes
        assert cfg.fps in ranges.fps_choices
        megapixels = cfg.width * cfg.height / 1e6
        assert megapixels * n_frames_of(cfg) <= ranges.frame_budget * 1.02 or (
            cfg.fps == min(ranges.fps_choices) and sc.duration == ranges.min_duration
        )
        assert _within(sc.duration, (ranges.min_duration, ranges.duration[1]))
        hfov = 2 * np.degrees(np.arctan(cfg.width / 2 / cam.focal))
        assert _within(hfov, ranges.hfov, 0.05)
        assert _within(cam.right_focal / cam.focal, ranges.right_focal_ratio)
        assert _within(cam.distortion[0], ranges.k1)
        assert cam.distortion[1] >= ranges.k2[0] - 1e-3  # raised above the range only to unfold
        assert _within(cam.right_distortion[0] - cam.distortion[0], ranges.right_k1_offset, 2e-3)
        assert _within(cam.baseline, ranges.baseline)
        assert _within(2 * cam.yaw, ranges.vergence)
        assert _within(cam.height, ranges.camera_height)
        assert _within(cam.roll, ranges.roll)
        assert _within(cam.right_rotation[1] - 2 * cam.yaw, ranges.right_misalignment, 2e-3)
        for response in (fx.left, fx.right):
            green = response.gain[1]
            assert _within(green, ranges.exposure_gain)
            assert _within(response.gain[0] / green, ranges.white_balance, 2e-3)
            assert _within(response.gain[2] / green, ranges.white_balance, 2e-3)
            assert _within(response.gamma, ranges.gamma)
            assert _within(response.vignetting, ranges.vignetting)
            assert _within(response.noise, ranges.noise_std)
        assert fx.left != fx.right  # two webcams never agree
        assert _within(cfg.noise.blur, ranges.optical_blur)
        assert 0 <= fx.motion_blur <= min(ranges.exposure_time[1], 1 / cfg.fps) + 1e-4
        assert fx.jpeg_quality == 0 or _within(fx.jpeg_quality, ranges.jpeg_quality, 0.5)
        assert _within(cfg.timing.jitter, ranges.timing_jitter)
        assert _within(cfg.timing.drop, ranges.frame_drop)
        assert _within(person.head_radius, ranges.head_radius)
        for factor, interval in zip(
            person.head_shape, (ranges.head_width, ranges.head_height, ranges.head_depth)
        ):
            assert _within(factor, interval)
        assert person.face_image in faces
        assert _within(sc.person.keyframes[0].y, ranges.standing_head_height)
        assert _within(sc.lighting.ambient, ranges.ambient)
        assert _within(sc.lighting.diffuse, ranges.diffuse)
        room = sc.room
        assert _within(room.height, ranges.room_height)
        assert _within(room.depth, ranges.room_depth)
        seen_fps.add(cfg.fps)
        seen_faces.add(person.face_image)
        seen_patterns.add(person.shirt.pattern)
    # The draws vary (not one value for every seed).
    assert len(seen_fps) >= 2 and len(seen_faces) >= 3 and len(seen_patterns) >= 2


def test_family_motions_do_what_they_say():
    def speeds(cfg):
        truth = SimulatedSource(cfg).truth_table()
        times = SimulatedSource(cfg).scene.all_times()
        return np.linalg.norm(np.diff(truth[:, :3], axis=0), axis=1) / np.diff(times)

    fast = [speeds(draw_scene("fast", s)).max() for s in range(4)]
    walk = [speeds(draw_scene("walk", s)).max() for s in range(4)]
    # fast: linear legs at 1.2-2.5 m/s (exact); walk: smooth legs of mean speed 0.3-1.2 m/s,
    # whose peak (a cubic from and to rest) is up to 1.5 times the mean.
    assert 1.5 < max(fast) <= 2.5 + 1e-6 and max(walk) < 1.5 * 1.2 + 0.05
    low = [min(k.y for k in draw_scene("crouch", s).scenario.person.keyframes) for s in range(4)]
    standing = [draw_scene("crouch", s).scenario.person.keyframes[0].y for s in range(4)]
    assert all(s - lo > 0.4 for s, lo in zip(standing, low))
    turned = [
        max(abs(k.yaw) for k in draw_scene("turn_away", s).scenario.person.keyframes)
        for s in range(4)
    ]
    assert all(t >= 150 for t in turned)
    for seed in range(3):
        cfg = draw_scene("distractor", seed)
        posters = [o for o in cfg.scenario.objects if o.texture == "face"]
        assert posters and all(p.face_image != cfg.scenario.person.face_image for p in posters)
        assert len(draw_scene("crossing", seed).scenario.people) == 1


def test_leave_return_leaves_both_views(tmp_path):
    cfg = family_config("leave_return", 3, width=80, height=60)
    visibility = []
    render_sequence(
        cfg,
        tmp_path / "seq",
        progress=False,
        on_frame=lambda i, r: visibility.append(r.head_pixels.copy()),
    )
    seen = np.array(visibility).sum(axis=1) > 0
    assert seen[0] and seen[-1] and not seen.all()


def test_family_timing_jitter_and_drops_reach_timestamps():
    cfg = dataclasses.replace(draw_scene("walk", 6), n_frames=40)
    cfg.timing.jitter, cfg.timing.drop = 0.1, 0.2
    times = SimulatedSource(cfg).scene.all_times()
    steps = np.diff(times) * cfg.fps
    assert np.all(steps > 0) and steps.max() > 1.5  # a dropped frame: two periods
    assert not np.allclose(steps, np.round(steps))  # jitter


def test_family_command_line(tmp_path):
    out = tmp_path / "walk_3"
    proc = subprocess.run(
        [
            str(BIN / "cuetrack-simulate"),
            "family=walk",
            "scene_seed=3",
            "n_frames=3",
            "width=80",
            "height=60",
            f"out={out}",
            "progress=false",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "walk@3: 3 frames, 80x60" in proc.stdout
    assert len(list((out / "left").glob("*.png"))) == 3
    header = (out / "visibility.csv").read_text().splitlines()[0]
    assert header == VISIBILITY_HEADER and "face_width_left" in header
    assert "family walk, scene seed 3 (dev split)" in (out / "sequence.yml").read_text()
    bad = subprocess.run(
        [str(BIN / "cuetrack-simulate"), "family=walk", "scene_seed=5000", f"out={tmp_path / 'x'}"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "development seeds are 0-999" in lines[0], bad.stderr
    drawn = subprocess.run(
        [str(BIN / "cuetrack-simulate"), "family=walk", "scene_seed=3", "fps=30"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert drawn.returncode == 2 and "fps cannot be set" in drawn.stderr


# Keys of a simulator config before the families' extensions (renderer version 1): a shipped
# scenario must hash as it did then, so its cache folder keeps its name and is not re-rendered.
VERSION_1_CAMERA = (
    "focal",
    "principal_point",
    "baseline",
    "distortion",
    "height",
    "pitch",
    "right_rotation",
    "right_focal",
)
VERSION_1_PERSON = ("keyframes", "head_radius", "skin", "hair", "trousers", "shirt", "face")


def _version_1_hash(cfg) -> str:
    data = OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True)
    payload = {
        "seed": data["seed"],
        "n_frames": n_frames_of(cfg),
        "fps": data["fps"],
        "width": data["width"],
        "height": data["height"],
        "camera": {k: data["camera"][k] for k in VERSION_1_CAMERA},
        "noise": data["noise"],
        "scenario": data["scenario"],
    }
    scenario = payload["scenario"]
    for person in [scenario["person"], *scenario["people"]]:
        for key in list(person):
            if key not in (*VERSION_1_PERSON, "arm_swing"):
                del person[key]
    for obj in scenario["objects"]:
        obj.pop("face_image")
    for key in ("wall_colour", "floor_colour"):
        scenario["room"].pop(key)
    text = json.dumps({"renderer": "1", "config": payload}, sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@pytest.mark.parametrize("scenario", ["walk", "distractor", "camera_fault"])
def test_shipped_scenarios_hash_as_before_the_families(scenario):
    cfg = compose_config(scenario, seed=2, n_frames=5, width=96, height=72)
    assert config_hash(cfg) == _version_1_hash(cfg)
    # Nothing of the family machinery is in a scenario's config.
    assert cfg.family is None and cfg.timing.jitter == 0 and cfg.timing.drop == 0
    assert cfg.camera.yaw == 0 and cfg.camera.roll == 0 and cfg.camera.right_distortion is None
    assert cfg.scenario.person.head_shape is None and cfg.scenario.person.face_image is None


def test_scenario_render_is_independent_of_family_renders():
    """A shipped scenario renders the same pixels and frame times before and after family scenes
    (with other faces, lenses, responses) were rendered in the same process (no shared state)."""
    before = SimulatedSource("distractor", seed=1, n_frames=2, width=96, height=72)
    images = [before.images(i) for i in range(2)]
    for family in ("distractor", "lens"):
        first_frame(draw_scene(family, 7))
    after = SimulatedSource("distractor", seed=1, n_frames=2, width=96, height=72)
    for i in range(2):
        for a, b in zip(images[i], after.images(i)):
            np.testing.assert_array_equal(a, b)
    assert [after.timestamp(i) for i in range(2)] == [0.0, 1 / 15]


def test_extensions_at_their_defaults_render_as_without_them():
    """Explicit identity values of the new settings leave a scenario's pixels unchanged: the
    renderer's new steps (per-camera response, vignetting, head shape) are exact no-ops there."""
    plain = SimulatedSource("walk", seed=0, n_frames=1, width=96, height=72)
    cfg = compose_config(
        "walk",
        seed=0,
        n_frames=1,
        width=96,
        height=72,
        effects={"left": {"gain": [1.0, 1.0, 1.0], "gamma": 1.0}, "jpeg_quality": 0},
        camera={"yaw": 0.0, "roll": 0.0},
    )
    cfg.scenario.person.head_shape = [0.95, 1.15, 1.0]  # the renderer's default shape
    explicit = SimulatedSource(cfg)
    for a, b in zip(plain.images(0), explicit.images(0)):
        np.testing.assert_array_equal(a, b)
    # ... while a non-identity value does change them (the check above can fail).
    tinted = SimulatedSource(
        "walk", seed=0, n_frames=1, width=96, height=72, effects={"left": {"gamma": 1.3}}
    )
    assert not np.array_equal(plain.images(0)[0], tinted.images(0)[0])
    np.testing.assert_array_equal(plain.images(0)[1], tinted.images(0)[1])


def test_visibility_columns_for_scenarios(tmp_path):
    render_sequence(
        compose_config("turn_away", seed=0, n_frames=2, width=96, height=72),
        tmp_path / "seq",
        progress=False,
    )
    rows = np.loadtxt(tmp_path / "seq" / "visibility.csv", delimiter=",", skiprows=1)
    header = VISIBILITY_HEADER.split(",")
    width = rows[:, header.index("face_width_left")]
    frontal = rows[:, header.index("frontal_left")]
    # 0.1 m head radius x 0.95 width at about 2.5 m, focal 0.82 x 96 px: about 6 px.
    assert np.all((width > 4) & (width < 9)) and np.all(frontal == 1)
