"""``cuetrack-track viewer=rerun viewer.save=run.rrd``: a Rerun recording of a run (subprocess).

rerun-sdk is the optional ``viewer`` extra (about 670 MB installed with its viewer and pyarrow),
not in the test extra: the recording tests skip without it. The recording must pass
``rerun rrd verify`` and hold the images, the 3D entities and the time series.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
HAS_RERUN = importlib.util.find_spec("rerun") is not None
needs_rerun = pytest.mark.skipif(
    not HAS_RERUN,
    reason="rerun-sdk not installed (optional extra, ~670 MB): pip install -e '.[viewer]'",
)

#: Entity path -> a component the recording must hold for it.
EXPECTED = {
    "/world/cam0/image": "EncodedImage",
    "/world/cam1/image": "EncodedImage",
    "/world/cam0/image/particles": "Points2D",
    "/world/cam1/image/estimate": "Points2D",
    "/world/cam0": "Transform3D",
    "/world/particles": "Points3D",
    "/world/head": "Ellipsoids3D",
    "/world/trajectory": "LineStrips3D",
    "/tracker/n_eff": "Scalars",
    "/tracker/state": "Scalars",
    "/tracker/phase": "TextLog",
}


def _track(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "CUETRACK_RUNS_DIR": str(tmp_path / "runs")}
    return subprocess.run(
        [str(BIN / "cuetrack-track"), "max_frames=12", "progress=false", *args],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


@needs_rerun
def test_saved_recording_verifies_and_holds_images_3d_and_time_series(tmp_path):
    proc = _track(tmp_path, "viewer=rerun", "viewer.save=run.rrd")
    assert proc.returncode == 0, proc.stderr
    recording = tmp_path / "run.rrd"
    assert f"viewer: {recording}" in proc.stdout
    assert not list(tmp_path.glob("run.rrd.partial-*"))  # the temporary name is gone
    verify = subprocess.run(
        [str(BIN / "rerun"), "rrd", "verify", str(recording)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert verify.returncode == 0, verify.stderr
    printed = subprocess.run(
        [str(BIN / "rerun"), "rrd", "print", str(recording)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert printed.returncode == 0, printed.stderr
    chunks = [ln for ln in printed.stdout.splitlines() if ln.startswith("Chunk(")]
    for entity, component in EXPECTED.items():
        assert any(f" - {entity} - " in ln and f"{component}:" in ln for ln in chunks), (
            entity,
            component,
        )
    # an existing recording is kept
    again = _track(tmp_path, "viewer=rerun", "viewer.save=run.rrd")
    assert again.returncode == 2 and "viewer.save" in again.stderr and "exists" in again.stderr


def test_without_the_viewer_rerun_is_never_imported(tmp_path):
    code = (
        "import sys\n"
        "from hydra import compose, initialize_config_module\n"
        "from cuetrack.cli.common import prepare_plugins\n"
        "from cuetrack.cli.track import open_viewer\n"
        "prepare_plugins()\n"
        "with initialize_config_module(config_module='cuetrack.conf', version_base='1.3'):\n"
        "    cfg = compose(config_name='track')\n"
        "assert cfg.viewer.kind == 'none'\n"
        "assert open_viewer(cfg, None) is None\n"
        "print('rerun' in sys.modules)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


def test_viewer_without_rerun_sdk_is_a_one_line_error(tmp_path):
    # rerun made unimportable in this process only (sys.modules entry None), installed or not
    code = (
        "import sys\n"
        "sys.modules['rerun'] = None\n"
        "from cuetrack.cli.track import main\n"
        "main(['viewer=rerun', 'viewer.save=run.rrd', 'max_frames=2', 'progress=false'])\n"
    )
    env = {**os.environ, "CUETRACK_RUNS_DIR": str(tmp_path / "runs")}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path,
        env=env,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("cuetrack: ")]
    assert lines[-1].startswith("cuetrack: viewer=rerun needs the Rerun SDK: pip install"), lines
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "run.rrd").exists()


# -- the recording's file, without rerun-sdk ------------------------------------------------


class _Anything:
    """Any Rerun archetype or constant: accepts every argument, has every attribute."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        pass

    def __getattr__(self, name: str) -> _Anything:
        return _Anything()

    def __call__(self, *args: object, **kwargs: object) -> _Anything:
        return _Anything()


class _FileRecording:
    """The part of ``rerun.RecordingStream`` the file depends on, as Rerun's file sink does it:
    ``save`` creates (truncates) the file, every ``log`` appends, ``disconnect`` finishes it."""

    fail_save = False

    def __init__(self, name: str) -> None:
        self.handle: object = None

    def save(self, path: Path) -> None:
        if self.fail_save:
            raise OSError("file sink refused")
        self.handle = open(path, "wb", buffering=0)  # noqa: SIM115 - closed by disconnect
        self.handle.write(b"RRF2")  # type: ignore[attr-defined]

    def log(self, entity: str, *args: object, **kwargs: object) -> None:
        if self.handle is not None:
            self.handle.write(entity.encode() + b"\n")  # type: ignore[attr-defined]

    def flush(self) -> None:
        if self.handle is not None:
            self.handle.flush()  # type: ignore[attr-defined]

    def disconnect(self) -> None:
        if self.handle is not None:
            self.handle.close()  # type: ignore[attr-defined]
            self.handle = None

    def spawn(self) -> None:
        raise AssertionError("not asked to spawn")


@pytest.fixture
def stand_in_rerun(monkeypatch):
    """A ``rerun`` module standing in for rerun-sdk (not installed here: ~670 MB): only the
    viewer's file handling is under test, which is cuetrack's, not Rerun's."""
    import types

    module = types.ModuleType("rerun")
    module.RecordingStream = _FileRecording  # type: ignore[attr-defined]
    module.__getattr__ = lambda name: _Anything()  # type: ignore[method-assign]
    monkeypatch.setitem(sys.modules, "rerun", module)
    monkeypatch.setattr(_FileRecording, "fail_save", False)
    return module


def _rig():
    import numpy as np

    from cuetrack.geometry.camera import Camera
    from cuetrack.geometry.rig import Rig

    cam = Camera(np.array([[60.0, 0, 31.5], [0, 60.0, 23.5], [0, 0, 1]]), np.zeros(5), 64, 48)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def test_the_recording_is_written_under_a_partial_name_and_renamed_at_close(
    stand_in_rerun, tmp_path
):
    from cuetrack.viz.rerun_viewer import RerunViewer

    target = tmp_path / "run.rrd"
    target.write_bytes(b"an earlier recording")
    viewer = RerunViewer(_rig(), save=target, spawn=False)
    (partial,) = tmp_path.glob("run.rrd.partial-*.rrd")  # io.atomic's name, Rerun's extension
    assert partial.read_bytes().startswith(b"RRF2")
    mask = os.umask(0)
    os.umask(mask)
    assert partial.stat().st_mode & 0o777 == 0o666 & ~mask  # an output's usual permissions
    assert target.read_bytes() == b"an earlier recording"  # untouched while the run goes on
    assert viewer.close() == target
    assert target.read_bytes().startswith(b"RRF2") and b"world/cam1" in target.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]


def test_an_abandoned_or_failed_recording_leaves_the_earlier_file_and_no_partial(
    stand_in_rerun, tmp_path
):
    from cuetrack.viz.rerun_viewer import RerunViewer

    target = tmp_path / "run.rrd"
    target.write_bytes(b"an earlier recording")
    RerunViewer(_rig(), save=target, spawn=False).abandon()  # a run that failed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]
    _FileRecording.fail_save = True  # the file sink cannot start
    with pytest.raises(OSError, match="file sink refused"):
        RerunViewer(_rig(), save=target, spawn=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]
    assert target.read_bytes() == b"an earlier recording"
