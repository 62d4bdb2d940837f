"""Collecting the jobs of a run folder: every ``metrics.json`` below it -> records and results.csv.

A record's *variant* is what a report column is about: the tracker plus every override that
differs between the jobs, except those that name the sequence or a replicate (seeds). Jobs of
the same sequence and variant that differ only in ``seed``/``scene_seed`` are replicates; the
report gives their mean and spread.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cuetrack.errors import DataError
from cuetrack.evaluation.metrics_file import METRICS_FILE, REQUIRED_KEYS, read_metrics
from cuetrack.io._csv import atomic_write_text

RESULTS_FILE = "results.csv"
#: Override keys that choose the sequence or a replicate, never a variant.
NOT_VARIANT = (
    "sequence",
    "scenario",
    "seed",
    "scene_seed",
    "experiment",
    "progress",
    "video",
    "report",
)
#: Override keys that a replicate may differ in.
REPLICATE_KEYS = ("seed", "scene_seed")
#: First columns of results.csv.
LEAD_COLUMNS = ("job", "sequence", "tracker", "variant", "seed", "scene_seed", *REQUIRED_KEYS)


@dataclass
class JobRecord:
    """One job's results.

    Attributes
    ----------
    folder : Path
        The job's run folder (holds metrics.json, tracks.csv, config.yaml).
    job : str
        The folder relative to the run folder ("." for a single run).
    values : dict
        metrics.json (null numbers as None).
    overrides : list of str
        The job's Hydra overrides (``.hydra/overrides.yaml``, else metrics.json's ``overrides``).
    variant : str
        Set by :func:`collect`.
    """

    folder: Path
    job: str
    values: dict[str, Any]
    overrides: list[str] = field(default_factory=list)
    variant: str = ""
    context: tuple[tuple[str, str], ...] = ()

    @property
    def skipped(self) -> bool:
        return bool(self.values.get("skipped"))

    @property
    def sequence(self) -> str:
        return str(self.values.get("sequence") or "?")

    @property
    def tracker(self) -> str:
        return str(self.values.get("tracker") or "?")

    @property
    def replicate(self) -> tuple[Any, Any]:
        return (self.values.get("seed"), self.values.get("scene_seed"))

    def number(self, key: str) -> float:
        """A numeric value of metrics.json (NaN if absent, null or not a number)."""
        value = self.values.get(key)
        if isinstance(value, bool):
            return float(value)
        if isinstance(value, (int, float)):
            return float(value)
        return math.nan


def _natural(text: str) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


def _read_overrides(folder: Path, values: dict[str, Any]) -> list[str]:
    hydra_file = folder / ".hydra" / "overrides.yaml"
    if hydra_file.is_file():
        from omegaconf import OmegaConf

        loaded = OmegaConf.load(hydra_file)
        return [str(o) for o in loaded]
    text = values.get("overrides") or ""
    return [t for t in str(text).split(" ") if t]


def _split(override: str) -> tuple[str, str]:
    key, _, value = override.partition("=")
    return key.lstrip("+~"), value


def _is_variant_key(key: str) -> bool:
    head = key.split(".")[0].split("/")[0].split("@")[0]
    if head == "scenario" and key != head:
        return True  # scenario.duration=5 changes the scene: a parameter, not a sequence name
    return head not in NOT_VARIANT and head != "hydra"


def find_jobs(run_dir: str | os.PathLike[str]) -> list[JobRecord]:
    """Every job below ``run_dir`` (a sweep folder or one job's folder), in natural order.

    Raises
    ------
    DataError
        ``run_dir`` is missing or holds no metrics.json.
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise DataError("run folder not found", path=root)
    files = sorted(root.rglob(METRICS_FILE), key=lambda p: _natural(str(p.relative_to(root))))
    if not files:
        raise DataError(f"holds no {METRICS_FILE} (is it a cuetrack-eval run folder?)", path=root)
    records = []
    for path in files:
        values = read_metrics(path)
        folder = path.parent
        job = str(folder.relative_to(root)) if folder != root else "."
        records.append(JobRecord(folder, job, values, _read_overrides(folder, values)))
    return records


def assign_variants(records: list[JobRecord]) -> None:
    """Set each record's ``variant`` (tracker + differing overrides) and pairing ``context``."""
    parsed = [dict(_split(o) for o in r.overrides) for r in records]
    keys = sorted({k for p in parsed for k in p if _is_variant_key(k) and k != "tracker"})
    varying = [k for k in keys if len({p.get(k) for p in parsed}) > 1]
    for record, params in zip(records, parsed):
        extras = [(k, params[k]) for k in varying if k in params]
        record.variant = record.tracker + (
            " (" + ", ".join(f"{k}={v}" for k, v in extras) + ")" if extras else ""
        )
        record.context = tuple((k, v) for k, v in extras if not k.startswith("tracker"))


def collect(run_dir: str | os.PathLike[str]) -> list[JobRecord]:
    """:func:`find_jobs` with variants assigned."""
    records = find_jobs(run_dir)
    assign_variants(records)
    return records


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def results_csv(records: list[JobRecord]) -> str:
    """One row per job: :data:`LEAD_COLUMNS`, then every other metrics.json key (sorted)."""
    keys = sorted({k for r in records for k in r.values} - set(LEAD_COLUMNS))
    header = [*LEAD_COLUMNS, *keys]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for r in records:
        row = {**r.values, "job": r.job, "variant": r.variant}
        writer.writerow([_cell(row.get(k)) for k in header])
    return buffer.getvalue()


def write_results_csv(records: list[JobRecord], path: str | os.PathLike[str]) -> Path:
    path = Path(path)
    atomic_write_text(path, results_csv(records))
    return path
