"""tracks.csv: writer/reader round trip, per-row flushing, files of other tools, errors."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.interfaces import Estimate
from cuetrack.io.tracks import TRACK_COLUMNS, TracksWriter, read_tracks


def estimates():
    return [
        Estimate.none("detecting"),
        Estimate(
            np.array([0.1, -0.2, 1.5]),
            np.array([0.01, 0.0, -0.02]),
            0.11,
            "tracking",
            312.5,
            {"score": 0.7},
        ),
        Estimate(np.array([0.1 / 3, 0.2, 1.25]), radius=0.1, state="tracking"),
        Estimate.none("lost"),
    ]


def test_round_trip(tmp_path):
    path = tmp_path / "tracks.csv"
    with TracksWriter(path, extra_columns=["score"]) as writer:
        for k, estimate in enumerate(estimates()):
            writer.write(k, k / 15.0, estimate)
    assert path.read_text().splitlines()[0] == ",".join([*TRACK_COLUMNS, "score"])
    got = read_tracks(path)
    assert list(got) == [*TRACK_COLUMNS, "score"]
    assert got["frame"].dtype == np.int64 and got["frame"].tolist() == [0, 1, 2, 3]
    np.testing.assert_array_equal(got["t"], np.arange(4) / 15.0)
    xyz = np.stack([got["x"], got["y"], got["z"]], axis=1)
    np.testing.assert_array_equal(xyz[1:3], [[0.1, -0.2, 1.5], [0.1 / 3, 0.2, 1.25]])
    assert np.all(np.isnan(xyz[[0, 3]]))
    assert got["state"].tolist() == ["detecting", "tracking", "tracking", "lost"]
    np.testing.assert_array_equal(got["n_eff"][:2], [np.nan, 312.5])
    np.testing.assert_array_equal(got["score"], [np.nan, 0.7, np.nan, np.nan])


def test_every_row_is_on_disk_before_close(tmp_path):
    path = tmp_path / "tracks.csv"
    with TracksWriter(path) as writer:
        for k, estimate in enumerate(estimates()[:2]):
            writer.write(k, 0.1 * k, estimate)
        got = read_tracks(writer.partial_path)  # while the writer is still open
        assert got["frame"].tolist() == [0, 1] and got["z"][1] == 1.5
        assert writer.partial_path.name.startswith("tracks.csv.partial-")
        assert not path.exists()  # renamed into place when complete
    assert read_tracks(path)["frame"].tolist() == [0, 1]
    assert [p.name for p in tmp_path.iterdir()] == ["tracks.csv"]


def test_reads_minimal_files_of_other_tools(tmp_path):
    path = tmp_path / "other.csv"
    path.write_text("frame,t,x,y,z,label\n0,0.0,,,,a\n1,0.1,0.5,0.25,2,b\n")
    got = read_tracks(path)
    assert np.all(np.isnan([got["x"][0], got["y"][0], got["z"][0]]))
    np.testing.assert_array_equal([got["x"][1], got["y"][1], got["z"][1]], [0.5, 0.25, 2.0])
    assert got["label"].tolist() == ["a", "b"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "tracks.csv: is empty"),
        ("frame,x,y,z\n0,1,2,3\n", "tracks.csv: header 'frame,x,y,z' lacks column.s. t"),
        ("frame,t,x,y,z\nzero,0,1,2,3\n", "tracks.csv: line 2: column 'frame' must be an integer"),
        (
            "frame,t,x,y,z\n0,0,one,2,3\n",
            "tracks.csv: line 2: column 'x' must be a number, got 'one'",
        ),
        ("frame,t,x,y,z\n0,0,1,2\n", "tracks.csv: line 2: 4 cells, but the header has 5 columns"),
    ],
)
def test_malformed_tracks(tmp_path, text, message):
    path = tmp_path / "tracks.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=message):
        read_tracks(path)


def test_extra_column_may_not_repeat_a_standard_one(tmp_path):
    with pytest.raises(ValueError, match="repeat"):
        TracksWriter(tmp_path / "t.csv", extra_columns=["x"])


def test_unwritable_path_is_a_data_error(tmp_path):
    with pytest.raises(DataError, match="tracks.csv: cannot be written"):
        with TracksWriter(tmp_path / "missing" / "tracks.csv"):
            pass
