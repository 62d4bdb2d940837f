"""The report per scene family and split, on hand-made job folders, through ``cuetrack-report``.

The job folders carry the contract's keys (label ``NAME@SEED``, ``family``, ``scene_seed``,
``split``) and status.json as ``cuetrack-eval`` writes them, so every number is known exactly.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cuetrack.evaluation.metrics_file import write_metrics

REPORT = Path(sys.executable).with_name("cuetrack-report")


def write_job(
    folder: Path, tracker: str, family: str, scene_seed: int, seed: int, capped: float
) -> None:
    folder.mkdir(parents=True)
    split = "heldout" if scene_seed >= 10000 else "dev"
    overrides = [
        f"tracker={tracker}",
        f"sequence=family:{family}",
        f"scene_seed={scene_seed}",
        f"seed={seed}",
    ]
    (folder / ".hydra").mkdir()
    (folder / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    identity = {
        "tracker": tracker,
        "sequence": f"{family}@{scene_seed}",
        "family": family,
        "scene_seed": scene_seed,
        "split": split,
        "seed": seed,
        "overrides": " ".join(overrides),
    }
    status = {"status": "done", "run_id": f"r{folder.name}", "sweep_id": None, **identity}
    (folder / "status.json").write_text(json.dumps(status))
    write_metrics(
        folder / "metrics.json",
        {
            **identity,
            "run_id": f"r{folder.name}",
            "has_groundtruth": True,
            "capped_error_cm": capped,
            "mean_error_cm": capped / 2,
            "false_track_s": capped / 10,
            "false_track_share": 0.1,
            "start_delay_s": 0.5,
            "visible_coverage": 0.9,
            "never_started": 0.0,
            "fps": 100.0,
        },
    )


def write_failed(folder: Path, tracker: str, family: str, scene_seed: int, reason: str) -> None:
    folder.mkdir(parents=True)
    status = {
        "status": "failed",
        "run_id": "x",
        "reason": reason,
        "tracker": tracker,
        "sequence": f"{family}@{scene_seed}",
        "family": family,
        "scene_seed": scene_seed,
        "split": "heldout",
        "seed": 0,
        "overrides": f"tracker={tracker} sequence=family:{family} scene_seed={scene_seed} seed=0",
    }
    (folder / "status.json").write_text(json.dumps(status))


@pytest.fixture
def run_dir(tmp_path) -> Path:
    """2 families x held-out seeds 10000-10001 x 2 trackers, one dev job, one failed job."""
    run = tmp_path / "sweep"
    job = 0
    capped = {"particle_filter": {"walk": (10.0, 14.0), "occlusion": (30.0, 34.0)}}
    capped["triangulation_raw"] = {"walk": (4.0, 4.0), "occlusion": (20.0, 22.0)}
    for tracker, per_family in capped.items():
        for family, values in per_family.items():
            for scene_seed, value in zip((10000, 10001), values):
                write_job(run / str(job), tracker, family, scene_seed, 0, value)
                job += 1
    write_job(run / str(job), "particle_filter", "walk", 3, 0, 7.0)
    write_failed(run / str(job + 1), "triangulation_raw", "walk", 10002, "sequence: boom")
    return run


def report_of(run: Path, *args: str) -> str:
    proc = subprocess.run(
        [str(REPORT), str(run), *args], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert "1 failed, interrupted or never started" in proc.stdout
    return (run / "report.md").read_text()


def row(report: str, start: str) -> list[str]:
    line = next(ln for ln in report.splitlines() if ln.startswith(start))
    return [c.strip() for c in line.strip("|").split("|")]


def test_tables_per_split_family_and_tracker(run_dir):
    report = report_of(run_dir)
    heldout = report.index("## Per family: held-out split, scene seeds 10000-10002")
    dev = report.index("## Per family: development split, scene seeds 3")
    assert dev < heldout  # the development split first, each in a section of its own
    section = report[heldout:]
    cells = row(section, "| walk | particle_filter |")
    assert cells[2] == "12.0 ± 2.8"  # capped error: 10 and 14 over the two scene seeds
    assert cells[3] == "6.0 ± 1.4"  # mean error
    assert cells[-1] == "2"  # done jobs
    assert row(section, "| occlusion | triangulation_raw |")[2] == "21.0 ± 1.4"
    failed = row(section, "| walk | triangulation_raw |")
    assert failed[2] == "4.0 ± 0.0" and failed[-1] == "2 (1 failed)"
    overall = row(section, "| **overall** | particle_filter |")
    assert overall[2] == "22.0 ± 11.8" and overall[-1] == "4"
    # the dev job is in the dev table only
    assert row(report[dev:heldout], "| walk | particle_filter |")[2] == "7.0"
    assert "`9` (walk@10002, triangulation_raw): failed: sequence: boom" in report
    assert "| walk@10000 |" not in report  # family scenes are not listed one by one


def test_one_figure_per_split_labelled_with_it(run_dir):
    report = report_of(run_dir)
    for split in ("heldout", "dev"):
        assert (run_dir / "plots" / f"families_{split}.png").is_file()
    assert (
        "![per family, held-out split, scene seeds 10000-10002](plots/families_heldout.png)"
        in report
    )
    assert "plots/bars.png" not in report  # no per-sequence plots for family scenes


def test_without_plots_no_figure(run_dir):
    report = report_of(run_dir, "plots=false")
    assert not (run_dir / "plots").exists() and "families_" not in report
