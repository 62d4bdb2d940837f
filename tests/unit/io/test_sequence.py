"""SequenceFolder and check_sequence on real generated folders (PNG images and videos)."""

from __future__ import annotations

import gc
import shutil
import tracemalloc

import cv2
import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.interfaces import Frame, Source
from cuetrack.io.calibration import write_calibration
from cuetrack.io.sequence import DEFAULT_FPS, SequenceFolder, SequenceWarning, check_sequence

from .conftest import HEIGHT, WIDTH, frame_images, small_rig


def test_reads_back_what_the_writer_wrote(make_sequence):
    path = make_sequence(n_frames=4, truth=True)
    source = SequenceFolder(path)
    assert isinstance(source, Source)
    assert (len(source), source.name, source.fps, source.description) == (
        4,
        "seq",
        10.0,
        "generated",
    )
    np.testing.assert_allclose(source.timestamps, 0.5 + np.arange(4) / 10.0)
    frames = list(source)
    assert [f.index for f in frames] == [0, 1, 2, 3]
    for frame in frames:
        assert isinstance(frame, Frame) and frame.n_cameras == 2
        for got, want in zip(frame.images, frame_images(frame.index)):
            np.testing.assert_array_equal(got, want)  # PNG is lossless
    assert source.skipped_images == 0
    np.testing.assert_allclose(source.groundtruth.at(2), [0.02, 0.0, 1.0, 0.1])
    np.testing.assert_allclose(source.rig.T, small_rig().T)
    assert list(source)[1].timestamp == frames[1].timestamp  # iterable again


def test_minimal_folder_uses_default_fps_and_folder_name(make_sequence, caplog):
    path = make_sequence(n_frames=3, name="bare")
    (path / "timestamps.csv").unlink()
    (path / "sequence.yml").unlink()
    source = SequenceFolder(path)
    assert (source.name, source.fps, source.groundtruth) == ("bare", DEFAULT_FPS, None)
    np.testing.assert_allclose(source.timestamps, np.arange(3) / DEFAULT_FPS)
    assert "assuming 30 fps" in caplog.text


def test_fps_from_sequence_yml_without_timestamps(make_sequence):
    path = make_sequence(n_frames=3, fps=4.0)
    (path / "timestamps.csv").unlink()
    np.testing.assert_allclose(SequenceFolder(path).timestamps, [0.0, 0.25, 0.5])


def test_images_sorted_by_name_other_files_ignored(make_sequence):
    path = make_sequence(n_frames=3)
    for side in ("left", "right"):
        (path / side / "notes.txt").write_text("not an image")
        (path / side / ".DS_Store").write_bytes(b"\0")
    first = next(iter(SequenceFolder(path)))
    np.testing.assert_array_equal(first.images[0], frame_images(0)[0])


def test_grayscale_and_jpeg_images_become_bgr(make_sequence):
    path = make_sequence(n_frames=2)
    grey = cv2.cvtColor(frame_images(1)[0], cv2.COLOR_BGR2GRAY)
    (path / "left" / "000001.png").unlink()
    cv2.imwrite(str(path / "left" / "000001.pgm"), grey)
    frames = list(SequenceFolder(path))
    image = frames[1].images[0]
    assert image.shape == (HEIGHT, WIDTH, 3) and image.dtype == np.uint8
    np.testing.assert_array_equal(image[..., 0], grey)


def test_corrupt_image_is_none_with_a_warning(make_sequence):
    path = make_sequence(n_frames=3)
    (path / "right" / "000001.png").write_bytes(b"\x89PNG broken")
    source = SequenceFolder(path)
    with pytest.warns(SequenceWarning, match=r"right/000001.png: cannot be read as an image"):
        frames = list(source)
    assert frames[1].images[1] is None and frames[1].images[0] is not None
    assert source.skipped_images == 1
    with pytest.raises(DataError, match=r"right/000001.png: cannot be read as an image"):
        check_sequence(path)


def test_wrong_size_image_mid_sequence(make_sequence):
    path = make_sequence(n_frames=3)
    cv2.imwrite(str(path / "left" / "000002.png"), np.zeros((10, 10, 3), np.uint8))
    source = SequenceFolder(path)
    with pytest.warns(SequenceWarning, match=r"left/000002.png: is 10x10, calibration says 64x48"):
        frames = list(source)
    assert frames[2].images[0] is None and source.skipped_images == 1
    with pytest.raises(
        DataError, match="left/000002.png: image is 10x10 but calibration.yml says 64x48"
    ):
        check_sequence(path)


def test_check_sequence_accepts_a_good_folder(make_sequence):
    path = make_sequence(n_frames=3, truth=True)
    assert check_sequence(path) is None


# --- errors at open ---------------------------------------------------------------------------


def test_missing_folder(tmp_path):
    with pytest.raises(DataError, match="nope: sequence folder not found"):
        SequenceFolder(tmp_path / "nope")


def test_missing_calibration(make_sequence):
    path = make_sequence(n_frames=2)
    (path / "calibration.yml").unlink()
    with pytest.raises(DataError, match="seq: missing calibration.yml"):
        SequenceFolder(path)


def test_bad_calibration_names_the_file(make_sequence):
    path = make_sequence(n_frames=2)
    (path / "calibration.yml").write_text("%YAML:1.0\nimage_width: 64\n")
    with pytest.raises(DataError, match="calibration.yml: missing key 'image_height'"):
        SequenceFolder(path)


@pytest.mark.parametrize("side", ["left", "right"])
def test_missing_camera_folder(make_sequence, side):
    path = make_sequence(n_frames=2)
    shutil.rmtree(path / side)
    with pytest.raises(
        DataError, match=rf"seq: missing folder '{side}/' \(or a video '{side}.<ext>'\)"
    ):
        SequenceFolder(path)


def test_empty_camera_folder(make_sequence):
    path = make_sequence(n_frames=2)
    for f in (path / "left").iterdir():
        f.unlink()
    with pytest.raises(DataError, match="left: holds no images"):
        SequenceFolder(path)


def test_different_frame_counts_pair_by_name_with_a_warning(make_sequence):
    path = make_sequence(n_frames=3)
    (path / "right" / "000002.png").unlink()
    with pytest.warns(SequenceWarning, match=r"paired by file name: right/ lacks 000002.png"):
        source = SequenceFolder(path)
    frames = list(source)
    assert len(frames) == 3 and frames[2].images[1] is None and frames[2].images[0] is not None
    assert source.skipped_images == 0  # a frame the camera lacks is not an unreadable image


def test_different_names_without_a_common_one_still_refused(make_sequence):
    path = make_sequence(n_frames=3)
    for p, name in zip(sorted((path / "right").iterdir())[:2], ("a.png", "b.png")):
        p.rename(p.with_name(name))
    (path / "right" / "000002.png").unlink()
    with pytest.raises(
        DataError, match=r"seq: left/ has 3 frames but right/ has 2 \(frames pair by position\)"
    ):
        SequenceFolder(path)


def test_image_size_differs_from_calibration(make_sequence):
    path = make_sequence(n_frames=2)
    write_calibration(path / "calibration.yml", small_rig(width=80, height=60))
    with pytest.raises(
        DataError, match="left/000000.png: image is 64x48 but calibration.yml says 80x60"
    ):
        SequenceFolder(path)


def test_unreadable_first_images(make_sequence):
    path = make_sequence(n_frames=2)
    for f in (path / "left").iterdir():
        f.write_bytes(b"junk")
    with pytest.raises(
        DataError, match=r"left/000000.png: cannot be read as an image \(first frame\)"
    ):
        SequenceFolder(path)


def test_timestamps_row_count_must_match(make_sequence):
    path = make_sequence(n_frames=3)
    (path / "timestamps.csv").write_text("frame,t\n0,0.0\n1,0.1\n")
    with pytest.raises(DataError, match="timestamps.csv: has 2 rows but the sequence has 3 frames"):
        SequenceFolder(path)


def test_bad_timestamps_at_open(make_sequence):
    path = make_sequence(n_frames=3)
    (path / "timestamps.csv").write_text("frame,t\n0,0.0\n1,0.2\n2,0.1\n")
    with pytest.raises(DataError, match=r"timestamps.csv: line 4 \(frame 2\): non-monotonic"):
        SequenceFolder(path)


def test_groundtruth_beyond_the_sequence(make_sequence):
    path = make_sequence(n_frames=3)
    (path / "groundtruth.csv").write_text("frame,x,y,z\n0,0,0,1\n9,0,0,1\n")
    with pytest.raises(
        DataError, match="groundtruth.csv: frame 9 is beyond the sequence's 3 frames"
    ):
        SequenceFolder(path)


def test_bad_groundtruth_at_open(make_sequence):
    path = make_sequence(n_frames=3)
    (path / "groundtruth.csv").write_text("frame,x,y,z\n0,0,0,1\n0,0,0,1\n")
    with pytest.raises(DataError, match="groundtruth.csv: line 3: duplicate frame 0"):
        SequenceFolder(path)


# --- videos -----------------------------------------------------------------------------------


def write_video(path, n_frames: int, fps: float = 12.0, offset: int = 0) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (WIDTH, HEIGHT))
    assert writer.isOpened()
    for k in range(n_frames):
        writer.write(frame_images(k + offset)[0])
    writer.release()


@pytest.fixture
def video_sequence(tmp_path):
    path = tmp_path / "vid"
    path.mkdir()
    write_calibration(path / "calibration.yml", small_rig())
    return path


def test_video_sequence_fps_from_video(video_sequence):
    write_video(video_sequence / "left.avi", 5)
    write_video(video_sequence / "right.avi", 5, offset=1)
    source = SequenceFolder(video_sequence)
    assert source.is_video and len(source) == 5 and source.fps == pytest.approx(12.0)
    frames = list(source)
    assert len(frames) == 5
    np.testing.assert_allclose(source.timestamps, np.arange(5) / 12.0)
    # MJPG is lossy: compare loosely with what was written
    assert np.mean(np.abs(frames[3].images[1].astype(int) - frame_images(4)[0])) < 20
    check_sequence(video_sequence)


def test_video_shorter_than_its_partner(video_sequence):
    write_video(video_sequence / "left.avi", 6)
    write_video(video_sequence / "right.avi", 4)
    with pytest.warns(
        SequenceWarning,
        match="left.avi has 6 frames but right.avi has 4; the sequence ends after 4",
    ):
        source = SequenceFolder(video_sequence)
    assert len(list(source)) == 4
    with pytest.raises(DataError, match="left.avi has 6 frames but right.avi has 4"):
        check_sequence(video_sequence)


def test_video_that_cannot_be_opened(video_sequence):
    (video_sequence / "left.avi").write_bytes(b"not a video")
    write_video(video_sequence / "right.avi", 2)
    with pytest.raises(DataError, match="left.avi: cannot be opened as a video"):
        SequenceFolder(video_sequence)


def test_two_left_videos_are_ambiguous(video_sequence):
    write_video(video_sequence / "left.avi", 2)
    (video_sequence / "left.mp4").write_bytes(b"")
    write_video(video_sequence / "right.avi", 2)
    with pytest.raises(DataError, match="more than one left video: left.avi, left.mp4"):
        SequenceFolder(video_sequence)


# --- streaming --------------------------------------------------------------------------------


def test_iteration_memory_does_not_grow_with_length(make_sequence):
    source = SequenceFolder(make_sequence(n_frames=200))
    frame_bytes = 2 * WIDTH * HEIGHT * 3

    def peak_after(n_frames: int) -> int:
        gc.collect()
        tracemalloc.start()
        try:
            for count, frame in enumerate(source, start=1):
                assert frame.images[0] is not None
                if count == n_frames:
                    break
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    short, full = peak_after(10), peak_after(200)
    assert short > frame_bytes  # tracemalloc does see the images (the test is not vacuous)
    assert full < short + 4 * frame_bytes, (short, full)  # 200 frames held would be ~3.7 MB
    assert full < 20 * frame_bytes
