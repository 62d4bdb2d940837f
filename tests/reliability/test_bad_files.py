"""Bad files through the installed ``cuetrack-track``: what the user sees, and that nothing is lost.

Every case runs ``cuetrack-track sequence=<broken copy> tracker=triangulation_kalman
output=<file> overwrite=true`` where ``<file>`` already holds a sentinel (an earlier run's
results). A file the run cannot use must stop it with exit 2 and one ``cuetrack:`` line naming
the file and the problem, before the sentinel is touched; a file that is still usable gives one
``cuetrack: warning:`` line and a complete tracks.csv. (Cases already covered by
tests/integration/test_track_cli.py are not repeated: missing calibration or key, wrong matrix
shape, frame-count mismatch, unreadable image, empty folder, unknown tracker or key.)

The cases are independent processes, so they are started together when the module's first test
needs one, and each test waits for its own.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.errors import DataError
from cuetrack.interfaces import Estimate
from cuetrack.io.tracks import TracksWriter, read_tracks

from .conftest import HEIGHT, WIDTH, Run, command, copy_sequence, environment, head_at

SENTINEL = "frame,t,x,y,z\n0,0.0,1.0,2.0,3.0\n"  # an earlier run's results


# ----------------------------------------------------------------------------------------------
# breaking a copy of a sequence


def rewrite_calibration(seq: Path, **changes: Callable[[np.ndarray], np.ndarray]) -> None:
    """Rewrite ``calibration.yml`` with ``changes[key](matrix)`` in place of some matrices."""
    path = str(seq / "calibration.yml")
    storage = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    sizes = {key: int(storage.getNode(key).real()) for key in ("image_width", "image_height")}
    matrices = {key: storage.getNode(key).mat() for key in ("K1", "D1", "K2", "D2", "R", "T")}
    storage.release()
    storage = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    for key, value in sizes.items():
        storage.write(key, value)
    for key, matrix in matrices.items():
        storage.write(key, changes[key](matrix.copy()) if key in changes else matrix)
    storage.release()


def set_entry(row: int, col: int, value: float) -> Callable[[np.ndarray], np.ndarray]:
    def change(matrix: np.ndarray) -> np.ndarray:
        matrix[row, col] = value
        return matrix

    return change


def write(name: str, text: str) -> Callable[[Path], None]:
    return lambda seq: (seq / name).write_text(text)


def resize_images(camera: str, which: slice) -> Callable[[Path], None]:
    def change(seq: Path) -> None:
        for path in sorted((seq / camera).iterdir())[which]:
            cv2.imwrite(str(path), np.zeros((200, 300, 3), np.uint8))

    return change


def truncate(image: str) -> Callable[[Path], None]:
    def change(seq: Path) -> None:
        data = (seq / image).read_bytes()
        (seq / image).write_bytes(data[: len(data) // 2])

    return change


def corrupt(image: str) -> Callable[[Path], None]:
    """Zero 200 bytes in the middle of a PNG: the size is right, the pixel data's CRC is not."""

    def change(seq: Path) -> None:
        data = bytearray((seq / image).read_bytes())
        middle = len(data) // 2
        data[middle : middle + 200] = bytes(200)
        (seq / image).write_bytes(bytes(data))

    return change


def make_grey(seq: Path) -> None:
    for camera in ("left", "right"):
        for path in (seq / camera).iterdir():
            cv2.imwrite(str(path), cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2GRAY))


def as_short_videos(seq: Path) -> None:
    """Replace the image folders by MJPG videos: left.avi of 6 frames, right.avi of 4."""
    for camera, n_frames in (("left", 6), ("right", 4)):
        writer = cv2.VideoWriter(
            str(seq / f"{camera}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (WIDTH, HEIGHT)
        )
        for path in sorted((seq / camera).iterdir())[:n_frames]:
            writer.write(cv2.imread(str(path)))
        writer.release()
        shutil.rmtree(seq / camera)
    (seq / "timestamps.csv").unlink()


@dataclass(frozen=True)
class Case:
    name: str
    base: str  # "noise" (6 frames) or "face" (8 frames, with ground truth)
    breaks: Callable[[Path], None]
    needles: tuple[str, ...] = ()  # what the one cuetrack: line must say
    overwrite: bool = True


STOPS = [
    Case("calibration_nan", "noise", lambda s: rewrite_calibration(s, K1=set_entry(0, 0, np.nan)),
         ("calibration.yml", "'K1'", "NaN")),
    Case("calibration_singular_K", "noise", lambda s: rewrite_calibration(s, K2=set_entry(0, 0, 0.0)),
         ("calibration.yml", "'K2'", "singular")),
    Case("calibration_R_not_orthonormal", "noise", lambda s: rewrite_calibration(s, R=set_entry(0, 1, 0.2)),
         ("calibration.yml", "'R'", "not a rotation")),
    # This text made OpenCV's own parser loop forever before the YAML syntax check.
    Case("calibration_not_yaml", "noise", write("calibration.yml", "%YAML:1.0\n t: d\n3.5-\n"),
         ("calibration.yml", "cannot be parsed", "line 3")),
    Case("timestamps_non_monotonic", "noise",
         write("timestamps.csv", "frame,t\n0,0.0\n1,0.1\n2,0.3\n3,0.2\n4,0.4\n5,0.5\n"),
         ("timestamps.csv", "line 5", "non-monotonic timestamp t=0.2")),
    Case("timestamps_duplicate", "noise",
         write("timestamps.csv", "frame,t\n0,0.0\n1,0.1\n2,0.1\n3,0.3\n4,0.4\n5,0.5\n"),
         ("timestamps.csv", "line 4", "duplicate timestamp")),
    Case("timestamps_too_few_rows", "noise", write("timestamps.csv", "frame,t\n0,0.0\n1,0.1\n"),
         ("timestamps.csv", "2 rows", "6 frames")),
    Case("images_not_calibrated_size", "noise", resize_images("left", slice(None)),
         ("left/000000.png", "300x200", "320x240")),
    Case("groundtruth_empty", "face", write("groundtruth.csv", ""), ("groundtruth.csv", "empty")),
    Case("groundtruth_bad_cell", "face", write("groundtruth.csv", "frame,x,y,z\n0,0.1,0,1.4\n1,0.1,abc,1.4\n"),
         ("groundtruth.csv", "line 3", "'y'", "'abc'")),
    Case("groundtruth_wrong_delimiter", "face", write("groundtruth.csv", "frame;x;y;z\n0;0.1;0;1.4\n"),
         ("groundtruth.csv", "lacks column")),
    Case("groundtruth_frame_beyond_sequence", "face", write("groundtruth.csv", "frame,x,y,z\n9,0.1,0,1.4\n"),
         ("groundtruth.csv", "frame 9", "8 frames")),
    Case("sequence_yml_bad_fps", "noise", write("sequence.yml", "%YAML:1.0\n---\nfps: -3\n"),
         ("sequence.yml", "'fps'", "positive")),
    # A good sequence, but the output exists and overwrite was not asked for.
    Case("output_exists_without_overwrite", "noise", lambda s: None, ("exists", "overwrite=true"),
         overwrite=False),
]  # fmt: skip

CONTINUES = [
    Case("truncated_png", "face", truncate("left/000003.png")),
    Case("corrupt_png", "noise", corrupt("right/000002.png")),
    Case("image_of_other_size_mid_sequence", "noise", resize_images("right", slice(3, 4))),
    Case("grey_images", "noise", make_grey),
    Case("video_shorter_than_partner", "noise", as_short_videos),
    Case("groundtruth_header_only", "face", write("groundtruth.csv", "frame,x,y,z\n")),
]


@dataclass
class Outcome:
    sequence: Path
    output: Path
    future: Future[subprocess.CompletedProcess]

    @property
    def run(self) -> Run:
        proc = self.future.result()
        return Run(proc.returncode, proc.stdout, proc.stderr)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory, face_sequence, noise_sequence) -> dict[str, Outcome]:
    """Every case, started at once (at most 3 processes at a time)."""
    root = tmp_path_factory.mktemp("bad_files")
    bases = {"face": face_sequence, "noise": noise_sequence}
    pool = ThreadPoolExecutor(max_workers=3)
    started = {}
    for case in STOPS + CONTINUES:
        work = root / case.name
        work.mkdir()
        sequence = copy_sequence(bases[case.base], work / "sequence")
        case.breaks(sequence)
        output = work / "tracks.csv"
        output.write_text(SENTINEL)
        args = [f"sequence={sequence}", "tracker=triangulation_kalman", f"output={output}"]
        args += ["overwrite=true"] if case.overwrite else []
        future = pool.submit(
            subprocess.run,
            command("cuetrack-track", *args),
            capture_output=True,
            text=True,
            env=environment(work / "runs"),
            cwd=work,
            timeout=300,
        )
        started[case.name] = Outcome(sequence, output, future)
    yield started
    pool.shutdown(wait=True)


@pytest.mark.parametrize("case", STOPS, ids=[c.name for c in STOPS])
def test_unusable_file_stops_before_the_output_is_touched(outcomes, case):
    outcome = outcomes[case.name]
    outcome.run.one_line_error(*case.needles)
    assert outcome.output.read_text() == SENTINEL  # the earlier results are intact
    assert not list(outcome.output.parent.glob("runs/**/tracks.csv"))


def continued(outcome: Outcome, n_frames: int) -> dict[str, np.ndarray]:
    """The tracks of a run that went on: one row per frame, replacing the sentinel."""
    tracks = read_tracks(outcome.output)
    assert list(tracks["frame"]) == list(range(n_frames))
    assert f"tracks: {outcome.output}" in outcome.run.stdout
    return tracks


def test_truncated_image_is_skipped_and_the_tracker_predicts_through_it(outcomes):
    outcome = outcomes["truncated_png"]
    outcome.run.one_warning(str(outcome.sequence / "left" / "000003.png"), "cannot be read")
    assert "unreadable images skipped: 1" in outcome.run.stdout
    tracks = continued(outcome, 8)
    # Frame 3 has one camera only: the Kalman filter predicts, and stays on the walking head.
    position = np.array([tracks[k][3] for k in "xyz"])
    assert tracks["state"][3] == "tracking"
    # On the head: within 8 cm, under a head radius. (5 cm before #16's baseline: its near search
    # triangulates frames 0-2 from boxes resized to 56 px, so the velocity the prediction uses
    # after three frames is noisier; 6.0 cm measured here.)
    assert np.linalg.norm(position - head_at(3)) < 0.08, position
    assert "error vs ground truth" in outcome.run.stdout


def test_corrupt_image_is_skipped_with_a_warning(outcomes):
    outcome = outcomes["corrupt_png"]
    outcome.run.one_warning(str(outcome.sequence / "right" / "000002.png"), "cannot be read")
    assert "unreadable images skipped: 1" in outcome.run.stdout
    continued(outcome, 6)


def test_image_of_other_size_mid_sequence_is_skipped_with_a_warning(outcomes):
    outcome = outcomes["image_of_other_size_mid_sequence"]
    outcome.run.one_warning(str(outcome.sequence / "right" / "000003.png"), "300x200", "320x240")
    assert "unreadable images skipped: 1" in outcome.run.stdout
    continued(outcome, 6)


def test_grey_images_are_tracked_with_one_warning(outcomes):
    outcome = outcomes["grey_images"]
    outcome.run.one_warning(str(outcome.sequence / "left" / "000000.png"), "grey images", "colour")
    assert "skipped" not in outcome.run.stdout
    continued(outcome, 6)


def test_video_shorter_than_its_partner_ends_the_sequence_there(outcomes):
    outcome = outcomes["video_shorter_than_partner"]
    outcome.run.one_warning("left.avi has 6 frames but right.avi has 4", "ends after 4")
    continued(outcome, 4)


def test_header_only_groundtruth_is_a_valid_empty_truth(outcomes):
    outcome = outcomes["groundtruth_header_only"]
    assert outcome.run.returncode == 0, outcome.run.stderr
    assert outcome.run.cuetrack_lines == []
    assert "ground truth: header only" in outcome.run.stdout
    assert "nan" not in outcome.run.stdout
    continued(outcome, 8)


def test_exclusive_writer_does_not_replace_a_file_that_appeared_meanwhile(tmp_path):
    """Two runs started in the same second share a Hydra run folder; without overwrite=true the
    second one's tracks.csv is opened exclusively and refuses, instead of truncating the first's."""
    path = tmp_path / "tracks.csv"
    writer = TracksWriter(path, exclusive=True)
    path.write_text(SENTINEL)  # the other run, after our existence check
    estimate = Estimate(np.zeros(3), np.zeros(3), 0.1, "tracking", 10.0)
    with pytest.raises(DataError, match=r"tracks.csv: exists; not overwritten"):
        writer.write(0, 0.0, estimate)
    writer.close()
    assert path.read_text() == SENTINEL
