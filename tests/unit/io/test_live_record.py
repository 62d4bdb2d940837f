"""RecordingSource (``record=DIR``): a live session saved as a sequence folder that reads back."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.io.calibration import read_calibration
from cuetrack.io.live import CameraSource
from cuetrack.io.live_config import CameraSourceConfig
from cuetrack.io.live_record import RecordingSource, sigint_deferred
from cuetrack.io.sequence import SequenceFolder, check_sequence

from .test_live import FPS, N_FRAMES, live_rig, write_videos


@pytest.fixture
def videos(tmp_path):
    return write_videos(tmp_path / "videos")


def _camera_source(videos, realtime: bool) -> CameraSource:
    left, right, _ = videos
    # buffer_frames=5: a quarter of the clip, so a consumer 2.5 times too slow drops frames
    return CameraSource(
        CameraSourceConfig(devices=[str(left), str(right)], realtime=realtime, buffer_frames=5),
        live_rig(),
    )


def test_recording_reads_back_frame_for_frame(videos, tmp_path):
    out = tmp_path / "session"
    recording = RecordingSource(_camera_source(videos, realtime=False), out)
    delivered = [(f.index, f.timestamp, tuple(i.copy() for i in f.images)) for f in recording]
    assert recording.recorded_frames == len(delivered) == N_FRAMES
    assert recording.dropped_frames == 0  # the live source's counters show through
    check_sequence(out)
    replay = SequenceFolder(out)
    assert len(replay) == N_FRAMES and replay.fps == FPS
    assert replay.name == "cam_left+cam_right"
    np.testing.assert_allclose(replay.timestamps, np.arange(N_FRAMES) / FPS)
    for (index, _, images), frame in zip(delivered, replay):
        assert frame.index == index
        for got, want in zip(frame.images, images):
            np.testing.assert_array_equal(got, want)  # PNG: the frames exactly as tracked
    np.testing.assert_allclose(read_calibration(out).cameras[1].K, live_rig().cameras[1].K)


def test_realtime_recording_holds_the_delivered_frames_only(videos, tmp_path):
    out = tmp_path / "session"
    recording = RecordingSource(_camera_source(videos, realtime=True), out)
    times = []
    for frame in recording:
        times.append(frame.timestamp)
        time.sleep(2.5 / FPS)
    assert recording.dropped_frames > 0
    assert recording.recorded_frames == len(times) < N_FRAMES
    check_sequence(out)
    replay = SequenceFolder(out)
    assert len(replay) == len(times)
    # relative to the first frame, gaps where frames were dropped
    np.testing.assert_allclose(replay.timestamps, np.array(times) - times[0])


def test_refuses_a_non_empty_folder_unless_overwrite(videos, tmp_path):
    out = tmp_path / "session"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    with pytest.raises(DataError, match="overwrite=true") as err:
        RecordingSource(_camera_source(videos, realtime=False), out)
    assert "\n" not in str(err.value) and str(out) in str(err.value)
    recording = RecordingSource(_camera_source(videos, realtime=False), out, overwrite=True)
    assert sum(1 for _ in recording) == N_FRAMES
    assert len(SequenceFolder(out)) == N_FRAMES
    file = tmp_path / "file"
    file.write_text("x")
    with pytest.raises(DataError, match="not a folder"):
        RecordingSource(_camera_source(videos, realtime=False), file)


def test_interrupted_recording_is_closed_and_readable(videos, tmp_path):
    out = tmp_path / "session"
    recording = RecordingSource(_camera_source(videos, realtime=False), out)

    def track_until_ctrl_c() -> None:
        for frame in recording:
            if frame.index == 4:
                raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        track_until_ctrl_c()
    check_sequence(out)
    assert len(SequenceFolder(out)) == 5 == recording.recorded_frames


def test_max_frames_records_exactly_the_frames_tracked(videos, tmp_path):
    out = tmp_path / "session"
    recording = RecordingSource(_camera_source(videos, realtime=False), out, max_frames=7)
    assert sum(1 for _ in recording) == 7
    assert len(SequenceFolder(out)) == 7


def test_records_a_sequence_folder_source_too(videos, tmp_path):
    first = tmp_path / "first"
    assert (
        sum(1 for _ in RecordingSource(_camera_source(videos, realtime=False), first)) == N_FRAMES
    )
    copy = tmp_path / "copy"
    recording = RecordingSource(SequenceFolder(first), copy)
    assert not hasattr(recording, "dropped_frames")  # not a live source
    frames = list(recording)
    assert len(frames) == N_FRAMES == len(SequenceFolder(copy))
    for a, b in zip(SequenceFolder(first), SequenceFolder(copy)):
        np.testing.assert_array_equal(a.images[0], b.images[0])


def test_ctrl_c_waits_until_a_frame_is_written_whole():
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("a SIGINT handler other than Python's is installed")
    finished = []
    with pytest.raises(KeyboardInterrupt):
        with sigint_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)  # where the signal would have interrupted the write
            finished.append(True)
    assert finished == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with sigint_deferred():  # no Ctrl-C: nothing raised
        finished.append(True)
    assert finished == [True, True]
