"""Collecting the jobs of a run folder: every job folder below it -> records and results.csv.

A job folder holds a ``metrics.json`` or a ``status.json`` (:mod:`cuetrack.evaluation.status`);
folders whose name starts with a dot (``.stale``, ``.hydra``, ``.submitit``) are never read. A
record's *state* says how the job ended: ``done``, ``skipped``, ``failed`` (with a one-line
reason), ``interrupted`` (status ``running``: started, never ended), or ``stale`` (its files
belong to another run or, in a sweep folder with ``sweep.json``, to an older sweep). Only done
jobs give numbers; the report marks the others.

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
from cuetrack.evaluation import status as job_status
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
LEAD_COLUMNS = (
    "job",
    "state",
    "sequence",
    "tracker",
    "variant",
    "seed",
    "scene_seed",
    *REQUIRED_KEYS,
)
#: Keys of status.json that say what a job was (a job that wrote no metrics.json).
IDENTITY_KEYS = (
    "tracker",
    "sequence",
    "sequence_path",
    "scenario",
    "scene_seed",
    "seed",
    "family",
    "split",
    "overrides",
)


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
    state : str
        ``done``, ``skipped``, ``failed``, ``interrupted`` or ``stale``.
    reason : str
        Why a job is not done (one line; empty for a done job).
    status : dict or None
        Its status.json.
    """

    folder: Path
    job: str
    values: dict[str, Any]
    overrides: list[str] = field(default_factory=list)
    variant: str = ""
    context: tuple[tuple[str, str], ...] = ()
    state: str = job_status.DONE
    reason: str = ""
    status: dict[str, Any] | None = None

    @property
    def skipped(self) -> bool:
        return self.state == job_status.SKIPPED

    @property
    def done(self) -> bool:
        return self.state == job_status.DONE

    @property
    def unfinished(self) -> bool:
        """Failed or interrupted: a job that should have given numbers and did not."""
        return self.state in (job_status.FAILED, job_status.INTERRUPTED)

    @property
    def mark(self) -> str:
        """How the report shows a job that is not done: ``failed: <reason>``, ``interrupted``."""
        if self.state == job_status.FAILED:
            return f"failed: {self.reason}" if self.reason else "failed"
        if self.state == job_status.INTERRUPTED:
            return f"interrupted ({self.reason})" if self.reason else "interrupted"
        return self.state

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


def _hidden(path: Path, root: Path) -> bool:
    return any(part.startswith(".") for part in path.relative_to(root).parts)


def _job_record(root: Path, folder: Path) -> JobRecord:
    """One job folder's record, its state judged from status.json and metrics.json."""
    job = str(folder.relative_to(root)) if folder != root else "."
    status = job_status.read_status(folder)
    values: dict[str, Any] | None = None
    problem = ""
    if (folder / METRICS_FILE).exists():
        try:
            values = read_metrics(folder / METRICS_FILE)
        except DataError as exc:
            problem = str(exc)
    identity = {k: status.get(k) for k in IDENTITY_KEYS if k in status} if status else {}
    state, reason = job_status.DONE, ""
    if status is None:  # a job of an older cuetrack, or written by hand: metrics.json only
        if values is None:
            state, reason = job_status.FAILED, problem
        elif values.get("skipped"):
            state = job_status.SKIPPED
        elif values.get("interrupted"):
            state, reason = job_status.INTERRUPTED, "interrupted (Ctrl-C)"
    else:
        said = str(status.get("status"))
        same_run = values is not None and values.get("run_id") == status.get("run_id")
        if said == job_status.RUNNING:
            state, reason = job_status.INTERRUPTED, f"started {status.get('started')}, never ended"
        elif said in (job_status.FAILED, job_status.INTERRUPTED):
            state, reason = said, str(status.get("reason") or "")
        elif said in (job_status.DONE, job_status.SKIPPED):
            if values is None:
                state = job_status.FAILED
                reason = problem or f"status '{said}' but no {METRICS_FILE}"
            elif not same_run:
                state = job_status.STALE
                reason = f"{METRICS_FILE} is from another run than status.json"
            else:
                state = said
                reason = str(values.get("skipped") or "") if said == job_status.SKIPPED else ""
        else:
            state, reason = job_status.FAILED, f"status.json unreadable ({said})"
    if state not in (job_status.DONE, job_status.SKIPPED) or values is None:
        values = {**(values if state == job_status.STALE and values else {}), **identity}
    if state == job_status.SKIPPED:
        values.setdefault("skipped", reason or "skipped")
    return JobRecord(
        folder,
        job,
        values,
        _read_overrides(folder, values),
        state=state,
        reason=reason,
        status=status,
    )


def find_jobs(run_dir: str | os.PathLike[str]) -> list[JobRecord]:
    """Every job below ``run_dir`` (a sweep folder or one job's folder), in natural order.

    Raises
    ------
    DataError
        ``run_dir`` is missing or holds no job (no metrics.json or status.json).
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise DataError("run folder not found", path=root)
    folders = {
        path.parent
        for name in (METRICS_FILE, job_status.STATUS_FILE)
        for path in root.rglob(name)
        if not _hidden(path, root)
    }
    if not folders:
        raise DataError(f"holds no {METRICS_FILE} (is it a cuetrack-eval run folder?)", path=root)
    ordered = sorted(folders, key=lambda p: _natural(str(p.relative_to(root))))
    return [_job_record(root, folder) for folder in ordered]


@dataclass
class SweepJobs:
    """The jobs of a run folder, sorted by whether they belong to its latest sweep.

    Attributes
    ----------
    records : list of JobRecord
        The jobs of this run (of the sweep in ``sweep.json``, when there is one), every state.
    stale : list of JobRecord
        Job folders of another run or an older sweep in the same folder: never in a table.
    missing : list of str
        Planned jobs (``sweep.json``) that never started: their overrides.
    planned : int
        Jobs planned (or found, without ``sweep.json``).
    """

    records: list[JobRecord]
    stale: list[JobRecord] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    planned: int = 0

    @property
    def unfinished(self) -> list[str]:
        """One line per job that failed, was interrupted or never started."""
        lines = [f"{r.job}: {r.mark}" for r in self.records if r.unfinished]
        return lines + [f"never started: {m}" for m in self.missing]


def collect_sweep(run_dir: str | os.PathLike[str]) -> SweepJobs:
    """:func:`find_jobs`, split by ``sweep.json`` into this sweep's jobs and stale ones."""
    root = Path(run_dir)
    records = find_jobs(root)
    sweep = job_status.read_sweep(root)
    sweep_id = None if sweep is None else sweep.get("sweep_id")
    current, stale = [], []
    for r in records:
        if r.state == job_status.STALE:
            stale.append(r)
        elif sweep_id is not None and (r.status or {}).get("sweep_id") != sweep_id:
            r.state, r.reason = job_status.STALE, "from an older sweep in this folder"
            stale.append(r)
        else:
            current.append(r)
    missing: list[str] = []
    planned = len(current)
    if sweep is not None and isinstance(sweep.get("jobs"), list):
        jobs = sweep["jobs"]
        planned = len(jobs)
        started = {(r.status or {}).get("job_num") for r in current}
        missing = [
            " ".join(str(o) for o in job) or "(no overrides)"
            for k, job in enumerate(jobs)
            if k not in started
        ]
    assign_variants(current)
    return SweepJobs(current, stale, missing, planned)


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
    """The jobs of this run (:func:`collect_sweep`, stale ones left out), variants assigned."""
    return collect_sweep(run_dir).records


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
        row = {**r.values, "job": r.job, "variant": r.variant, "state": r.mark}
        writer.writerow([_cell(row.get(k)) for k in header])
    return buffer.getvalue()


def write_results_csv(records: list[JobRecord], path: str | os.PathLike[str]) -> Path:
    path = Path(path)
    atomic_write_text(path, results_csv(records))
    return path
