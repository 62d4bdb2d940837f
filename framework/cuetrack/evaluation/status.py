"""Job and sweep status files: which run a job folder's files belong to, and how the job ended.

``status.json`` (one per job folder) is written when a job starts (``"status": "running"``, a
fresh ``run_id``, what runs) and rewritten when it ends (``done``, ``skipped``, ``failed`` with a
one-line ``reason``, or ``interrupted``). A job killed outright never gets its end written: the
report shows it as interrupted. ``metrics.json`` carries the same ``run_id``, so a metrics.json
of another run is never taken for this one's; and before a job starts, the outputs an older run
left in its folder are moved into ``.stale/`` (kept, never deleted; hidden from the report).

``sweep.json`` (one per sweep folder) is written when a ``cuetrack-eval -m`` sweep starts: a
``sweep_id`` every job records, and the planned jobs, so the report can tell the jobs of this
sweep from those an older sweep left in the same folder, and name planned jobs that never
started.
"""

from __future__ import annotations

import json
import os
import socket
import uuid
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from cuetrack.io._csv import atomic_write_text

STATUS_FILE = "status.json"
SWEEP_FILE = "sweep.json"
#: Where a job's outputs from an older run go (a hidden folder: the report never reads it).
STALE_DIR = ".stale"

RUNNING = "running"
DONE = "done"
SKIPPED = "skipped"
FAILED = "failed"
INTERRUPTED = "interrupted"
#: A job folder whose files belong to another run (only the report says this).
STALE = "stale"
ENDED = (DONE, SKIPPED, FAILED, INTERRUPTED)


def new_id() -> str:
    """A fresh run or sweep id (random, 12 hex digits)."""
    return uuid.uuid4().hex[:12]


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _write(path: Path, data: dict[str, Any]) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, default=str) + "\n")


def _read(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def set_aside(folder: Path, names: tuple[str, ...]) -> Path | None:
    """Move the files ``names`` an older run left in ``folder`` into ``folder/.stale/<when>/``.

    Returns
    -------
    Path or None
        Where they went (None if there were none).
    """
    present = [folder / n for n in names if (folder / n).exists()]
    if not present:
        return None
    old = _read(folder / STATUS_FILE) or {}
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S%f")
    target = folder / STALE_DIR / f"{stamp}-{old.get('run_id', 'unknown')}"
    target.mkdir(parents=True, exist_ok=False)
    for path in present:
        os.replace(path, target / path.name)
    return target


def start_job(
    folder: Path, identity: dict[str, Any], sweep_id: str | None, job_num: int | None
) -> dict[str, Any]:
    """Write ``status.json`` as ``running`` with a fresh run id; returns what was written."""
    status = {
        "status": RUNNING,
        "run_id": new_id(),
        "sweep_id": sweep_id,
        "job_num": job_num,
        "started": now(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
        **identity,
    }
    _write(folder / STATUS_FILE, status)
    return status


def end_job(folder: Path, status: dict[str, Any], state: str, reason: str | None = None) -> None:
    """Rewrite ``status.json`` with how the job ended (``state`` of :data:`ENDED`)."""
    if state not in ENDED:
        raise ValueError(f"state must be one of {ENDED}, got {state!r}")
    status = {**status, "status": state, "ended": now()}
    if reason:
        status["reason"] = " ".join(str(reason).split())
    _write(folder / STATUS_FILE, status)


def read_status(folder: Path) -> dict[str, Any] | None:
    """A job folder's ``status.json`` (None if absent; ``{"status": "unreadable"}`` if broken)."""
    path = folder / STATUS_FILE
    if not path.exists():
        return None
    return _read(path) or {"status": "unreadable"}


def start_sweep(sweep_dir: Path, jobs: list[list[str]] | None) -> str:
    """Write ``sweep.json`` (a fresh sweep id, the planned jobs' overrides); returns the id."""
    sweep_id = new_id()
    sweep_dir.mkdir(parents=True, exist_ok=True)
    data: dict[str, Any] = {"sweep_id": sweep_id, "started": now()}
    if jobs is not None:
        data["jobs"] = [list(j) for j in jobs]
    _write(sweep_dir / SWEEP_FILE, data)
    return sweep_id


def read_sweep(sweep_dir: Path) -> dict[str, Any] | None:
    """A sweep folder's ``sweep.json`` (None if absent or unreadable)."""
    return _read(sweep_dir / SWEEP_FILE)


def error_line(exc: BaseException) -> str:
    """One line saying why a job failed: the message of a user's error, else type and message."""
    from cuetrack.errors import CuetrackError

    text = " ".join(str(exc).split())
    if isinstance(exc, CuetrackError):
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
