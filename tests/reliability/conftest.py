"""Fixtures of the reliability tests: tiny real sequences and the installed ``cuetrack-track``.

Sequences are 320x240 stereo folders written with :class:`SequenceWriter`: random noise (no
face: fast, nothing to track) or the simulator's face photo pasted into both views at known 3D
head positions (both trackers detect and track it).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest

import cuetrack.sim
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io.sequence_writer import SequenceWriter
from cuetrack.vision.face_paste import FaceTemplate, render_head_views, textured_background
from cuetrack.vision.faces import FaceDetector

BIN = Path(sys.executable).parent
FACE = Path(cuetrack.sim.__file__).parent / "assets" / "face.png"
WIDTH, HEIGHT = 320, 240
HEAD_RADIUS = 0.09


def tiny_rig(width: int = WIDTH, height: int = HEIGHT) -> Rig:
    """Two parallel cameras 20 cm apart; a 56 degree horizontal field of view at any size."""
    f = 300.0 * width / WIDTH
    K = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), width, height)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def head_at(i: int) -> np.ndarray:
    """``(3,)`` head centre of frame ``i``: walking right and away, 1.4 m in front of the rig."""
    return np.array([-0.1 + 0.02 * i, 0.0, 1.4 + 0.01 * i])


def write_noise_sequence(
    path: Path, n_frames: int = 6, seed: int = 0, size: tuple[int, int] = (WIDTH, HEIGHT)
) -> Path:
    """``n_frames`` of random noise, ``size`` = (width, height), at 10 fps (no ground truth)."""
    rng = np.random.default_rng(seed)
    width, height = size
    with SequenceWriter(path, tiny_rig(width, height), fps=10.0, name="noise") as writer:
        for i in range(n_frames):
            images = tuple(
                rng.integers(0, 255, (height, width, 3), dtype=np.uint8) for _ in range(2)
            )
            writer.write(i, images, i / 10.0)
    return path


def write_face_sequence(path: Path, n_frames: int = 8) -> Path:
    """A face sequence with ground truth (``groundtruth.csv``) in every frame."""
    photo = cv2.imread(str(FACE))
    template = FaceTemplate.from_photo(photo, FaceDetector().detect(photo)[0], context=0.4)
    rng = np.random.default_rng(7)
    backgrounds = [textured_background(HEIGHT, WIDTH, rng) for _ in range(2)]
    rig = tiny_rig()
    with SequenceWriter(path, rig, fps=10.0, name="pasted") as writer:
        for i in range(n_frames):
            writer.write(
                i, render_head_views(rig, template, head_at(i), HEAD_RADIUS, backgrounds), i / 10.0
            )
            writer.write_truth(i, head_at(i), HEAD_RADIUS)
    return path


@pytest.fixture(scope="session")
def face_sequence(tmp_path_factory) -> Path:
    """8 frames of the pasted face (read-only: copy it before breaking it)."""
    assert FACE.is_file(), f"simulator face asset missing: {FACE}"
    return write_face_sequence(tmp_path_factory.mktemp("face") / "pasted")


@pytest.fixture(scope="session")
def noise_sequence(tmp_path_factory) -> Path:
    """6 frames of noise (read-only: copy it before breaking it)."""
    return write_noise_sequence(tmp_path_factory.mktemp("noise") / "noise")


def copy_sequence(source: Path, target: Path) -> Path:
    shutil.copytree(source, target)
    return target


@dataclass
class Run:
    """A finished command: exit status and output, with the checks every test makes."""

    returncode: int
    stdout: str
    stderr: str

    @property
    def cuetrack_lines(self) -> list[str]:
        """The lines of stderr that cuetrack itself wrote (``cuetrack: ...``)."""
        return [ln for ln in self.stderr.splitlines() if ln.startswith("cuetrack:")]

    def one_line_error(self, *needles: str) -> str:
        """Assert exit 2 with exactly one ``cuetrack:`` line holding every needle, no traceback."""
        assert self.returncode == 2, (self.returncode, self.stderr)
        assert "Traceback" not in self.stderr, self.stderr
        assert len(self.cuetrack_lines) == 1, self.stderr
        line = self.cuetrack_lines[0]
        assert not line.startswith("cuetrack: warning:"), line
        for needle in needles:
            assert needle in line, (needle, line)
        return line

    def one_warning(self, *needles: str) -> str:
        """Assert exit 0 with exactly one ``cuetrack: warning:`` line holding every needle."""
        assert self.returncode == 0, (self.returncode, self.stderr)
        assert "Traceback" not in self.stderr, self.stderr
        assert len(self.cuetrack_lines) == 1, self.stderr
        line = self.cuetrack_lines[0]
        assert line.startswith("cuetrack: warning: "), line
        for needle in needles:
            assert needle in line, (needle, line)
        return line


#: Commands without a ``progress=`` option.
NO_PROGRESS_OPTION = frozenset(
    {"cuetrack-train-skin", "cuetrack-report", "cuetrack-import", "cuetrack-calibrate"}
)


def command(name: str, *args: str) -> list[str]:
    extra = [] if name in NO_PROGRESS_OPTION else ["progress=false"]
    return [str(BIN / name), *args, *extra]


def environment(runs_dir: Path) -> dict[str, str]:
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(runs_dir))
    env.pop("HYDRA_FULL_ERROR", None)  # a developer's setting would change what users see
    return env


def run_command(name: str, *args: str, cwd: Path, runs_dir: Path, timeout: float = 300) -> Run:
    """Run an installed console script in ``cwd`` with its runs folder at ``runs_dir``."""
    proc = subprocess.run(
        command(name, *args),
        capture_output=True,
        text=True,
        env=environment(runs_dir),
        cwd=cwd,
        timeout=timeout,
    )
    return Run(proc.returncode, proc.stdout, proc.stderr)


@pytest.fixture
def cli(tmp_path) -> Callable[..., Run]:
    """``cli("cuetrack-track", "sequence=...", ...)``: run an installed console script with its
    runs folder in tmp_path and the working directory tmp_path."""

    def run(name: str, *args: str, timeout: float = 300) -> Run:
        return run_command(name, *args, cwd=tmp_path, runs_dir=tmp_path / "runs", timeout=timeout)

    return run
