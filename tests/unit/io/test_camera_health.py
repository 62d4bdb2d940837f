"""CameraHealth: black, blank and frozen cameras become unobserved; real images never do."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.interfaces import Frame
from cuetrack.io.camera_health import (
    CameraFaultWarning,
    CameraHealth,
    CameraHealthConfig,
    fault_summary,
)
from cuetrack.sim import SimulatedSource

SIZE = (120, 160, 3)


def noisy(rng: np.random.Generator, level: int = 120) -> np.ndarray:
    """A camera image: a level plus sensor noise (std about 3 grey levels)."""
    return np.clip(level + rng.normal(0, 3, SIZE), 0, 255).astype(np.uint8)


def frames_of(pairs: list[tuple[np.ndarray | None, np.ndarray | None]]) -> list[Frame]:
    return [Frame(i, i / 10.0, images) for i, images in enumerate(pairs)]


def test_black_camera_is_unobserved_with_one_warning_per_stretch(rng):
    health = CameraHealth()
    black = np.zeros(SIZE, np.uint8)
    pairs = [(noisy(rng), noisy(rng)) for _ in range(2)]
    pairs += [(noisy(rng), black.copy()) for _ in range(3)]
    pairs += [(noisy(rng), noisy(rng))]
    pairs += [(noisy(rng), black.copy())]
    frames = frames_of(pairs)
    with pytest.warns(CameraFaultWarning) as caught:
        checked = [health.check(f) for f in frames]
    assert [str(w.message) for w in caught] == [
        "camera 1: black images from frame 2 (t=0.20 s); treated as unobserved until it recovers",
        "camera 1: black images from frame 6 (t=0.60 s); treated as unobserved until it recovers",
    ]
    assert [f.images[1] is None for f in checked] == [False, False, True, True, True, False, True]
    assert all(f.images[0] is frames[i].images[0] for i, f in enumerate(checked))
    assert checked[0] is frames[0]  # a healthy frame passes unchanged (caches and all)
    assert health.counts == {(1, "black"): 4}
    assert health.summary() == "camera faults (treated as unobserved): camera 1 black 4 frames"


def test_blank_and_noisy_black_images(rng):
    """A flat grey error frame is blank; a capped lens (noise up to 8 grey levels) is black."""
    health = CameraHealth()
    grey = np.full(SIZE, 128, np.uint8)
    capped = rng.integers(0, 9, SIZE, dtype=np.uint8)
    with pytest.warns(CameraFaultWarning) as caught:
        checked = [health.check(f) for f in frames_of([(grey, noisy(rng)), (capped, noisy(rng))])]
    assert [f.images[0] for f in checked] == [None, None]
    assert "camera 0: blank images from frame 0" in str(caught[0].message)
    assert "camera 0: black images from frame 1" in str(caught[1].message)
    assert health.counts == {(0, "blank"): 1, (0, "black"): 1}


def test_frozen_camera_is_an_exact_repeat_while_the_other_camera_moves_on(rng):
    health = CameraHealth()
    still = noisy(rng)
    pairs = [(noisy(rng), noisy(rng)), (noisy(rng), still), (noisy(rng), still.copy()),
             (noisy(rng), still.copy()), (noisy(rng), noisy(rng))]  # fmt: skip
    with pytest.warns(
        CameraFaultWarning, match=r"camera 1: frozen images from frame 2 \(t=0.20 s\)"
    ):
        checked = [health.check(f) for f in frames_of(pairs)]
    assert [f.images[1] is None for f in checked] == [False, False, True, True, False]
    assert health.counts == {(1, "frozen"): 2}


def test_a_source_reusing_its_image_buffer_is_not_frozen(rng):
    """The previous image is copied: new pixels written into the same array are a new image."""
    health = CameraHealth()
    buffers = (noisy(rng), noisy(rng))
    for i in range(4):
        for buffer in buffers:
            buffer[...] = noisy(rng)
        checked = health.check(Frame(i, i / 10.0, buffers))
        assert checked.images[0] is buffers[0] and checked.images[1] is buffers[1]
    assert health.counts == {}


def test_every_camera_repeating_is_not_a_fault(rng):
    """A paused source or a noise-free still scene: no working camera to prefer, nothing flagged."""
    health = CameraHealth()
    pair = (noisy(rng), noisy(rng))
    for i in range(3):
        assert health.check(Frame(i, i / 10.0, pair)).images == pair
    assert health.summary() is None


def test_missing_images_are_left_to_the_source(rng):
    """None is already unobserved (the source warned about it); the check neither warns nor counts."""
    health = CameraHealth()
    frames = frames_of([(noisy(rng), None), (noisy(rng), None), (noisy(rng), noisy(rng))])
    assert [health.check(f).images[1] is None for f in frames] == [True, True, False]
    assert health.counts == {}


def test_disabled_check_passes_everything(rng):
    health = CameraHealth(CameraHealthConfig(enabled=False))
    frame = Frame(0, 0.0, (np.zeros(SIZE, np.uint8), noisy(rng)))
    assert health.check(frame) is frame
    assert health.counts == {}


def test_thresholds_are_configurable(rng):
    dim = np.clip(rng.normal(20, 3, SIZE), 0, 255).astype(np.uint8)  # brightest pixel ~ 32
    assert CameraHealth().check(Frame(0, 0.0, (dim, noisy(rng)))).images[0] is dim
    with pytest.warns(CameraFaultWarning, match="camera 0: black"):
        checked = CameraHealth(CameraHealthConfig(black_max=60)).check(
            Frame(0, 0.0, (dim, noisy(rng)))
        )
    assert checked.images[0] is None


def test_a_very_dark_room_is_not_black():
    """The simulator at 5 % light (mean grey level 7, brightest about 16) still passes."""
    source = SimulatedSource(
        {"name": "dark", "duration": 0.4, "lighting": {"keys": [{"t": 0, "gain": 0.05}]}},
        seed=0, width=160, height=120, fps=10.0,
    )  # fmt: skip
    health = CameraHealth()
    for frame in source:
        assert np.mean(frame.images[0]) < 10
        assert health.check(frame) is frame
    assert health.counts == {}


def test_fault_summary_lists_each_camera_and_kind():
    counts = {(1, "frozen"): 18, (0, "black"): 3, (1, "black"): 18}
    assert fault_summary(counts) == (
        "camera faults (treated as unobserved): camera 0 black 3 frames, camera 1 black 18 frames, "
        "camera 1 frozen 18 frames"
    )
    assert fault_summary({}) is None


@pytest.mark.shared_data
def test_the_real_recording_is_never_flagged(shared_data):
    """All 111 frame pairs of the caliscope recording (cameras 0 and 1, 1280x720, 6 fps)."""
    folder = shared_data / "caliscope" / "charuco_calibration" / "calibration" / "extrinsic"
    captures = [cv2.VideoCapture(str(folder / f"cam_{c}.mp4")) for c in (0, 1)]
    health = CameraHealth()
    n_frames = 0
    try:
        while True:
            reads = [capture.read() for capture in captures]
            if not all(ok for ok, _ in reads):
                break
            frame = Frame(n_frames, n_frames / 6.0, tuple(image for _, image in reads))
            assert health.check(frame) is frame
            n_frames += 1
    finally:
        for capture in captures:
            capture.release()
    assert n_frames == 111
    assert health.counts == {}
