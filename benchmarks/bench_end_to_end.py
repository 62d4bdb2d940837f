"""The whole per-frame cost of ``cuetrack-track`` at the default config, as a user sees it.

    python benchmarks/bench_end_to_end.py                                 # both trackers, 4 families x 2 seeds
    python benchmarks/bench_end_to_end.py --trackers triangulation_kalman --families walk --seeds 0
    python benchmarks/bench_end_to_end.py --frames 60 --json out.json     # at most 60 frames a scene

Scenes are the simulator's scene families (:func:`cuetrack.sim.families.family_config`),
development seeds only (< 1000), at ``--size`` (default 640x480, two cameras), rendered once into
the scene cache (``$CUETRACK_CACHE``, the one ``cuetrack-eval sequence=family:NAME`` uses) and
read back from it. Each tracker is composed and built exactly as ``cuetrack-track tracker=NAME``
does (the ``track`` config, :func:`cuetrack.config.compose.build_tracker_for`), warmed up on the
scene's first frame and reset, then run through the scene: each frame is decoded from the
sequence folder, checked by the camera-health check and stepped, as in :func:`cuetrack.runner.run_tracker`.
OpenCV, BLAS and numba run on one thread (one core).

Every frame is timed with ``time.perf_counter`` (wall) and ``time.process_time`` (CPU of this
process, which other processes on a shared machine disturb less). Inside ``tracker.step``, cheap
``perf_counter`` spans are put around the tracker's detection calls and refinement (methods of
the built tracker's own objects are wrapped; nothing in the tracker changes):

- ``particle_filter``: the initialiser's ``detect`` and ``candidates`` (``tracker.initiator``)
  and the refinement layers (``tracker.core.refine``);
- ``triangulation_kalman`` / ``triangulation_raw``: the face searches of ``tracker.search``
  (``find``, ``full``, ``union``: the detection phase; ``near``: the search around the
  prediction, part of tracking).

A frame is of one kind: ``detecting`` (no track when the step began), ``re-detecting`` (a track,
and the step ran a detection: verification, re-detection under low evidence, a provisional
track's confirmation, the baseline's full search) or ``tracking`` (a track, no detection). The
tables give throughput with decoding excluded and included, the latency distribution per kind,
and the mean milliseconds per phase inside the step (``detect``: detection calls; ``refine``;
``track``: the rest of the step) next to decoding and the camera-health check.
"""

from __future__ import annotations

import argparse
import json
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Iterator  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

KINDS = ("detecting", "re-detecting", "tracking")
PHASES = ("decode", "health", "detect", "refine", "track")
DEFAULT_FAMILIES = ("walk", "occlusion", "turn_away", "leave_return")


# -- the machine --------------------------------------------------------------------------------


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; the platform's processor string elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_line() -> str:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (
        f"machine: {cpu_model()}, {os.cpu_count()} cores; Python {platform.python_version()}, "
        f"numpy {np.__version__}, OpenCV {cv2.__version__}; load average "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; one thread"
    )


# -- per-frame phase spans --------------------------------------------------------------------


@dataclass
class FrameRecord:
    """One frame's kind and its wall and CPU seconds per phase."""

    kind: str = "tracking"
    wall: dict[str, float] = field(default_factory=dict)
    cpu: dict[str, float] = field(default_factory=dict)

    def add(self, phase: str, wall: float, cpu: float) -> None:
        self.wall[phase] = self.wall.get(phase, 0.0) + wall
        self.cpu[phase] = self.cpu.get(phase, 0.0) + cpu


class Span:
    """Wall and CPU seconds since it was made (``perf_counter``, ``process_time``)."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def charge(self, record: FrameRecord, phase: str) -> tuple[float, float]:
        wall, cpu = time.perf_counter() - self.wall, time.process_time() - self.cpu
        record.add(phase, wall, cpu)
        return wall, cpu


class PhaseClock:
    """Spans of named phases inside a tracker's step (a span nested in another is the outer's)."""

    def __init__(self) -> None:
        self.record = FrameRecord()
        self._depth = 0

    def wrap(self, owner: Any, name: str, phase: str) -> None:
        """Replace ``owner.name`` (a bound method) by a timed one charged to ``phase``."""
        inner = getattr(owner, name)

        def timed(*args: Any, **kwargs: Any) -> Any:
            if self._depth:  # nested in a timed call: charged to the outer phase
                return inner(*args, **kwargs)
            self._depth += 1
            span = Span()
            try:
                return inner(*args, **kwargs)
            finally:
                self._depth -= 1
                span.charge(self.record, phase)

        setattr(owner, name, timed)


def instrument(tracker: Any, clock: PhaseClock) -> Callable[[], bool]:
    """Put the spans into ``tracker``; returns "is a track running?" (asked before each step)."""
    if hasattr(tracker, "initiator") and hasattr(tracker, "core"):  # particle_filter
        clock.wrap(tracker.initiator, "detect", "detect")
        clock.wrap(tracker.initiator, "candidates", "detect")
        clock.wrap(tracker.core, "refine", "refine")
        return lambda: tracker.states is not None
    search = getattr(tracker, "search", None)
    if search is not None and hasattr(search, "find"):  # the triangulation trackers
        for name in ("find", "full", "union"):
            if hasattr(search, name):
                clock.wrap(search, name, "detect")
        return lambda: getattr(tracker, "_kf", None) is not None
    return lambda: True


# -- scenes and the tracker as the command builds them ------------------------------------------


def scene_folder(family: str, seed: int, width: int, height: int) -> Path:
    """The cached sequence folder of a development family scene (rendered the first time)."""
    from cuetrack.sim.families import family_config, split_of
    from cuetrack.sim.sequence import ensure_config_sequence

    try:
        split = split_of(seed)
    except ValueError:
        split = "none"
    if split != "dev":
        raise SystemExit(f"bench_end_to_end: scene seed {seed} is not a development seed (0-999)")
    return ensure_config_sequence(family_config(family, seed, width=width, height=height))


def compose_track_config(tracker: str, overrides: list[str] = ()) -> Any:  # type: ignore[assignment]
    """The ``cuetrack-track tracker=NAME`` config with ``overrides`` (``KEY=VALUE``)."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from cuetrack.cli.common import prepare_plugins

    prepare_plugins()
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        return compose(config_name="track", overrides=[f"tracker={tracker}", *overrides])


def timed_frames(source: Any, record: Callable[[tuple[float, float]], None]) -> Iterator[Any]:
    """``source``'s frames; ``record((wall, cpu))`` gets the seconds each took to decode."""
    frames = iter(source)
    while True:
        start, cpu = time.perf_counter(), time.process_time()
        try:
            frame = next(frames)
        except StopIteration:
            return
        record((time.perf_counter() - start, time.process_time() - cpu))
        yield frame


def run_scene(
    tracker_name: str, cfg: Any, folder: Path, max_frames: int | None
) -> tuple[list[FrameRecord], float, float]:
    """Run one tracker over one scene; returns the frame records, wall and CPU seconds."""
    from cuetrack.config.compose import build_tracker_for
    from cuetrack.interfaces import Frame
    from cuetrack.io.camera_health import CameraHealth, CameraHealthConfig
    from cuetrack.io.sequence import SequenceFolder

    source = SequenceFolder(folder)
    tracker = build_tracker_for(cfg, source.rig)
    first = source.first_frame() if hasattr(source, "first_frame") else next(iter(source))
    tracker.step(first)  # warm-up: cascades, models and compiled kernels loaded
    tracker.step(Frame(1, first.timestamp + 1.0 / max(source.fps, 1.0), first.images))
    tracker.reset()

    clock = PhaseClock()
    tracking = instrument(tracker, clock)
    health = CameraHealth(CameraHealthConfig(**cfg.camera_health))
    records: list[FrameRecord] = []
    decode_spans: list[tuple[float, float]] = []
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for frame in timed_frames(source, decode_spans.append):
        if max_frames is not None and len(records) >= max_frames:
            break
        clock.record = record = FrameRecord()
        record.add("decode", *decode_spans[-1])
        span = Span()
        frame = health.check(frame)
        span.charge(record, "health")
        had_track = tracking()
        span = Span()
        tracker.step(frame)
        wall, cpu = time.perf_counter() - span.wall, time.process_time() - span.cpu
        inner = [
            sum(d.get(p, 0.0) for p in ("detect", "refine")) for d in (record.wall, record.cpu)
        ]
        record.add("track", max(wall - inner[0], 0.0), max(cpu - inner[1], 0.0))
        if not had_track:
            record.kind = "detecting"
        elif record.wall.get("detect", 0.0) > 0:
            record.kind = "re-detecting"
        records.append(record)
    return records, time.perf_counter() - wall0, time.process_time() - cpu0


# -- tables ---------------------------------------------------------------------------------------


def latency_ms(r: FrameRecord, clock: str) -> float:
    """The frame's latency without decoding (health check + step), wall or CPU milliseconds."""
    times = r.wall if clock == "wall" else r.cpu
    return 1000 * sum(v for k, v in times.items() if k != "decode")


def percentiles(prefix: str, values: np.ndarray) -> dict:
    return {
        f"{prefix}p50": float(np.percentile(values, 50)),
        f"{prefix}p99": float(np.percentile(values, 99)),
        f"{prefix}max": float(values.max()),
    }


def summary_row(tracker: str, records: list[FrameRecord], wall: float, cpu: float) -> dict:
    """Throughput (decoding excluded, included) by wall and CPU time; latency over all frames."""
    row: dict[str, Any] = {"tracker": tracker, "frames": len(records)}
    for clock in ("wall", "cpu"):
        lat = np.array([latency_ms(r, clock) for r in records])
        decode = sum((r.wall if clock == "wall" else r.cpu).get("decode", 0.0) for r in records)
        row[f"fps_{clock}"] = len(records) / (lat.sum() / 1000)
        row[f"fps_{clock}_decoding"] = len(records) / (lat.sum() / 1000 + decode)
        row.update(percentiles(f"{clock}_", lat))
    row.update(wall_s=wall, cpu_s=cpu)
    return row


def kind_rows(tracker: str, records: list[FrameRecord]) -> list[dict]:
    """Per frame kind: share, latency percentiles (wall, CPU) and mean CPU ms per phase."""
    rows = []
    for kind in KINDS:
        sel = [r for r in records if r.kind == kind]
        if not sel:
            continue
        row: dict[str, Any] = {"tracker": tracker, "kind": kind, "frames": len(sel)}
        row["share"] = len(sel) / len(records)
        for clock in ("wall", "cpu"):
            row.update(percentiles(f"{clock}_", np.array([latency_ms(r, clock) for r in sel])))
        for phase in PHASES:
            row[f"{phase}_cpu"] = 1000 * float(np.mean([r.cpu.get(phase, 0.0) for r in sel]))
        rows.append(row)
    return rows


def print_table(title: str, rows: list[dict], columns: list[str]) -> None:
    def cell(column: str, value: Any) -> str:
        if column == "share":
            return f"{100 * value:.0f} %"
        return f"{value:.1f}" if isinstance(value, float) else str(value)

    print(f"\n{title}\n")
    print("| " + " | ".join(columns) + " |")
    print("|" + "|".join("---" if c in ("tracker", "kind") else "---:" for c in columns) + "|")
    for row in rows:
        print("| " + " | ".join(cell(c, row[c]) for c in columns) + " |")


def parse_list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trackers", default="particle_filter,triangulation_kalman")
    parser.add_argument("--families", default=",".join(DEFAULT_FAMILIES))
    parser.add_argument("--seeds", default="0,1", help="development scene seeds (< 1000)")
    parser.add_argument("--frames", type=int, default=None, help="at most this many a scene")
    parser.add_argument("--size", default="640x480", help="image size WIDTHxHEIGHT")
    parser.add_argument("--json", default=None, help="also write every row to this file")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="a config override as cuetrack-track takes it (repeatable), e.g. "
        "tracker.search_budget_px=80000",
    )  # fmt: skip
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
        seeds = [int(s) for s in parse_list(args.seeds)]
    except ValueError:
        raise SystemExit(
            f"bench_end_to_end: bad --size or --seeds: {args.size!r}, {args.seeds!r}"
        ) from None
    trackers, families = parse_list(args.trackers), parse_list(args.families)

    print(machine_line())
    if args.set:
        print("overrides: " + " ".join(args.set))
    scenes = [(f, s, scene_folder(f, s, width, height)) for f in families for s in seeds]
    print(
        f"scenes (development split, {width}x{height}, two cameras): "
        + ", ".join(f"{f}@{s}" for f, s, _ in scenes)
    )
    summaries, kinds = [], []
    for name in trackers:
        cfg = compose_track_config(name, args.set)
        records: list[FrameRecord] = []
        wall = cpu = 0.0
        for _, _, folder in scenes:
            r, w, c = run_scene(name, cfg, folder, args.frames)
            records += r
            wall += w
            cpu += c
        summaries.append(summary_row(name, records, wall, cpu))
        kinds += kind_rows(name, records)
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"load average after the runs: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")

    print_table(
        "End to end: frames/s with decoding excluded and included, by wall time and by this "
        "process's CPU time; frame latency without decoding (ms, wall and CPU); wall and CPU "
        "seconds of the runs",
        summaries,
        ["tracker", "frames", "fps_wall", "fps_wall_decoding", "fps_cpu", "fps_cpu_decoding",
         "wall_p50", "wall_p99", "wall_max", "cpu_p50", "cpu_p99", "cpu_max", "wall_s", "cpu_s"],
    )  # fmt: skip
    print_table(
        "Per frame kind: latency without decoding (ms, wall and CPU) and mean CPU ms per phase",
        kinds,
        ["tracker", "kind", "frames", "share", "wall_p50", "wall_p99", "wall_max", "cpu_p50",
         "cpu_p99", "cpu_max"] + [f"{p}_cpu" for p in PHASES],
    )  # fmt: skip
    if args.json:
        Path(args.json).write_text(
            json.dumps({"machine": machine_line(), "summary": summaries, "kinds": kinds}, indent=2)
        )
        print(f"\nrows: {args.json}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
