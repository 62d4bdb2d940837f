"""Limits before work: a small file that would decode into gigabytes is refused from its header.

A 20000x20000 PNG of zeros is a few hundred kilobytes and decodes to 1.2 GB of BGR; a skin
model ``.npz`` of a few hundred kilobytes can expand to hundreds of megabytes. The installed
commands refuse both before decoding: the peak memory of the command stays far below what the
decode would take (``ru_maxrss`` of the child process: a measured fact of this run, not a time).
"""

from __future__ import annotations

import struct
import subprocess
import sys
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from .conftest import command, copy_sequence, environment

SIDE = 20000  # pixels: 1.2 GB once decoded to BGR


def png_bomb(path: Path, side: int = SIDE) -> Path:
    """A valid grey PNG of ``side`` x ``side`` zeros, compressed row by row (small on disk)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    compressor = zlib.compressobj(9)
    row = b"\x00" * (side + 1)  # filter byte and one grey byte per pixel
    parts = [compressor.compress(row) for _ in range(side)]
    data = b"".join(parts) + compressor.flush()
    header = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", data) + chunk(b"IEND", b"")
    )
    return path


@pytest.fixture(scope="module")
def bomb(tmp_path_factory) -> Path:
    return png_bomb(tmp_path_factory.mktemp("bomb") / "bomb.png")


#: A small parent for the measured command: a child forked from the test process itself would
#: count the test process's own memory (the fork copies it before exec) in its ``ru_maxrss``.
LAUNCHER = """
import os, subprocess, sys
child = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL)
_, status, usage = os.wait4(child.pid, 0)
print(usage.ru_maxrss * 1024)
sys.exit(os.waitstatus_to_exitcode(status))
"""


def run_measured(args: list[str], cwd: Path) -> tuple[int, str, int]:
    """Exit status, stderr and peak resident memory (bytes) of one command."""
    proc = subprocess.run(
        [sys.executable, "-c", LAUNCHER, *args],
        capture_output=True,
        text=True,
        env=environment(cwd / "runs"),
        cwd=cwd,
    )
    return proc.returncode, proc.stderr, int(proc.stdout.strip().splitlines()[-1])


def one_line(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = [ln for ln in stderr.splitlines() if ln.startswith("cuetrack:")]
    assert len(lines) == 1, stderr
    return lines[0]


def test_a_huge_first_image_is_refused_from_its_header(noise_sequence, tmp_path, bomb):
    sequence = copy_sequence(noise_sequence, tmp_path / "seq")
    assert bomb.stat().st_size < 2_000_000
    (sequence / "left" / "000000.png").write_bytes(bomb.read_bytes())
    code, stderr, peak = run_measured(
        command("cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman"), tmp_path
    )
    assert code == 2
    line = one_line(stderr)
    assert line == (
        f"cuetrack: {sequence}/left/000000.png: image is {SIDE}x{SIDE} but calibration.yml says "
        f"320x240"
    )
    assert peak < 800 * 2**20, f"peak memory {peak / 2**20:.0f} MiB: the image was decoded"


def test_a_huge_image_mid_sequence_is_skipped_without_decoding(noise_sequence, tmp_path, bomb):
    sequence = copy_sequence(noise_sequence, tmp_path / "seq")
    (sequence / "right" / "000003.png").write_bytes(bomb.read_bytes())
    code, stderr, peak = run_measured(
        command("cuetrack-track", f"sequence={sequence}", "tracker=triangulation_kalman"), tmp_path
    )
    assert code == 0, stderr
    assert one_line(stderr) == (
        f"cuetrack: warning: {sequence}/right/000003.png: is {SIDE}x{SIDE}, calibration says "
        f"320x240; using no image for this camera"
    )
    assert peak < 800 * 2**20, f"peak memory {peak / 2**20:.0f} MiB: the image was decoded"


def npz_bomb(path: Path, expanded: int = 256 * 2**20) -> Path:
    """A zip archive (``.npz``) whose ``histogram.npy`` expands to ``expanded`` bytes of zeros."""
    n = expanded // 8
    header = np.lib.format.header_data_from_array_1_0(np.zeros(0))
    header["shape"] = (n,)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        with archive.open("histogram.npy", "w", force_zip64=True) as member:
            np.lib.format.write_array_header_1_0(member, header)
            block = bytes(2**20)
            for _ in range(expanded // len(block)):
                member.write(block)
    return path


def test_a_skin_model_that_expands_to_hundreds_of_megabytes_is_refused(noise_sequence, tmp_path):
    model = npz_bomb(tmp_path / "skin.npz")
    assert model.stat().st_size < 2_000_000
    code, stderr, peak = run_measured(
        command(
            "cuetrack-track",
            f"sequence={noise_sequence}",
            "tracker.cues=[skin]",
            f"tracker.cue_params.skin.model={model}",
        ),
        tmp_path,
    )
    assert code == 2, stderr
    assert one_line(stderr) == (
        f"cuetrack: {model}: expands to 256 MiB, more than a model can be (16 MiB); not loaded"
    )
    assert peak < 600 * 2**20, f"peak memory {peak / 2**20:.0f} MiB: the model was loaded"
