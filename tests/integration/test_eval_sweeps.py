"""Honest metrics and sweeps that survive (issue #18), from the command line.

Every test runs the installed ``cuetrack-eval`` / ``cuetrack-report`` in a subprocess on tiny
real sequence folders: a face photo (the simulator's face asset) pasted into two 320x240 views
at known 3D head positions, so the trackers really detect and track it.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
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
N_FRAMES = 30
#: A small, fast baseline: the tests are about the sweep machinery, not accuracy.
FAST = ("tracker=triangulation_kalman", "progress=false", "report.plots=false")


def head_at(i: int) -> np.ndarray:
    return np.array([-0.1 + 0.005 * i, 0.0, 1.4 + 0.002 * i])


def write_sequence(path: Path, n_frames: int = N_FRAMES, seed: int = 7) -> Path:
    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 320, 240)
    rig = Rig.stereo(cam, cam, np.eye(3), np.array([-0.2, 0.0, 0.0]))
    photo = cv2.imread(str(FACE))
    template = FaceTemplate.from_photo(photo, FaceDetector().detect(photo)[0], context=0.4)
    rng = np.random.default_rng(seed)
    backgrounds = [textured_background(240, 320, rng) for _ in range(2)]
    with SequenceWriter(path, rig, fps=10.0, name=path.name) as writer:
        for i in range(n_frames):
            images = render_head_views(rig, template, head_at(i), 0.09, backgrounds)
            writer.write_truth(i, head_at(i), 0.09)
            writer.write(i, images, i / 10.0)
    return path


@pytest.fixture(scope="module")
def sequence(tmp_path_factory) -> Path:
    return write_sequence(tmp_path_factory.mktemp("data") / "pasted")


def env_for(tmp_path: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUETRACK_")}
    env.update(CUETRACK_RUNS_DIR=str(tmp_path / "runs"), CUETRACK_CACHE=str(tmp_path / "cache"))
    env.pop("HYDRA_FULL_ERROR", None)
    return env


def run(
    tmp_path: Path, command: str, *args: str, timeout: int = 300
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / command), *args],
        capture_output=True,
        text=True,
        env=env_for(tmp_path),
        cwd=tmp_path,
        timeout=timeout,
    )


def start(tmp_path: Path, *args: str) -> subprocess.Popen:
    """``cuetrack-eval ARGS`` in its own process group (to kill it and its children)."""
    return subprocess.Popen(
        [str(BIN / "cuetrack-eval"), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env_for(tmp_path),
        cwd=tmp_path,
        start_new_session=True,
    )


def wait_for(predicate, proc: subprocess.Popen, timeout: float = 240.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if proc.poll() is not None:
            raise AssertionError(f"ended first ({proc.returncode}): {proc.stderr.read()[-2000:]}")
        if time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            raise AssertionError("timed out")
        time.sleep(0.01)


def status_of(folder: Path) -> str | None:
    try:
        return json.loads((folder / "status.json").read_text())["status"]
    except (OSError, ValueError, KeyError):
        return None


def one_line_error(proc: subprocess.CompletedProcess, code: int, *needles: str) -> str:
    assert proc.returncode == code, (proc.returncode, proc.stderr[-3000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    errors = [
        ln for ln in proc.stderr.splitlines() if ln.startswith("cuetrack: ") and "warning" not in ln
    ]
    assert errors, proc.stderr
    for needle in needles:
        assert needle in errors[-1], errors[-1]
    return errors[-1]


# ---------------------------------------------------------------------------------------------
# Honest metrics


def test_absurd_ground_truth_is_failed_frames_not_full_coverage(tmp_path, sequence):
    """#18: ground truth of 1e308 in 20 of 30 frames printed "mean 2.9 cm, coverage 100 %"."""
    broken = tmp_path / "broken"
    broken.mkdir()
    for item in sequence.iterdir():
        if item.name != "groundtruth.csv":
            (broken / item.name).symlink_to(item)
    lines = (sequence / "groundtruth.csv").read_text().splitlines()
    rows = [lines[0]]
    for k, line in enumerate(lines[1:]):
        cells = line.split(",")
        if k < 20:
            cells[1] = "1e308"
        rows.append(",".join(cells))
    (broken / "groundtruth.csv").write_text("\n".join(rows) + "\n")
    job = tmp_path / "job"
    proc = run(tmp_path, "cuetrack-eval", f"sequence={broken}", *FAST, f"hydra.run.dir={job}")
    if proc.returncode == 2:  # a reader that refuses such ground truth outright is honest too
        one_line_error(proc, 2, "groundtruth.csv")
        return
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((job / "metrics.json").read_text())
    assert metrics["n_invalid"] == 20 and metrics["invalid_truth_frames"] == 20
    assert metrics["coverage"] <= 10 / 30
    assert metrics["capped_error_cm"] >= 20 * 50 / 30  # every invalid frame counts the cap
    summary = [ln for ln in proc.stdout.splitlines() if "mean error" in ln][-1]
    assert "coverage 100" not in summary and "20 invalid frames" in summary
    assert "false track" in summary
    warning = [ln for ln in proc.stderr.splitlines() if "invalid frames" in ln]
    assert warning and "is it in metres?" in warning[0] and str(broken) in warning[0]


def test_summary_and_metrics_state_false_track_start_delay_and_visible_coverage(tmp_path, sequence):
    job = tmp_path / "job"
    proc = run(tmp_path, "cuetrack-eval", f"sequence={sequence}", *FAST, f"hydra.run.dir={job}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((job / "metrics.json").read_text())
    for key in (
        "capped_error_cm",
        "start_delay_s",
        "false_track_s",
        "false_track_share",
        "reacquire_delay_mean_s",
        "visible_coverage",
        "n_invalid",
        "run_id",
    ):
        assert key in metrics, key
    assert metrics["false_track_s"] == 0.0 and metrics["n_invalid"] == 0  # on a clean track
    assert metrics["start_reference"] == "truth"  # this folder has no visibility.csv
    assert 0.0 <= metrics["start_delay_s"] < 1.0
    summary = [ln for ln in proc.stdout.splitlines() if "mean error" in ln][-1]
    assert "false track 0.0 s" in summary
    status = json.loads((job / "status.json").read_text())
    assert status["status"] == "done" and status["run_id"] == metrics["run_id"]


# ---------------------------------------------------------------------------------------------
# Sweeps that survive


def test_a_bad_value_in_any_job_fails_before_job_0(tmp_path, sequence):
    """#18: ``tracker.n_particles=100,0,50`` ran job 0, died on job 1 and wrote no report."""
    sweep = tmp_path / "sweep"
    proc = run(
        tmp_path,
        "cuetrack-eval",
        "-m",
        f"sequence={sequence}",
        "tracker=particle_filter",
        "tracker.n_particles=100,0,50",
        "progress=false",
        f"hydra.sweep.dir={sweep}",
    )
    line = one_line_error(proc, 2, "n_particles", "0", "[job:")
    assert "n_particles=0" in line
    assert not sweep.exists()  # no job ran


def test_a_failing_job_fails_alone_and_the_report_marks_it(tmp_path, sequence):
    """Job 1's sequence disappears while job 0 runs: job 2 still runs, the report is written."""
    vanishing = write_sequence(tmp_path / "vanishing", n_frames=8)
    last = write_sequence(tmp_path / "last", n_frames=8, seed=8)
    sweep = tmp_path / "sweep"
    proc = start(
        tmp_path,
        "-m",
        f"sequence={sequence},{vanishing},{last}",
        *FAST,
        f"hydra.sweep.dir={sweep}",
    )
    wait_for(lambda: status_of(sweep / "0") == "running", proc)
    for item in sorted(vanishing.rglob("*"), reverse=True):
        item.rmdir() if item.is_dir() else item.unlink()
    vanishing.rmdir()
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 1, err[-3000:]
    assert "Traceback" not in err
    assert "cuetrack: job 1 failed:" in err and "vanishing" in err
    assert "1 of 3 jobs failed or did not finish" in err.splitlines()[-1]
    assert [status_of(sweep / str(k)) for k in range(3)] == ["done", "failed", "done"]
    reason = json.loads((sweep / "1" / "status.json").read_text())["reason"]
    assert "vanishing" in reason and "\n" not in reason
    report = (sweep / "report.md").read_text()
    assert "## Failed, interrupted and missing jobs" in report
    assert f"| vanishing | failed: {reason} |" in report
    assert "| pasted |" in report and "| last |" in report  # the others are reported as usual
    rows = (sweep / "results.csv").read_text().splitlines()
    assert len(rows) == 4 and sum("failed: " in r for r in rows) == 1
    assert "report:" in out


def test_a_killed_job_is_marked_interrupted(tmp_path, sequence):
    sweep = tmp_path / "sweep"
    proc = start(
        tmp_path,
        "-m",
        f"sequence={sequence}",
        "seed=0,1",
        *FAST,
        f"hydra.sweep.dir={sweep}",
    )
    wait_for(lambda: status_of(sweep / "1") == "running", proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert not (sweep / "report.md").exists()
    report_proc = run(tmp_path, "cuetrack-report", str(sweep), "plots=false")
    assert report_proc.returncode == 0, report_proc.stderr
    assert "1 failed, interrupted or never started" in report_proc.stdout
    report = (sweep / "report.md").read_text()
    assert "`1` (pasted, triangulation_kalman): interrupted (started" in report
    assert "never ended" in report


def test_a_killed_rerun_in_an_old_run_folder_never_shows_the_old_numbers(tmp_path, sequence):
    job = tmp_path / "job"
    first = run(tmp_path, "cuetrack-eval", f"sequence={sequence}", *FAST, f"hydra.run.dir={job}")
    assert first.returncode == 0, first.stderr[-3000:]
    old = json.loads((job / "metrics.json").read_text())
    proc = start(tmp_path, f"sequence={sequence}", *FAST, f"hydra.run.dir={job}")
    wait_for(lambda: status_of(job) == "running", proc)
    os.killpg(proc.pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert "an older run's outputs" in err
    assert not (job / "metrics.json").exists()  # the old one was moved aside, not left beside
    kept = list((job / ".stale").glob(f"*-{old['run_id']}/metrics.json"))
    assert len(kept) == 1 and json.loads(kept[0].read_text()) == old  # and kept intact
    report_proc = run(tmp_path, "cuetrack-report", str(job), "plots=false")
    assert report_proc.returncode == 0, report_proc.stderr
    rows = (job / "results.csv").read_text().splitlines()
    assert len(rows) == 2 and "interrupted" in rows[1]
    assert repr(old["mean_error_cm"]) not in rows[1]


def test_jobs_of_an_older_sweep_in_the_same_folder_are_not_mixed_in(tmp_path, sequence):
    sweep = tmp_path / "sweep"
    first = run(
        tmp_path,
        "cuetrack-eval",
        "-m",
        f"sequence={sequence}",
        "seed=0,1,2",
        "max_frames=3",
        *FAST,
        f"hydra.sweep.dir={sweep}",
    )
    assert first.returncode == 0, first.stderr[-3000:]
    second = run(
        tmp_path,
        "cuetrack-eval",
        "-m",
        f"sequence={sequence}",
        "seed=5",
        "max_frames=3",
        *FAST,
        f"hydra.sweep.dir={sweep}",
    )
    assert second.returncode == 0, second.stderr[-3000:]
    rows = (sweep / "results.csv").read_text().splitlines()
    assert len(rows) == 2 and ",5," in rows[1]  # only the new sweep's job
    report = (sweep / "report.md").read_text()
    assert "## Not from this run" in report
    assert "- `1`: from an older sweep in this folder" in report
    assert "- `2`: from an older sweep in this folder" in report


# ---------------------------------------------------------------------------------------------
# The submitit launcher (the Slurm code path), run locally


def test_submitit_local_launcher_runs_a_sweep_and_writes_the_report(tmp_path, sequence):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="pip install -e '.[test]'")
    sweep = tmp_path / "sweep"
    proc = run(
        tmp_path,
        "cuetrack-eval",
        "-m",
        f"sequence={sequence}",
        "seed=0,1",
        "max_frames=8",
        *FAST,
        "hydra/launcher=submitit_local",
        "hydra.launcher.timeout_min=10",
        f"hydra.sweep.dir={sweep}",
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (sweep / ".submitit").is_dir()  # the jobs went through submitit
    sweep_id = json.loads((sweep / "sweep.json").read_text())["sweep_id"]
    pids = set()
    for k in (0, 1):
        status = json.loads((sweep / str(k) / "status.json").read_text())
        assert status["status"] == "done" and status["sweep_id"] == sweep_id
        pids.add(status["pid"])
    assert len(pids) == 2  # each job in a process of its own
    rows = (sweep / "results.csv").read_text().splitlines()
    assert len(rows) == 3
    assert "| pasted |" in (sweep / "report.md").read_text()
    assert "report:" in proc.stdout


def test_the_slurm_launcher_without_slurm_is_one_line(tmp_path, sequence):
    if shutil.which("sbatch") and shutil.which("srun"):
        pytest.skip("Slurm is installed here")
    proc = run(
        tmp_path,
        "cuetrack-eval",
        "-m",
        f"sequence={sequence}",
        "seed=0,1",
        *FAST,
        "hydra/launcher=submitit_slurm",
    )
    one_line_error(proc, 2, "hydra/launcher=submitit_slurm", "not found on PATH", "submitit_local")
    assert not (tmp_path / "runs").exists()
