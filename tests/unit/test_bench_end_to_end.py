"""``benchmarks/bench_end_to_end.py`` runs on a tiny scene and prints its tables (no timing checked)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_end_to_end.py"


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_end_to_end", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_runs_both_trackers_on_a_tiny_family_scene(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CUETRACK_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "rows.json"
    bench = load_bench()
    bench.main(
        ["--trackers", "particle_filter,triangulation_kalman", "--families", "walk", "--seeds",
         "0", "--frames", "4", "--size", "160x120", "--json", str(out)]
    )  # fmt: skip
    text = capsys.readouterr().out
    assert text.startswith("machine: ") and "load average" in text
    assert "development split, 160x120" in text
    for column in ("fps_wall", "fps_wall_decoding", "fps_cpu", "wall_p99", "cpu_max", "detect_cpu"):
        assert column in text
    rows = json.loads(out.read_text())
    assert [r["tracker"] for r in rows["summary"]] == ["particle_filter", "triangulation_kalman"]
    assert all(r["frames"] == 4 for r in rows["summary"])
    kinds = rows["kinds"]
    assert {k["kind"] for k in kinds} <= {"detecting", "re-detecting", "tracking"}
    for tracker in ("particle_filter", "triangulation_kalman"):  # shares of one tracker add up
        assert sum(k["share"] for k in kinds if k["tracker"] == tracker) == pytest.approx(1.0)


def test_refuses_a_held_out_scene_seed(tmp_path, monkeypatch):
    monkeypatch.setenv("CUETRACK_CACHE", str(tmp_path / "cache"))
    with pytest.raises(SystemExit, match="not a development seed"):
        load_bench().main(["--families", "walk", "--seeds", "10000", "--frames", "1"])
