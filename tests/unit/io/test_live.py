"""CameraSource on real video files, opened through the same cv2.VideoCapture code as cameras."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from hydra import compose, initialize_config_module

from cuetrack.cli.common import prepare_plugins
from cuetrack.config.rigs import load_rig
from cuetrack.errors import ConfigError, CuetrackError, DataError
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame, Source
from cuetrack.io.calibration import write_calibration
from cuetrack.io.live import CameraSource, open_camera_source
from cuetrack.io.live_config import CameraSourceConfig

WIDTH, HEIGHT = 320, 240
FPS = 20.0
N_FRAMES = 20


def live_rig(width: int = WIDTH, height: int = HEIGHT) -> Rig:
    K = np.array([[300.0, 0.0, width / 2], [0.0, 300.0, height / 2], [0.0, 0.0, 1.0]])
    camera = Camera(K, np.zeros(5), width, height)
    return Rig.stereo(camera, camera, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def write_video(
    path: Path, n_frames: int = N_FRAMES, fps: float = FPS, camera: int = 0, size=(WIDTH, HEIGHT)
) -> Path:
    """An MJPG video whose frame ``k`` shows a moving disc and encodes ``k`` and ``camera`` as
    the grey levels of two big blocks (read back by :func:`decode_frame`)."""
    width, height = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    assert writer.isOpened()
    for k in range(n_frames):
        image = np.full((height, width, 3), 40, np.uint8)
        cv2.circle(image, (30 + 12 * k % (width - 60), height // 2), 25, (0, 0, 255), -1)
        image[:48, :48] = 10 * k
        image[:48, -48:] = 100 + 100 * camera
        writer.write(image)
    writer.release()
    return path


def decode_frame(image: np.ndarray) -> tuple[int, int]:
    """``(frame index, camera)`` written by :func:`write_video` (MJPG is lossy, blocks are not)."""
    k = int(round(image[8:40, 8:40].mean() / 10))
    camera = int(round((image[8:40, -40:-8].mean() - 100) / 100))
    return k, camera


def write_videos(
    folder: Path, n_frames: int = N_FRAMES, fps: float = FPS
) -> tuple[Path, Path, Path]:
    """``(left.avi, right.avi, calibration.yml)`` in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    left = write_video(folder / "cam_left.avi", n_frames, fps, camera=0)
    right = write_video(folder / "cam_right.avi", n_frames, fps, camera=1)
    calibration = folder / "calibration.yml"
    write_calibration(calibration, live_rig())
    return left, right, calibration


def reader_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("cuetrack-camera")]


@pytest.fixture
def videos(tmp_path: Path) -> tuple[Path, Path, Path]:
    return write_videos(tmp_path / "videos")


def test_every_frame_paired_without_realtime(videos):
    left, right, _ = videos
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=False), live_rig()
    )
    assert isinstance(source, Source)
    assert (source.fps, source.name, source.max_skew_s) == (FPS, "cam_left+cam_right", 0.5 / FPS)
    frames = list(source)
    assert [f.index for f in frames] == list(range(N_FRAMES))
    np.testing.assert_allclose([f.timestamp for f in frames], np.arange(N_FRAMES) / FPS)
    for frame in frames:
        assert isinstance(frame, Frame) and frame.n_cameras == 2
        assert [decode_frame(image) for image in frame.images] == [
            (frame.index, 0),
            (frame.index, 1),
        ]
        assert all(
            image.shape == (HEIGHT, WIDTH, 3) and image.dtype == np.uint8 for image in frame.images
        )
    assert (source.delivered_frames, source.dropped_frames, source.unpaired_frames) == (
        N_FRAMES,
        0,
        0,
    )
    assert source.grabbed_frames == (N_FRAMES, N_FRAMES)
    assert "end of video" in source.end_reason
    assert "20 frames delivered; dropped 0" in source.live_report()
    assert reader_threads() == []


def test_realtime_drops_frames_for_a_slow_consumer_and_counts_them(videos):
    left, right, _ = videos
    # a buffer a quarter of the clip: a consumer 2.5 times too slow overflows it
    config = CameraSourceConfig(devices=[str(left), str(right)], realtime=True, buffer_frames=5)
    source = CameraSource(config, live_rig())
    frames = []
    for frame in source:
        frames.append((frame.index, frame.timestamp, [decode_frame(i) for i in frame.images]))
        time.sleep(2.5 / FPS)  # the "tracker" needs 2.5 frame periods per frame
    delivered = len(frames)
    assert 3 <= delivered < N_FRAMES
    assert [f[0] for f in frames] == list(range(delivered))
    # the latest frames, paired: the same video frame from both cameras, at its own time
    for _, t, decoded in frames:
        k = decoded[0][0]
        assert decoded == [(k, 0), (k, 1)]
        assert t == pytest.approx(k / FPS)
    assert np.all(np.diff([f[1] for f in frames]) > 0)
    assert source.dropped_frames > 0
    # every grabbed frame is delivered, dropped or unpaired
    accounted = 2 * delivered + source.dropped_frames + source.unpaired_frames
    assert accounted == sum(source.grabbed_frames) == 2 * N_FRAMES
    assert f"dropped {source.dropped_frames} " in source.live_report()


def test_realtime_replays_video_files_on_their_clock(tmp_path):
    left, right, _ = write_videos(tmp_path, n_frames=10, fps=40.0)
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=True), live_rig()
    )
    started = time.monotonic()
    count = sum(1 for _ in source)
    elapsed = time.monotonic() - started
    assert elapsed >= 0.9 * 9 / 40.0  # the last frame is not delivered before its time
    assert 1 <= count <= 10
    assert 2 * count + source.dropped_frames + source.unpaired_frames == 20


def test_pairs_by_capture_time_and_counts_unpaired(tmp_path):
    left = write_video(tmp_path / "slow.avi", n_frames=10, fps=10.0, camera=0)
    right = write_video(tmp_path / "fast.avi", n_frames=20, fps=20.0, camera=1)
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=False, max_skew_s=0.01),
        live_rig(),
    )
    frames = list(source)
    assert len(frames) == 10
    for frame in frames:
        (k_left, _), (k_right, _) = (decode_frame(i) for i in frame.images)
        assert k_right == 2 * k_left  # 10 fps frame k is at the time of 20 fps frame 2k
        assert frame.timestamp == pytest.approx(k_left / 10.0)
    # the odd frames of the 20 fps video, and its last one if it was read before the end
    assert source.unpaired_frames in (9, 10)
    assert source.dropped_frames == 0
    assert 2 * len(frames) + source.unpaired_frames == sum(source.grabbed_frames)


def test_ends_with_the_shorter_video(tmp_path):
    left = write_video(tmp_path / "a.avi", n_frames=12, camera=0)
    right = write_video(tmp_path / "b.avi", n_frames=8, camera=1)
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=False), live_rig()
    )
    assert len(list(source)) == 8
    assert "b.avi" in source.end_reason
    assert reader_threads() == []


def test_stopping_early_or_interrupt_stops_the_readers(videos):
    left, right, _ = videos
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=False), live_rig()
    )
    for frame in source:
        if frame.index == 3:
            break
    assert reader_threads() == []
    assert source.delivered_frames == 4

    def interrupted() -> None:
        for frame in source:
            if frame.index == 2:
                raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted()
    assert reader_threads() == []
    # a new iteration reopens the files: the source is reusable
    assert len(list(source)) == N_FRAMES


def _one_line(error: BaseException) -> str:
    text = str(error)
    assert "\n" not in text
    return text


def test_a_camera_index_that_does_not_open():
    with pytest.raises(DataError) as err:
        CameraSource(CameraSourceConfig(devices=[97, 98]), live_rig())
    text = _one_line(err.value)
    assert "camera index 97" in text and "source.devices[0]" in text and "does not open" in text


def test_missing_corrupt_and_wrong_size_videos(videos, tmp_path):
    left, right, _ = videos
    with pytest.raises(DataError, match="not found") as err:
        CameraSource(
            CameraSourceConfig(devices=[str(left), str(tmp_path / "nope.avi")]), live_rig()
        )
    assert "nope.avi" in _one_line(err.value)
    garbage = tmp_path / "garbage.avi"
    garbage.write_bytes(b"this is not a video" * 50)
    with pytest.raises(DataError, match="cannot be opened as a video") as err:
        CameraSource(CameraSourceConfig(devices=[str(garbage), str(right)]), live_rig())
    assert "garbage.avi" in _one_line(err.value)
    small = write_video(tmp_path / "small.avi", n_frames=3, size=(160, 120))
    with pytest.raises(DataError) as err:
        CameraSource(CameraSourceConfig(devices=[str(left), str(small)]), live_rig())
    text = _one_line(err.value)
    assert "small.avi" in text and "160x120" in text and "320x240" in text


def test_device_list_must_match_the_rig(videos):
    left, right, _ = videos
    with pytest.raises(ConfigError, match="at least 2"):
        CameraSource(CameraSourceConfig(devices=[str(left)]), live_rig())
    three = Rig(
        live_rig().cameras * 1 + (live_rig().cameras[0],),
        np.stack([np.eye(3)] * 3),
        np.array([[0, 0, 0], [-0.2, 0, 0], [-0.4, 0, 0]], dtype=float),
    )
    with pytest.raises(ConfigError, match="source.cameras"):
        CameraSource(CameraSourceConfig(devices=[str(left), str(right)]), three)
    with pytest.raises(ConfigError, match="cannot be mixed"):
        CameraSource(CameraSourceConfig(devices=[str(left), 0]), live_rig())


def _compose(overrides: list[str]):
    prepare_plugins()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        return compose(config_name="track", overrides=overrides)


def test_config_group_selects_cameras_and_builds_the_source(videos, tmp_path):
    left, right, calibration = videos
    assert _compose([]).source.kind == "sequence"
    default = _compose(["source=cameras"]).source
    assert (default.kind, list(default.devices), default.realtime) == ("cameras", [0, 1], True)
    cfg = _compose(
        [
            "source=cameras",
            f"source.devices=[{left},{right}]",
            f"source.calibration={calibration}",
            "source.realtime=false",
        ]
    )
    source = open_camera_source(cfg.source, load_rig)
    assert source.devices == (str(left), str(right)) and not source.realtime
    assert len(list(source)) == N_FRAMES
    # relative paths resolve against the caller's directory
    relative = _compose(
        [
            "source=cameras",
            "source.devices=[cam_left.avi,cam_right.avi]",
            "source.calibration=calibration.yml",
            "source.realtime=false",
        ]
    )
    source = open_camera_source(relative.source, load_rig, resolve=lambda p: left.parent / p)
    assert source.devices == (str(left), str(right))


def test_config_errors_are_one_line(videos, tmp_path):
    left, right, _ = videos
    cfg = _compose(["source=cameras", f"source.devices=[{left},{right}]"])
    # required, never guessed: not even from a calibration.yml where the paths resolve
    with pytest.raises(ConfigError, match="source.calibration is required") as err:
        open_camera_source(cfg.source, load_rig, resolve=lambda p: left.parent / p)
    assert "source.calibration=PATH" in _one_line(err.value)
    cfg = _compose(
        [
            "source=cameras",
            f"source.devices=[{left},{right}]",
            f"source.calibration={tmp_path}/x.yml",
        ]
    )
    with pytest.raises(ConfigError, match="not found"):
        open_camera_source(cfg.source, load_rig)
    with pytest.raises(CuetrackError):
        CameraSource(
            CameraSourceConfig(devices=[str(left), str(right)], max_skew_s=-1.0), live_rig()
        )


def test_a_stream_is_stamped_by_the_clock_and_ends_when_it_falls_silent(videos, caplog):
    # file:// URLs take the camera/stream path: no pacing, time.monotonic stamps, and a stream
    # that stops delivering ends the session after frame_timeout_s, with a warning.
    left, right, _ = videos
    config = CameraSourceConfig(
        devices=[f"file://{left}", f"file://{right}"],
        realtime=True,
        frame_timeout_s=0.3,
        max_skew_s=1.0,  # the two streams race through their files: any two frames pair
    )
    source = CameraSource(config, live_rig())
    assert not source.timestamps_are_media_time and source.name.startswith("cameras ")
    started = time.monotonic()
    with caplog.at_level("WARNING", logger="cuetrack.io.live"):
        frames = list(source)
    elapsed = time.monotonic() - started
    assert len(frames) >= 1
    times = [f.timestamp for f in frames]
    assert 0 <= times[0] and np.all(np.diff(times) > 0) and times[-1] < elapsed
    assert elapsed >= 0.3
    assert "no frame for 0.3 s" in source.end_reason
    assert any("no frame for 0.3 s" in r.getMessage() for r in caplog.records)
    assert 2 * len(frames) + source.dropped_frames + source.unpaired_frames == 2 * N_FRAMES
    assert reader_threads() == []


def write_image_folder(folder: Path, n_frames: int, camera: int) -> Path:
    """Frames of :func:`write_video` as PNG files ``000000.png ...`` (lossless)."""
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n_frames):
        image = np.full((HEIGHT, WIDTH, 3), 40, np.uint8)
        image[:48, :48] = 10 * k
        image[:48, -48:] = 100 + 100 * camera
        cv2.imwrite(str(folder / f"{k:06d}.png"), image)
    return folder


def test_image_folders_stand_in_for_cameras_on_their_clock(tmp_path):
    n, fps = 12, 40.0
    left = write_image_folder(tmp_path / "left", n, camera=0)
    right = write_image_folder(tmp_path / "right", n, camera=1)
    (left / "notes.txt").write_text("not an image")  # ignored
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=True, fps=fps), live_rig()
    )
    assert source.fps == fps and source.name == "left+right"
    started = time.monotonic()
    frames = list(source)
    elapsed = time.monotonic() - started
    assert elapsed >= 0.9 * (n - 1) / fps  # paced: not faster than the folder's frame rate
    assert [[decode_frame(i) for i in f.images] for f in frames] == [
        [(k, 0), (k, 1)] for k in range(n)
    ]
    np.testing.assert_allclose([f.timestamp for f in frames], np.arange(n) / fps)
    assert source.dropped_frames == 0
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DataError, match="without readable images"):
        CameraSource(CameraSourceConfig(devices=[str(left), str(empty)], fps=fps), live_rig())


def test_loop_starts_files_over_with_increasing_times(videos):
    left, right, _ = videos
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=False, loop=True), live_rig()
    )
    frames = []
    for frame in source:
        frames.append(frame)
        if len(frames) == 2 * N_FRAMES + 5:
            break
    decoded = [decode_frame(f.images[0])[0] for f in frames]
    assert decoded == [i % N_FRAMES for i in range(len(frames))]
    np.testing.assert_allclose([f.timestamp for f in frames], np.arange(len(frames)) / FPS)
    assert reader_threads() == []
    with pytest.raises(ConfigError, match="source.loop"):
        CameraSource(CameraSourceConfig(devices=[0, 1], loop=True), live_rig())


def test_a_slow_step_now_and_then_loses_nothing_with_the_buffer(tmp_path):
    # A consumer that keeps up on average (a quarter period per frame) but takes three frame
    # periods once: a one-frame buffer loses frames there, the default buffer does not.
    left, right, _ = write_videos(tmp_path, n_frames=16, fps=40.0)
    counts = {}
    for buffer in (1, 5):
        source = CameraSource(
            CameraSourceConfig(devices=[str(left), str(right)], buffer_frames=buffer), live_rig()
        )
        for frame in source:
            time.sleep((3.0 if frame.index == 4 else 0.25) / 40.0)
            source.estimate_done(frame.index)
        counts[buffer] = (source.delivered_frames, source.dropped_frames, source.latencies_s)
    assert counts[1][1] > 0
    delivered, dropped, latencies = counts[5]
    assert (delivered, dropped) == (16, 0)
    assert len(latencies) == 16 and min(latencies) >= 0
    # the slow step delays the frames queued behind it by up to its length
    assert max(latencies) >= 2.0 / 40.0
    with pytest.raises(ConfigError, match="buffer_frames"):
        CameraSource(
            CameraSourceConfig(devices=[str(left), str(right)], buffer_frames=0), live_rig()
        )


def test_first_frame_leaves_the_session_at_the_start(videos):
    left, right, _ = videos
    source = CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=False), live_rig()
    )
    first = source.first_frame()
    assert [decode_frame(i) for i in first.images] == [(0, 0), (0, 1)]
    assert [decode_frame(f.images[0])[0] for f in source] == list(range(N_FRAMES))
    assert "baseline 0.200 m" in source.start_line()


def test_the_buffer_is_a_time_by_default(tmp_path):
    # A slow step takes a time (a face search: several frame periods), whatever the frame rate.
    for fps in (6.0, 40.0):
        left, right, _ = write_videos(tmp_path / f"{fps:g}", n_frames=2, fps=fps)
        source = CameraSource(CameraSourceConfig(devices=[str(left), str(right)]), live_rig())
        assert source.buffer_frames == round(CameraSourceConfig().buffer_s * fps)
        half = CameraSourceConfig(devices=[str(left), str(right)], buffer_s=0.5, buffer_frames=3)
        assert CameraSource(half, live_rig()).buffer_frames == 3  # frames, when given, win
    with pytest.raises(ConfigError, match="buffer_s"):
        CameraSource(CameraSourceConfig(devices=[str(left), str(right)], buffer_s=-1), live_rig())
