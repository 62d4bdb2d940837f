"""Fuzzing the parsers of user files: any input gives a value or a one-line CuetrackError.

``read_calibration`` (OpenCV FileStorage YAML), ``read_timestamps``, ``read_groundtruth`` and
``read_tracks`` get random bytes, YAML- or CSV-shaped text built from the tokens their formats use,
and structured mutations of valid files (NaN, wrong shapes, missing keys, huge numbers). Anything
but a result or :class:`~cuetrack.errors.CuetrackError` is a bug (it would reach the user as a
traceback), and so is a hang: OpenCV's YAML parser used to loop forever on some malformed files.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cuetrack.errors import CuetrackError
from cuetrack.geometry.rig import Rig
from cuetrack.io.calibration import read_calibration
from cuetrack.io.groundtruth import GroundTruth, read_groundtruth
from cuetrack.io.timestamps import read_timestamps
from cuetrack.io.tracks import read_tracks

FUZZ = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,  # the same examples every run: a CI failure can be reproduced
    database=None,  # nothing written into the working tree
    suppress_health_check=[HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """One folder whose files every example overwrites (a function-scoped tmp_path would not be
    reset between hypothesis examples anyway)."""
    return tmp_path_factory.mktemp("fuzz")


def outcome(read: Callable[[Path], object], path: Path, data: bytes) -> object | CuetrackError:
    """Write ``data`` to ``path`` and read it: the value, or the CuetrackError raised.

    Any other exception propagates and fails the test with the input hypothesis found.
    """
    path.write_bytes(data)
    try:
        return read(path)
    except CuetrackError as exc:
        message = str(exc)
        assert "\n" not in message and "\r" not in message, repr(message)
        assert message.startswith(str(path)), message  # names the file
        return exc


# ----------------------------------------------------------------------------------------------
# calibration.yml

VALID = {
    "image_width": "320",
    "image_height": "240",
    "K1": (3, 3, [300.0, 0.0, 159.5, 0.0, 300.0, 119.5, 0.0, 0.0, 1.0]),
    "D1": (1, 5, [0.0] * 5),
    "K2": (3, 3, [310.0, 0.0, 160.0, 0.0, 310.0, 120.0, 0.0, 0.0, 1.0]),
    "D2": (1, 5, [0.01, 0.0, 0.0, 0.0, 0.0]),
    "R": (3, 3, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
    "T": (3, 1, [-0.2, 0.0, 0.0]),
}
YAML_TOKENS = [
    "%YAML:1.0\n", "---\n", "K1: ", "R: ", "T3: ", "image_width: ", "!!opencv-matrix\n",
    "   rows: 3\n", "   cols: 3\n", "   rows: -1\n", "   cols: 0\n", "   dt: d\n", "   dt: u\n",
    "   dt: 3d\n", "   dt: z\n", "   data: [ 1., 2., 3. ]\n", "   data: [ .Nan, .Inf ]\n",
    "   data: ", "[", "]", "{", "}", ":", ",", "\n", "   ", "\t", "- ", "3.5", "-5", "1e400",
    "0x10", '"text"', "&a ", "*a ", "!!binary ", "# comment\n", "\\u0000", "é",
]  # fmt: skip


def number_text(value: float) -> str:
    return {math.inf: ".Inf", -math.inf: "-.Inf"}.get(
        value, ".Nan" if math.isnan(value) else repr(value)
    )


def calibration_text(entries: dict[str, object]) -> str:
    """OpenCV FileStorage YAML of ``entries``: a scalar is written as is, (rows, cols, data) as
    an ``!!opencv-matrix`` (rows/cols need not match the data: that is one of the mutations)."""
    lines = ["%YAML:1.0", "---"]
    for key, value in entries.items():
        if isinstance(value, tuple):
            rows, cols, data = value
            lines += [
                f"{key}: !!opencv-matrix",
                f"   rows: {rows}",
                f"   cols: {cols}",
                "   dt: d",
                f"   data: [ {', '.join(number_text(v) for v in data)} ]",
            ]
        else:
            lines.append(f"{key}: {value}")
    return "\n".join(lines) + "\n"


odd_numbers = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -1.0, 1e300, 1e-300, 7.5])


@st.composite
def mutated_calibration(draw) -> str:
    entries: dict[str, object] = dict(VALID)
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(sorted(entries) or ["K1"]))
        kind = draw(st.sampled_from(["drop", "number", "shape", "scalar", "size", "extra_camera"]))
        value = entries.get(key)
        if kind == "drop":
            entries.pop(key, None)
        elif kind == "number" and isinstance(value, tuple) and value[2]:
            # (a "shape" mutation before may have left no data to mutate)
            rows, cols, data = value
            data = list(data)
            data[draw(st.integers(0, len(data) - 1))] = draw(odd_numbers)
            entries[key] = (rows, cols, data)
        elif kind == "shape" and isinstance(value, tuple):
            rows, cols = draw(st.integers(-1, 4)), draw(st.integers(-1, 4))
            keep = draw(st.booleans())
            entries[key] = (rows, cols, value[2] if keep else [1.0] * max(rows * cols, 0))
        elif kind == "scalar":
            entries[key] = draw(
                st.sampled_from(["3", "-2", "1.5", "nan", '"K"', "[1, 2]", "{a: 1}", ""])
            )
        elif kind == "size":
            entries[draw(st.sampled_from(["image_width", "image_height"]))] = draw(
                st.sampled_from(["0", "-640", "640.5", "1e400", ".nan", '"640"', "99999999999"])
            )
        else:
            entries["K4"] = VALID["K1"]  # camera 4 without camera 3
    return calibration_text(entries)


def check_calibration(result: object) -> None:
    if isinstance(result, Rig):
        for camera in result.cameras:
            assert np.all(np.isfinite(camera.K)) and camera.width > 0 and camera.height > 0
        assert np.all(np.isfinite(result.R)) and np.all(np.isfinite(result.T))


def test_a_valid_calibration_reads(scratch):
    rig = outcome(read_calibration, scratch / "calibration.yml", calibration_text(VALID).encode())
    assert isinstance(rig, Rig) and rig.n_cameras == 2


@FUZZ
@given(data=st.binary(max_size=200), header=st.booleans())
def test_calibration_random_bytes(scratch, data, header):
    prefix = b"%YAML:1.0\n" if header else b""
    check_calibration(outcome(read_calibration, scratch / "calibration.yml", prefix + data))


@FUZZ
@given(tokens=st.lists(st.sampled_from(YAML_TOKENS), max_size=40))
def test_calibration_yaml_shaped_text(scratch, tokens):
    text = "".join(tokens).encode()
    check_calibration(outcome(read_calibration, scratch / "calibration.yml", text))


@FUZZ
@given(text=mutated_calibration())
def test_calibration_structured_mutations(scratch, text):
    result = outcome(read_calibration, scratch / "calibration.yml", text.encode())
    check_calibration(result)
    if "nan" in text.lower() and isinstance(result, Rig):
        pytest.fail(f"a calibration with NaN was accepted:\n{text}")


@pytest.mark.parametrize(
    "text",
    [
        "%YAML:1.0\n t: d\n3.5-\n",  # looped forever inside cv2.FileStorage (OpenCV 4.x)
        "%YAML:1.0\n\x8f\xff: 1\n",  # a key name that is not UTF-8
    ],
    ids=["opencv-hang", "non-utf8-key"],
)
def test_calibration_inputs_found_by_fuzzing(scratch, text):
    result = outcome(read_calibration, scratch / "calibration.yml", text.encode("latin-1"))
    assert isinstance(result, CuetrackError)


# ----------------------------------------------------------------------------------------------
# CSV files

cells = st.one_of(
    st.integers(-3, 12).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(
        ["", " ", "nan", "inf", "-0", "1_000", "1e400", "9" * 30, "0x1", "a", '"', "\x00", "é"]
    ),
)


@st.composite
def csv_text(draw, columns: list[str]) -> bytes:
    """A header (the right columns, shuffled, dropped or extended) and rows of odd cells."""
    header = list(draw(st.permutations(columns)))
    if draw(st.booleans()):
        header = header[: draw(st.integers(0, len(header)))] + draw(
            st.lists(st.sampled_from(["r", "q", "x", ""]), max_size=2)
        )
    if draw(st.booleans()):
        header = list(columns)  # often the real header, so the rows get parsed
    rows = draw(
        st.lists(
            st.lists(cells, min_size=max(len(header) - 1, 0), max_size=len(header) + 1), max_size=8
        )
    )
    sep = draw(st.sampled_from([",", ",", ";", "\t"]))
    newline = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    text = newline.join(sep.join(row) for row in [header, *rows])
    return (draw(st.sampled_from(["", "\ufeff"])) + text).encode("utf-8", errors="surrogatepass")


@st.composite
def plausible_rows(draw, columns: list[str]) -> bytes:
    """Well-formed CSV of numbers, some of them out of range (huge frames, NaN, repeats)."""
    numbers = st.one_of(
        st.integers(-2, 6),
        st.integers(2**62, 2**70),
        st.floats(allow_nan=True, allow_infinity=True),
    )
    rows = draw(
        st.lists(st.lists(numbers, min_size=len(columns), max_size=len(columns)), max_size=8)
    )
    return ("\n".join(",".join(map(str, row)) for row in [columns, *rows]) + "\n").encode()


def check_timestamps(result: object) -> None:
    if isinstance(result, np.ndarray):
        assert result.dtype == np.float64 and result.ndim == 1 and len(result) >= 1
        assert np.all(np.isfinite(result)) and np.all(np.diff(result) > 0)


def check_groundtruth(result: object) -> None:
    if isinstance(result, GroundTruth):
        assert np.all(np.isfinite(result.xyz)) and np.all(result.frames >= 0)
        assert np.all(np.diff(result.frames) > 0)


def check_tracks(result: object) -> None:
    if isinstance(result, dict):
        n = {len(column) for column in result.values()}
        assert len(n) == 1 and result["frame"].dtype == np.int64


PARSERS = {
    "timestamps": (read_timestamps, "timestamps.csv", ["frame", "t"], check_timestamps),
    "groundtruth": (
        read_groundtruth,
        "groundtruth.csv",
        ["frame", "x", "y", "z", "r"],
        check_groundtruth,
    ),
    "tracks": (
        read_tracks,
        "tracks.csv",
        ["frame", "t", "x", "y", "z", "state", "n_eff"],
        check_tracks,
    ),
}


@pytest.mark.parametrize("name", sorted(PARSERS))
def test_csv_random_bytes(scratch, name):
    read, file, _, check = PARSERS[name]

    @FUZZ
    @given(data=st.binary(max_size=200))
    def fuzz(data: bytes) -> None:
        check(outcome(read, scratch / file, data))

    fuzz()


@pytest.mark.parametrize("name", sorted(PARSERS))
def test_csv_shaped_text(scratch, name):
    read, file, columns, check = PARSERS[name]

    @FUZZ
    @given(data=st.one_of(csv_text(columns), plausible_rows(columns)))
    def fuzz(data: bytes) -> None:
        check(outcome(read, scratch / file, data))

    fuzz()
