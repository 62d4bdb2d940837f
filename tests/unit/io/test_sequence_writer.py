"""SequenceWriter: the folder it writes, refusing to overwrite, interrupted writes, misuse."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.geometry.rig import Rig
from cuetrack.io.calibration import read_calibration
from cuetrack.io.sequence import SequenceFolder, SequenceWarning
from cuetrack.io.sequence_meta import read_sequence_meta
from cuetrack.io.sequence_writer import SequenceWriter

from .conftest import frame_images


def test_writes_the_documented_layout(tmp_path, rig):
    path = tmp_path / "out"
    with SequenceWriter(path, rig, 15.0, name="demo", description="a test") as writer:
        for k in range(3):
            writer.write(k, frame_images(k), 10.0 + k * 0.07)
        writer.write_truth(1, [0.1, 0.2, 1.3], 0.09)
        writer.write_truth(2, [0.1, 0.2, 1.4])
    assert sorted(p.name for p in path.iterdir()) == [
        "calibration.yml",
        "groundtruth.csv",
        "left",
        "right",
        "sequence.yml",
        "timestamps.csv",
    ]
    assert sorted(p.name for p in (path / "left").iterdir()) == [
        "000000.png",
        "000001.png",
        "000002.png",
    ]
    assert (path / "timestamps.csv").read_text().splitlines()[:2] == ["frame,t", "0,10.0"]
    assert (path / "groundtruth.csv").read_text().splitlines() == [
        "frame,x,y,z,r",
        "1,0.1,0.2,1.3,0.09",
        "2,0.1,0.2,1.4,",
    ]
    meta = read_sequence_meta(path / "sequence.yml")
    assert (meta.fps, meta.name, meta.description) == (15.0, "demo", "a test")
    np.testing.assert_array_equal(read_calibration(path / "calibration.yml").R, rig.R)
    source = SequenceFolder(path)
    assert len(source) == 3 and np.isnan(source.groundtruth.at(2)[3])


def test_refuses_a_non_empty_folder(tmp_path, rig):
    path = tmp_path / "out"
    path.mkdir()
    (path / "mine.txt").write_text("keep me")
    with pytest.raises(DataError, match="out: output folder exists and is not empty"):
        SequenceWriter(path, rig, 10.0)
    assert sorted(p.name for p in path.iterdir()) == ["mine.txt"]


def test_overwrite_replaces_the_previous_sequence(tmp_path, rig):
    path = tmp_path / "out"
    with SequenceWriter(path, rig, 10.0) as writer:
        for k in range(4):
            writer.write(k, frame_images(k), k)
        writer.write_truth(0, [0, 0, 1])
    with SequenceWriter(path, rig, 10.0, overwrite=True) as writer:
        writer.write(0, frame_images(5), 0.0)
    source = SequenceFolder(path)
    assert len(source) == 1 and source.groundtruth is None
    np.testing.assert_array_equal(next(iter(source)).images[0], frame_images(5)[0])


def test_an_interrupted_recording_is_still_a_sequence(tmp_path, rig):
    path = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        with SequenceWriter(path, rig, 10.0) as writer:
            for k in range(5):
                writer.write(k, frame_images(k), k * 0.1)
                writer.write_truth(k + 1, [0, 0, 1])  # truth runs one frame ahead
                if k == 2:
                    raise KeyboardInterrupt
    assert not path.exists()  # only a complete sequence is renamed into place
    (partial,) = tmp_path.glob("out.partial-*")
    source = SequenceFolder(partial)
    assert len(source) == 3 and source.groundtruth.frames.tolist() == [1, 2]


def test_a_recording_that_commits_on_error_is_at_its_path(tmp_path, rig):
    path = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        with SequenceWriter(path, rig, 10.0, commit_on_error=True) as writer:
            writer.write(0, frame_images(0), 0.0)
            raise KeyboardInterrupt
    assert len(SequenceFolder(path)) == 1 and not list(tmp_path.glob("out.partial-*"))


def test_grey_images_are_accepted(tmp_path, rig):
    grey = frame_images(0)[0][..., 0]
    with SequenceWriter(tmp_path / "out", rig, 10.0) as writer:
        writer.write(0, (grey, grey), 0.0)
    with pytest.warns(SequenceWarning, match="000000.png: grey images"):
        sequence = SequenceFolder(tmp_path / "out")
    np.testing.assert_array_equal(next(iter(sequence)).images[1][..., 2], grey)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda w: w.write(1, frame_images(0), 0.0), "frame_index 1: expected 0"),
        (lambda w: w.write(0, frame_images(0)[:1], 0.0), "need 2 images"),
        (
            lambda w: w.write(0, (frame_images(0)[0], np.zeros((5, 5, 3), np.uint8)), 0.0),
            "right image is 5x5, the rig says 64x48",
        ),
        (lambda w: w.write(0, (frame_images(0)[0], None), 0.0), "no right image"),
        (
            lambda w: (w.write(0, frame_images(0), 1.0), w.write(1, frame_images(1), 1.0)),
            "timestamp 1.0 must be finite and after 1.0",
        ),
        (lambda w: w.write_truth(0, [np.nan, 0, 1]), "ground truth must be finite"),
    ],
)
def test_misuse_is_a_value_error(tmp_path, rig, call, message):
    with (
        SequenceWriter(tmp_path / "out", rig, 10.0) as writer,
        pytest.raises(ValueError, match=message),
    ):
        call(writer)


def test_rejects_bad_rig_and_fps_before_writing(tmp_path, rig):
    bad = Rig(rig.cameras, np.stack([np.eye(3), np.eye(3) * 2]), rig.T)
    with pytest.raises(DataError, match="calibration.yml: key 'R' is not a rotation"):
        SequenceWriter(tmp_path / "a", bad, 10.0)
    with pytest.raises(DataError, match="b: fps must be positive"):
        SequenceWriter(tmp_path / "b", rig, 0.0)
    three = Rig((*rig.cameras, rig.cameras[0]), np.tile(np.eye(3), (3, 1, 1)), np.zeros((3, 3)))
    with pytest.raises(DataError, match="c: a sequence folder holds two cameras"):
        SequenceWriter(tmp_path / "c", three, 10.0)
    assert not list(tmp_path.iterdir())
