"""``cuetrack-eval`` end to end through the installed console script.

The sequence is tiny and real: a face photo (the simulator's face asset) pasted into two 320x240
views at known 3D head positions, so both trackers detect and track it, with a ground-truth gap.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import cuetrack.sim
from cuetrack.evaluation.metrics_file import REQUIRED_KEYS
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.io.sequence_writer import SequenceWriter
from cuetrack.io.tracks import read_tracks
from cuetrack.vision.face_paste import FaceTemplate, render_head_views, textured_background
from cuetrack.vision.faces import FaceDetector

SCRIPT = Path(sys.executable).with_name("cuetrack-eval")
FACE = Path(cuetrack.sim.__file__).parent / "assets" / "face.png"
N_FRAMES = 8
ABSENT = (5,)  # the head is gone (no face, no ground-truth row)


def rig() -> Rig:
    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 320, 240)
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))


def head_at(i: int) -> np.ndarray:
    return np.array([-0.1 + 0.02 * i, 0.0, 1.4 + 0.01 * i])


@pytest.fixture(scope="module")
def sequence(tmp_path_factory) -> Path:
    photo = cv2.imread(str(FACE))
    template = FaceTemplate.from_photo(photo, FaceDetector().detect(photo)[0], context=0.4)
    rng = np.random.default_rng(7)
    backgrounds = [textured_background(240, 320, rng) for _ in range(2)]
    path = tmp_path_factory.mktemp("data") / "pasted"
    the_rig = rig()
    with SequenceWriter(path, the_rig, fps=10.0, name="pasted") as writer:
        for i in range(N_FRAMES):
            if i in ABSENT:
                images = [b.copy() for b in backgrounds]
            else:
                images = render_head_views(the_rig, template, head_at(i), 0.09, backgrounds)
                writer.write_truth(i, head_at(i), 0.09)
            writer.write(i, images, i / 10.0)
    return path


def run(tmp_path: Path, *args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, CUETRACK_RUNS_DIR=str(tmp_path / "runs"))
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        [str(SCRIPT), *args, "progress=false"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=timeout,
    )


def one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("cuetrack: "), proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_single_run_writes_metrics_tracks_and_config(tmp_path, sequence):
    run_dir = tmp_path / "job"
    proc = run(
        tmp_path, f"sequence={sequence}", "tracker=triangulation_kalman", f"hydra.run.dir={run_dir}"
    )
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert set(REQUIRED_KEYS) <= set(metrics)
    assert metrics["tracker"] == "triangulation_kalman" and metrics["sequence"] == "pasted"
    assert metrics["has_groundtruth"] is True and metrics["frames"] == N_FRAMES
    assert 0.0 <= metrics["coverage"] <= 1.0 and metrics["coverage"] > 0.5
    assert metrics["fps"] > 0
    assert metrics["mean_error_cm"] < 15.0  # the face is found and triangulated
    assert metrics["median_error_cm"] <= metrics["p95_error_cm"]
    for key in (
        "rmse_cm",
        "xz_mean_cm",
        "y_std_cm",
        "lost_frames",
        "time_to_acquire_s",
        "mota",
        "motp_mm",
    ):
        assert key in metrics
    assert metrics["truth_frames"] == N_FRAMES - len(ABSENT)
    tracks = read_tracks(run_dir / "tracks.csv")
    assert list(tracks["frame"]) == list(range(N_FRAMES))
    config = (run_dir / "config.yaml").read_text()
    assert "_name: triangulation_kalman" in config and str(sequence) in config
    assert "${" not in config  # resolved
    assert "mean error" in proc.stdout


def test_metric_selection_and_no_groundtruth(tmp_path, sequence):
    blind = tmp_path / "blind"
    blind.mkdir()
    for item in sequence.iterdir():
        if item.name != "groundtruth.csv":
            (blind / item.name).symlink_to(item)
    run_dir = tmp_path / "job"
    proc = run(
        tmp_path,
        f"sequence={blind}",
        "tracker=triangulation_kalman",
        "metrics=[coverage]",
        "max_frames=4",
        f"hydra.run.dir={run_dir}",
    )
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["has_groundtruth"] is False and metrics["frames"] == 4
    assert metrics["mean_error_cm"] is None  # no ground truth: null, never a made-up number
    assert metrics["coverage"] == metrics["estimate_fraction"]


def test_multirun_parallel_sweep_writes_report(tmp_path, sequence):
    sweep = tmp_path / "sweep"
    proc = run(
        tmp_path,
        "-m",
        f"sequence={sequence}",
        "tracker=particle_filter,triangulation_kalman",
        "seed=0",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={sweep}",
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    jobs = sorted(p.parent.name for p in sweep.glob("*/metrics.json"))
    assert jobs == ["0", "1"]
    for name in (
        "report.md",
        "results.csv",
        "plots/trajectories_pasted.png",
        "plots/error_pasted.png",
        "plots/bars.png",
    ):
        assert (sweep / name).is_file(), name
    report = (sweep / "report.md").read_text()
    assert "particle_filter vs triangulation_kalman" in report
    assert "report:" in proc.stdout


def test_sweep_over_missing_folder_fails_before_any_job(tmp_path, sequence):
    proc = run(
        tmp_path,
        "-m",
        f"sequence={sequence},{tmp_path / 'no_such_sequence'}",
        "tracker=particle_filter,triangulation_kalman",
        "seed=0,1,2",
    )
    one_line_error(proc, "no_such_sequence", "not found")
    assert not (tmp_path / "runs").exists()  # nothing ran


def test_unregistered_metric_fails_before_any_job(tmp_path, sequence):
    proc = run(tmp_path, "-m", f"sequence={sequence}", "seed=0,1", "metrics=[position_error,nope]")
    one_line_error(proc, "unknown metric 'nope'", "position_error")
    assert not (tmp_path / "runs").exists()


def test_optional_missing_sequence_is_skipped(tmp_path, sequence):
    missing = tmp_path / "real"
    sweep = tmp_path / "sweep"
    proc = run(
        tmp_path,
        "-m",
        f"sequence={sequence},{missing}",
        f"optional_sequences=[{missing}]",
        "tracker=triangulation_kalman",
        "max_frames=3",
        f"hydra.sweep.dir={sweep}",
    )
    assert proc.returncode == 0, proc.stderr
    assert "warning" in proc.stderr and "cuetrack-import caliscope" in proc.stderr
    skipped = json.loads((sweep / "1" / "metrics.json").read_text())
    assert "not found" in skipped["skipped"] and skipped["mean_error_cm"] is None
    assert "## Skipped jobs" in (sweep / "report.md").read_text()


def test_overlay_video_shows_estimate_truth_and_birdseye(tmp_path, sequence):
    from cuetrack.viz.overlay import ESTIMATE, PANEL_HEIGHT, TRUTH

    # a track 10 cm to the right of the truth, none in frame 5
    lines = ["frame,t,x,y,z,r,state"]
    for i in range(N_FRAMES):
        x, y, z = (float(v) for v in head_at(i) + np.array([0.1, 0.0, 0.0]))
        cells = "nan,nan,nan" if i in ABSENT else f"{x!r},{y!r},{z!r}"
        lines.append(f"{i},{i / 10.0!r},{cells},0.09,tracking")
    tracks = tmp_path / "tracks.csv"
    tracks.write_text("\n".join(lines) + "\n")
    out = tmp_path / "overlay.mp4"
    script = SCRIPT.with_name("cuetrack-render-video")
    proc = subprocess.run(
        [str(script), str(sequence), str(tracks), f"out={out}", "still=3", "progress=false"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    capture = cv2.VideoCapture(str(out))
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    capture.release()
    assert count == N_FRAMES
    still = cv2.imread(str(tmp_path / "overlay.frame3.png"))
    # layout: left view, right view (320x240 scaled to 480x360), bird's-eye panel 360x360
    assert still.shape == (PANEL_HEIGHT, 480 + 480 + PANEL_HEIGHT, 3)

    def near(region: np.ndarray, bgr: tuple[int, int, int], tol: int = 60) -> int:
        return int(np.all(np.abs(region.astype(int) - np.array(bgr)) < tol, axis=2).sum())

    scale = PANEL_HEIGHT / 240
    the_rig = rig()
    for cam, x0 in ((0, 0), (1, 480)):
        for point, bgr in ((head_at(3) + np.array([0.1, 0, 0]), ESTIMATE), (head_at(3), TRUTH)):
            centres, radii, _ = the_rig.project(point[None], np.array([0.09]))
            u, v = centres[cam, 0] * scale
            r = radii[cam, 0] * scale
            ring = still[int(v - r - 6) : int(v + r + 6), int(x0 + u - r - 6) : int(x0 + u + r + 6)]
            assert near(ring, bgr) > 20, (cam, bgr)
    panel = still[:, 960:]
    assert near(panel, ESTIMATE, 40) > 20 and near(panel, TRUTH, 30) > 10
    # far from the head the view shows the plain background: no estimate colour there
    assert near(still[:60, 400:470], ESTIMATE, 40) == 0


def test_paper_experiment_sweeps_trackers_sequences_and_seeds(monkeypatch, tmp_path):
    from cuetrack.cli.common import prepare_plugins
    from cuetrack.evaluation.sweep import sweep_jobs

    prepare_plugins()
    monkeypatch.setenv("CUETRACK_REAL_SEQUENCE", str(tmp_path / "real"))
    jobs = sweep_jobs("eval", ["-m", "experiment=paper"])
    assert len(jobs) == 2 * 9 * 2  # trackers x (8 scenarios + the real recording) x seeds
    values = {
        k: {o.split("=", 1)[1] for job in jobs for o in job if o.startswith(k + "=")}
        for k in ("tracker", "seed")
    }
    assert values == {"tracker": {"particle_filter", "triangulation_kalman"}, "seed": {"0", "1"}}
    sequences = {o.split("=", 1)[1] for job in jobs for o in job if o.startswith("sequence=")}
    assert str(tmp_path / "real") in sequences and "sim\\:leave_return" in sequences
    # a command-line value replaces the experiment's sweep of that key
    assert len(sweep_jobs("eval", ["-m", "experiment=paper", "seed=3", "sequence=sim:walk"])) == 2


def test_paper_experiment_smoke_on_tiny_scenes(tmp_path):
    """The paper experiment end to end, cut down: one short simulated scene, the real recording absent."""
    sweep = tmp_path / "sweep"
    env_real = tmp_path / "no_real_recording"
    proc = subprocess.run(
        [
            str(SCRIPT),
            "-m",
            "experiment=paper",
            "seed=0",
            f"sequence=sim:walk,{env_real}",
            "n_frames=5",
            "scene.width=480",
            "scene.height=360",
            "progress=false",
            f"hydra.sweep.dir={sweep}",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=dict(
            os.environ, CUETRACK_CACHE=str(tmp_path / "cache"), CUETRACK_REAL_SEQUENCE=str(env_real)
        ),
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert "cuetrack-import caliscope" in proc.stderr  # the warning about the absent recording
    results = (sweep / "results.csv").read_text().splitlines()
    assert len(results) == 1 + 4
    report = (sweep / "report.md").read_text()
    assert "| walk |" in report and "## Skipped jobs" in report
    assert (sweep / "plots" / "trajectories_walk.png").is_file()
    assert (sweep / "plots" / "error_walk.png").is_file()
    walk = json.loads((sweep / "0" / "metrics.json").read_text())
    assert walk["sequence"] == "walk" and walk["scenario"] == "walk" and walk["frames"] == 5
    assert walk["has_groundtruth"] is True
