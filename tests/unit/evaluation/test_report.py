"""Report of a run folder: results.csv, report.md, plots, against hand-computed values.

The run folders are written by hand (metrics.json, tracks.csv, .hydra/overrides.yaml, and a
sequence folder holding only groundtruth.csv), so every expected number is known exactly.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from cuetrack.errors import ConfigError, DataError
from cuetrack.evaluation.metrics_file import REQUIRED_KEYS, read_metrics, write_metrics
from cuetrack.evaluation.per_frame import hidden_masks, job_frames, read_visibility
from cuetrack.evaluation.report import Stat, write_report
from cuetrack.evaluation.results import collect
from cuetrack.evaluation.selection import build_metrics, check_metrics, run_metrics
from cuetrack.plugin_host.host import default_host

N = 10
TIMES = np.arange(N) / 10.0
# head walks along x at 2 m depth; no head in frames 7 and 8
TRUTH = np.stack([np.linspace(-0.5, 0.5, N), np.full(N, -0.1), np.full(N, 2.0)], axis=1)
TRUTH_FRAMES = [f for f in range(N) if f not in (7, 8)]
# tracker "alpha" is 3 cm right and 4 cm deeper (XZ 5 cm, 3D 5 cm); "beta" 2 cm lower (Y 2 cm)
OFFSETS = {"alpha": np.array([0.03, 0.0, 0.04]), "beta": np.array([0.0, 0.02, 0.0])}


def write_sequence(folder: Path, visible_column: bool = True) -> Path:
    folder.mkdir(parents=True)
    header = "frame,x,y,z,r" + (",visible" if visible_column else "")
    rows = []
    for f in TRUTH_FRAMES:
        x, y, z = (float(v) for v in TRUTH[f])
        row = f"{f},{x!r},{y!r},{z!r},0.1"
        if visible_column:
            row += f",{0 if f in (3, 4) else 1}"  # head hidden in frames 3-4
        rows.append(row)
    (folder / "groundtruth.csv").write_text("\n".join([header, *rows]) + "\n")
    return folder


def write_tracks(path: Path, xyz: np.ndarray) -> None:
    lines = ["frame,t,x,y,z,r,state"]
    for f in range(N):
        x, y, z = ("nan" if not np.isfinite(v) else repr(float(v)) for v in xyz[f])
        lines.append(f"{f},{float(TIMES[f])!r},{x},{y},{z},0.1,tracking")
    path.write_text("\n".join(lines) + "\n")


def write_job(
    folder: Path,
    tracker: str,
    seed: int,
    sequence: Path,
    values: dict,
    xyz: np.ndarray | None = None,
    extra_overrides: tuple[str, ...] = (),
) -> None:
    folder.mkdir(parents=True)
    overrides = [f"tracker={tracker}", f"sequence={sequence}", f"seed={seed}", *extra_overrides]
    (folder / ".hydra").mkdir()
    (folder / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    base = {
        "tracker": tracker,
        "sequence": sequence.name,
        "sequence_path": str(sequence),
        "seed": seed,
        "scene_seed": None,
        "has_groundtruth": True,
    }
    write_metrics(folder / "metrics.json", {**base, **values})
    if xyz is not None:
        write_tracks(folder / "tracks.csv", xyz)


def offset_track(name: str, noise: float = 0.0) -> np.ndarray:
    xyz = TRUTH + OFFSETS[name] + noise
    xyz[5] = np.nan  # no estimate in frame 5
    return xyz


@pytest.fixture
def sweep(tmp_path) -> Path:
    """Two trackers x two seeds on one sequence, plus a skipped job."""
    seq = write_sequence(tmp_path / "data" / "hall")
    run = tmp_path / "sweep"
    job = 0
    for tracker, errors in (("alpha", (10.0, 14.0)), ("beta", (2.0, 2.0))):
        for seed, err in zip((0, 1), errors):
            values = {
                "mean_error_cm": err,
                "median_error_cm": err - 1,
                "p95_error_cm": err + 5,
                "coverage": 0.5 + 0.25 * seed,
                "fps": 20.0,
                "xz_mean_cm": err,
                "xz_std_cm": 1.0,
                "y_mean_cm": 0.5,
                "y_std_cm": 0.1,
                "wall_s": 3.0,
            }
            write_job(run / str(job), tracker, seed, seq, values, offset_track(tracker))
            job += 1
    write_job(
        run / str(job),
        "alpha",
        0,
        tmp_path / "data" / "real",
        {"skipped": "optional sequence real not found", "has_groundtruth": False},
    )
    return run


def test_stat_mean_and_sample_sd():
    s = Stat([10.0, 14.0])
    assert s.mean == 12.0
    assert s.sd == pytest.approx(math.sqrt(8.0))  # ddof=1: ((2^2 + 2^2) / 1) ** 0.5
    assert s.text() == "12.0 ± 2.8"
    assert Stat([3.0, math.nan]).text() == "3.0 (1/2)"
    assert Stat([math.nan]).text() == "n/a"
    assert Stat([0.5, 0.75]).text(100.0, "{:.0f}") == "62 ± 18"


def test_results_csv_one_row_per_job(sweep):
    report = write_report(sweep, plots=False)
    with report.results.open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["job"] for r in rows] == ["0", "1", "2", "3", "4"]
    assert [r["tracker"] for r in rows] == ["alpha", "alpha", "beta", "beta", "alpha"]
    assert rows[1]["mean_error_cm"] == "14.0" and rows[1]["seed"] == "1"
    assert rows[4]["skipped"] == "optional sequence real not found"
    assert rows[4]["mean_error_cm"] == ""  # null in metrics.json


def test_report_tables_hand_computed(sweep):
    text = write_report(sweep, plots=False).report.read_text()
    lines = text.splitlines()
    main = next(ln for ln in lines if ln.startswith("| hall |"))
    cells = [c.strip() for c in main.strip("|").split("|")]
    # columns: sequence, then per metric (mean, median, p95, coverage, fps) alpha, beta
    assert cells[1:3] == ["12.0 ± 2.8", "2.0 ± 0.0"]
    assert cells[3:5] == ["11.0 ± 2.8", "1.0 ± 0.0"]
    assert cells[7:9] == ["62 ± 18", "62 ± 18"]  # coverage 0.5, 0.75 in percent
    # Table 1 between the trackers from tracks.csv: d = (0.03, -0.02, 0.04) in every frame both have
    between = next(ln for ln in lines if "alpha vs beta" in ln)
    b = [c.strip() for c in between.strip("|").split("|")]
    assert b[0] == "hall"
    assert [float(v) for v in b[2:6]] == pytest.approx([5.0, 0.0, 2.0, 0.0], abs=1e-9)
    assert b[6] == "9"  # frames where both have an estimate: all but frame 5
    assert "12.39" in text  # the paper's figure for comparison
    assert "## Skipped jobs" in text and "optional sequence real not found" in text


def test_variants_from_swept_parameters(tmp_path):
    seq = write_sequence(tmp_path / "seq")
    run = tmp_path / "sweep"
    for job, particles in enumerate((100, 400)):
        write_job(
            run / str(job),
            "alpha",
            0,
            seq,
            {"mean_error_cm": 5.0 + job, "fps": 10.0},
            offset_track("alpha"),
            extra_overrides=(f"tracker.n_particles={particles}", "max_frames=50"),
        )
    records = collect(run)
    # the constant max_frames=50 names no variant; the swept n_particles does
    assert [r.variant for r in records] == [
        "alpha (tracker.n_particles=100)",
        "alpha (tracker.n_particles=400)",
    ]


def test_plots_are_written_and_show_the_tracks(sweep):
    report = write_report(sweep)
    names = sorted(p.name for p in report.plots)
    assert names == ["bars.png", "error_hall.png", "trajectories_hall.png"]
    for path in report.plots:
        assert f"plots/{path.name}" in report.report.read_text()
        image = cv2.imread(str(path))
        assert image is not None and image.shape[0] > 200 and image.shape[1] > 200
    traj = cv2.imread(str(sweep / "plots" / "trajectories_hall.png"))
    # ground truth black, alpha red (#d62728), beta blue (#1f77b4): all three lines are drawn
    for bgr in ((0, 0, 0), (40, 39, 214), (180, 119, 31)):
        close = np.all(np.abs(traj.astype(int) - np.array(bgr)) < 30, axis=2)
        assert close.sum() > 50, bgr
    err = cv2.imread(str(sweep / "plots" / "error_hall.png"))
    # shading of absent (grey) and hidden (olive, blended) frames is present
    assert np.any(np.all(np.abs(err.astype(int) - np.array([223, 223, 223])) < 6, axis=2))


def test_per_frame_errors_and_visibility(sweep):
    record = collect(sweep)[0]
    frames = job_frames(record.folder, record.values)
    err = frames.errors_cm()
    expected = np.full(N, 5.0)
    expected[[5, 7, 8]] = np.nan  # no estimate / no head
    np.testing.assert_allclose(err, expected, atol=1e-9)
    assert list(np.flatnonzero(frames.absent)) == [7, 8]
    assert list(np.flatnonzero(frames.hidden)) == [3, 4]


def test_visibility_sidecar_and_absence(tmp_path):
    seq = write_sequence(tmp_path / "a", visible_column=False)
    assert read_visibility(seq) is None
    # the simulator's sidecar: visible fraction of the head per camera
    (seq / "visibility.csv").write_text(
        "frame,visible_left,visible_right,pixels_left,pixels_right,facing\n"
        "0,0.98,0.1,300,30,1.0\n1,0.0,0.1,0,30,1.0\n2,,0.9,,270,1.0\n3,0.6,0.7,1,1,1\n"
    )
    visibility = read_visibility(seq)
    assert visibility == {0: (0.98, 0.1), 1: (0.0, 0.1), 2: (0.9,), 3: (0.6, 0.7)}
    present = np.array([True, True, True, False])
    hidden, partly = hidden_masks(np.arange(4), visibility, present)
    assert list(hidden) == [False, True, False, False]  # frame 3: no head at all
    assert list(partly) == [True, False, False, False]


def test_metrics_json_is_flat_strict_json(tmp_path):
    path = tmp_path / "metrics.json"
    write_metrics(
        path,
        {"fps": 12.5, "mean_error_cm": float("nan"), "frames": np.int64(3), "ok": np.bool_(True)},
    )
    text = path.read_text()
    assert "NaN" not in text
    data = json.loads(text)
    assert set(REQUIRED_KEYS) <= set(data)
    assert data["mean_error_cm"] is None and data["fps"] == 12.5 and data["frames"] == 3
    assert data["ok"] is True
    assert read_metrics(path) == data
    with pytest.raises(TypeError):
        write_metrics(path, {"nested": {"a": 1}})
    path.write_text("[1, 2]")
    with pytest.raises(DataError, match="flat"):
        read_metrics(path)


def test_selected_metrics_by_name_hand_computed():
    registry = default_host().registry
    metrics = build_metrics(
        registry, ["position_error", "coverage"], {"position_error": {"cap_cm": 4.0}}
    )
    est = TRUTH + OFFSETS["alpha"]
    est[5] = np.nan
    truth = TRUTH.copy()
    truth[[7, 8]] = np.nan
    values = run_metrics(metrics, np.arange(N), est, truth, TIMES)
    assert values["mean_error_cm"] == pytest.approx(5.0)
    # capped: 7 matched frames capped at 4 cm, frame 5 (truth, no estimate) counts the cap
    assert values["capped_error_cm"] == pytest.approx(4.0)
    assert values["coverage"] == pytest.approx(7 / 8)
    assert "mota" not in values


def test_unregistered_metric_is_one_line_error():
    registry = default_host().registry
    with pytest.raises(ConfigError) as err:
        check_metrics(registry, ["position_error", "no_such_metric"])
    assert "no_such_metric" in str(err.value) and "position_error" in str(err.value)
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="metric_params.clear_mot"):
        check_metrics(registry, ["position_error"], {"clear_mot": {"threshold_mm": 1.0}})
    with pytest.raises(ConfigError, match="metric_params.position_error"):
        check_metrics(registry, ["position_error"], {"position_error": {"cap": 1.0}})


def test_report_command(sweep, tmp_path):
    script = Path(sys.executable).with_name("cuetrack-report")
    out = tmp_path / "elsewhere"
    proc = subprocess.run(
        [str(script), str(sweep), "plots=false", "columns=mean_error_cm,coverage", f"out={out}"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "jobs: 4 (1 skipped)" in proc.stdout
    text = (out / "report.md").read_text()
    assert "mean error (cm)<br>alpha" in text and "p95" not in text.split("## Table 1")[0]
    missing = subprocess.run(
        [str(script), str(tmp_path / "nope")], capture_output=True, text=True, timeout=60
    )
    assert missing.returncode == 2
    assert (
        missing.stderr.strip().startswith("cuetrack: ") and "run folder not found" in missing.stderr
    )
    assert len(missing.stderr.strip().splitlines()) == 1
