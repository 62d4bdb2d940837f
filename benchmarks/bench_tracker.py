"""Speed and memory of the particle filter's tracking step on one core; one command runs it all.

    python benchmarks/bench_tracker.py --quick              # < 1 min: 320x240 and 640x480
    python benchmarks/bench_tracker.py                      # 100..6400 particles x 320x240..1280x720
    python benchmarks/bench_tracker.py --json out.json      # also write every row as JSON
    python benchmarks/bench_tracker.py --kernels both       # compiled (numba) and numpy kernels
    python benchmarks/bench_tracker.py --refine-cues ''     # other cues (also --cues a,b,c)
    python benchmarks/bench_tracker.py --cameras 2,3,4     # cost per camera (views repeated)

Frames of the simulator's ``walk`` scene are rendered first (not timed). The tracker starts on
the first frame and then steps through the rest; every step gets a fresh frame (empty cache),
as from a source. Times are CPU seconds of this process (``time.process_time``) with OpenCV,
BLAS and numba on one thread, so a busy machine inflates them less than wall time; each row is
the median over ``--repeats`` passes.

Tables printed:

1. The tracking step: frames per second and milliseconds per stage, exclusive (a stage's time
   excludes the stages it calls): ``colour`` (the per-frame image work on the region the
   particles cover: HSV conversion and binning shared by the skin and body cues, and the stereo
   cue's grey crop and blur), ``skin``, ``body``, ``stereo`` (sampling and scoring only),
   ``project`` (particles into every camera), ``motion``,
   ``resample``, and ``bookkeeping`` (the rest of the step: weights, estimate, evidence).
2. The per-particle reference cues (``benchmarks/reference_cues.py``: calcHist/compareHist in a
   Python loop) against the production skin + body cues on the same particles and frames, and
   the whole step with the reference cues in place of the production ones.
3. The detection phase (skin regions + Viola-Jones face detection in both images) per size.
4. Memory over a long run of frames generated on the fly (the rendered frames cycled with fresh
   timestamps): resident set size sampled along the run, and tracemalloc's peak over a window
   early and late in the run.
"""

from __future__ import annotations

import argparse
import json
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import importlib.util  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from cuetrack.cli.common import prepare_plugins  # noqa: E402
from cuetrack.config.build import BuildContext  # noqa: E402
from cuetrack.filtering import sir as sir_module  # noqa: E402
from cuetrack.interfaces import Frame  # noqa: E402
from cuetrack.sim import SimulatedSource  # noqa: E402
from cuetrack.vision import kernels  # noqa: E402
from cuetrack.vision.colour import LazyImage  # noqa: E402
from cuetrack_plugins.stereo import cue as stereo_cue  # noqa: E402

STAGES = ("colour", "skin", "body", "stereo", "project", "motion", "resample", "bookkeeping")


def load_reference():
    path = Path(__file__).resolve().parent / "reference_cues.py"
    spec = importlib.util.spec_from_file_location("reference_cues", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class StageClock:
    """Exclusive CPU seconds per named stage: a stage called inside another is charged to itself."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self._stack: list[list] = []  # [name, start, seconds of nested stages]

    def wrap(self, name: str, fn):
        def timed(*args, **kwargs):
            self._stack.append([name, time.process_time(), 0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                stage, start, nested = self._stack.pop()
                spent = time.process_time() - start
                self.seconds[stage] = self.seconds.get(stage, 0.0) + spent - nested
                if self._stack:
                    self._stack[-1][2] += spent

        return timed

    def reset(self) -> None:
        self.seconds = {}


def render(
    width: int, height: int, n_frames: int, seed: int = 0, cameras: int = 2
) -> tuple[SimulatedSource, list[Frame]]:
    source = SimulatedSource("walk", seed=seed, width=width, height=height, n_frames=n_frames)
    frames = list(source)
    if cameras == 2:
        return source, frames
    return RepeatedCameras(source, cameras), [RepeatedCameras.frame(f, cameras) for f in frames]


class RepeatedCameras:
    """The rendered stereo pair as a rig of ``n`` cameras (the two views repeated in turn).

    The simulator renders two cameras; for how the step's cost grows with the number of
    cameras, cameras 2, 3, ... repeat views 0, 1, ... (the same pixels, so the same work per
    camera and per pair of cameras as distinct views would cost; it says nothing of accuracy).
    """

    def __init__(self, source: SimulatedSource, n: int) -> None:
        self.source = source
        self.rig = source.rig.subset([c % 2 for c in range(n)])

    def __len__(self) -> int:
        return len(self.source)

    def truth_at(self, index: int):
        return self.source.truth_at(index)

    @staticmethod
    def frame(frame: Frame, n: int) -> Frame:
        return Frame(frame.index, frame.timestamp, tuple(frame.images[c % 2] for c in range(n)))


TRACKER_OVERRIDES: dict = {}
"""``--cues`` / ``--refine-cues``: tracker parameters other than its defaults."""


def stages(tracker) -> tuple[str, ...]:
    """The timed stages: :data:`STAGES` with the tracker's other cues after the stereo cue."""
    names = [c.name for c in [*tracker.cues, *tracker.refine_cues]]
    extra = tuple(dict.fromkeys(c for c in names if c not in STAGES))
    return STAGES[:4] + extra + STAGES[4:]


def build_tracker(host, source, n_particles: int, seed: int = 0):
    context = BuildContext(registry=host.registry, rig=source.rig, seed=seed)
    params = {"n_particles": n_particles, **TRACKER_OVERRIDES}
    return context.build("tracker", "particle_filter", params, path="tracker")


def fresh(frame: Frame, index: int | None = None, timestamp: float | None = None) -> Frame:
    """The frame with an empty cache (as a source delivers it)."""
    return Frame(
        frame.index if index is None else index,
        frame.timestamp if timestamp is None else timestamp,
        frame.images,
    )


class TruthInitialiser:
    """Starts the cloud at the simulator's true head (3 cm spread), face boxes from its projection.

    Viola-Jones does not find the small faces of the 320 x 240 scene; the step benchmark times
    tracking, so it starts every size the same way (the detection phase is timed on its own).
    """

    def __init__(self, source: SimulatedSource) -> None:
        self.source = source

    def initialise(self, frame: Frame, n_particles: int, rng: np.random.Generator):
        from cuetrack.interfaces import Initialisation
        from cuetrack.sim.true_target import true_target
        from cuetrack.state import make_states

        truth = self.source.truth_at(frame.index % len(self.source))
        if truth is None:
            return None
        head, radius = np.asarray(truth[:3], dtype=np.float64), float(truth[3])
        states = make_states(head + rng.normal(0.0, 0.03, (n_particles, 3)), radius=radius)
        target = true_target(self.source.rig, head, radius)
        return Initialisation(states, np.zeros(n_particles), target)


def started_tracker(host, source, frames, n_particles):
    """A tracker started on the first frame (:class:`TruthInitialiser`); the rest of the frames."""
    tracker = build_tracker(host, source, n_particles)
    tracker.initiator.initialiser = TruthInitialiser(source)
    for k, frame in enumerate(frames):
        tracker.step(fresh(frame))
        if tracker.states is not None:
            return tracker, frames[k + 1 :]
    raise SystemExit("the tracker did not start on the rendered frames")


def instrument(tracker, clock: StageClock):
    """Wrap the tracker's stages with the clock; returns a function that undoes it."""
    undo = []
    motion = tracker.core.motion
    original_propagate = motion.propagate
    motion.propagate = clock.wrap("motion", original_propagate)
    undo.append(lambda: setattr(motion, "propagate", original_propagate))
    for cue in [*tracker.cues, *tracker.refine_cues]:
        original = cue.log_likelihood
        cue.log_likelihood = clock.wrap(cue.name, original)
        undo.append(lambda cue=cue, original=original: setattr(cue, "log_likelihood", original))
    core = tracker.core  # the SIR steps: resampling and every projection of particles
    original_resampler = core.resampler
    core.resampler = clock.wrap("resample", original_resampler)
    undo.append(lambda: setattr(core, "resampler", original_resampler))
    original_project = sir_module.project_particles
    sir_module.project_particles = clock.wrap("project", original_project)
    undo.append(lambda: setattr(sir_module, "project_particles", original_project))
    original_fill = LazyImage._fill
    LazyImage._fill = clock.wrap("colour", original_fill)
    undo.append(lambda: setattr(LazyImage, "_fill", original_fill))
    original_grey = stereo_cue.blurred_grey  # the stereo cue's per-frame grey crop and blur
    stereo_cue.blurred_grey = clock.wrap("colour", original_grey)
    undo.append(lambda: setattr(stereo_cue, "blurred_grey", original_grey))

    def restore() -> None:
        for fn in reversed(undo):
            fn()

    return restore


def bench_step(host, source, frames, n_particles: int, repeats: int) -> dict:
    """Frames per second and per-stage milliseconds of the tracking step (median over repeats)."""
    passes = []
    for _ in range(repeats):
        tracker, rest = started_tracker(host, source, frames, n_particles)
        clock = StageClock()
        restore = instrument(tracker, clock)
        total = 0.0
        try:
            for frame in rest:
                f = fresh(frame)
                t0 = time.process_time()
                tracker.step(f)
                total += time.process_time() - t0
        finally:
            restore()
        steps = len(rest)
        row = {"ms_step": 1000 * total / steps}
        timed = stages(tracker)
        for stage in timed[:-1]:
            row[f"ms_{stage}"] = 1000 * clock.seconds.get(stage, 0.0) / steps
        row["ms_bookkeeping"] = row["ms_step"] - sum(row[f"ms_{s}"] for s in timed[:-1])
        passes.append(row)
    out = {k: statistics.median(p[k] for p in passes) for k in passes[0]}
    out["fps"] = 1000.0 / out["ms_step"]
    return out


def bench_reference(host, source, frames, n_particles: int, n_frames: int) -> dict:
    """Per-particle reference skin + body cues against the production ones, same particles and frames."""
    reference = load_reference()
    tracker, rest = started_tracker(host, source, frames, n_particles)
    cues = {cue.name: cue for cue in tracker.cues}
    prod, ref, max_diff = [], [], 0.0
    for frame in rest[:n_frames]:
        tracker.step(fresh(frame))  # move the cloud on as tracking does
        if tracker.states is None:
            break
        views = sir_module.project_particles(tracker.rig, tracker.states, frame)
        f = fresh(frame)
        t0 = time.process_time()
        got = cues["skin"].log_likelihood(views, f) + cues["body"].log_likelihood(views, f)
        prod.append(time.process_time() - t0)
        t0 = time.process_time()
        f = fresh(frame)
        expected = reference.skin_log_likelihood(
            cues["skin"], views, f
        ) + reference.body_log_likelihood(cues["body"], views, f)
        ref.append(time.process_time() - t0)
        max_diff = max(max_diff, float(np.max(np.abs(got - expected))))
    return {
        "ms_prod_skin_body": 1000 * statistics.median(prod),
        "ms_ref_skin_body": 1000 * statistics.median(ref),
        "max_abs_diff": max_diff,
    }


def bench_detection(host, source, frames, repeats: int) -> dict:
    """CPU milliseconds of the initialiser (skin regions + Viola-Jones in every camera) on a frame."""
    tracker = build_tracker(host, source, 400)
    rng = np.random.default_rng(0)
    times, found = [], 0
    for frame in frames[:repeats]:
        f = fresh(frame)
        t0 = time.process_time()
        init = tracker.initiator.initialiser.initialise(f, 400, rng)
        times.append(time.process_time() - t0)
        found += init is not None
    return {"ms_detect": 1000 * statistics.median(times), "found": f"{found}/{len(times)}"}


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def bench_memory(host, source, frames, n_particles: int, n_steps: int, window: int = 200) -> dict:
    """RSS along ``n_steps`` frames cycled from ``frames``, and tracemalloc peaks early and late."""
    tracker = build_tracker(host, source, n_particles)
    tracker.initiator.initialiser = TruthInitialiser(source)
    dt = float(np.median(np.diff([f.timestamp for f in frames]))) if len(frames) > 1 else 1 / 15
    samples, peaks = [], {}
    t0 = time.process_time()
    for k in range(n_steps):
        src = frames[k % len(frames)]
        tracker.step(Frame(k, k * dt, src.images))
        if k in (n_steps // 10, n_steps - window - 1):
            tracemalloc.start()
        if k in (n_steps // 10 + window, n_steps - 1):
            peaks["early" if k < n_steps // 2 else "late"] = (
                tracemalloc.get_traced_memory()[1] / 2**20
            )
            tracemalloc.stop()
        if k % max(n_steps // 20, 1) == 0 or k == n_steps - 1:
            samples.append(rss_mb())
    half = len(samples) // 2
    return {
        "steps": n_steps,
        "cpu_s": time.process_time() - t0,
        "rss_mb_first_half_max": max(samples[1:half] or samples[:1]),
        "rss_mb_second_half_max": max(samples[half:]),
        "tracemalloc_peak_mb_early": peaks.get("early", float("nan")),
        "tracemalloc_peak_mb_late": peaks.get("late", float("nan")),
    }


def print_table(title: str, rows: list[dict], columns: list[str]) -> None:
    print(f"\n{title}")
    print(" | ".join(f"{c:>11}" for c in columns))
    for r in rows:
        cells = []
        for c in columns:
            v = r.get(c, "")
            cells.append(f"{v:>11.2f}" if isinstance(v, float) else f"{v!s:>11}")
        print(" | ".join(cells))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="small run (< 1 min): 320x240 and 640x480, fewer frames",
    )
    parser.add_argument("--particles", default=None, help="comma list (default 100,400,1600,6400)")
    parser.add_argument(
        "--sizes", default=None, help="comma list WxH (default 320x240,640x480,1280x720)"
    )
    parser.add_argument(
        "--frames", type=int, default=None, help="rendered frames per size (default 40, quick 12)"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=None,
        help="passes per row, median reported (default 3, quick 1)",
    )
    parser.add_argument(
        "--kernels",
        choices=("auto", "numpy", "both"),
        default="auto",
        help="compiled loops (numba when installed), numpy twins, or both",
    )
    parser.add_argument(
        "--memory-steps",
        type=int,
        default=None,
        help="frames of the long run (default 10000, quick 1000)",
    )
    parser.add_argument(
        "--cameras",
        default="2",
        help="comma list of camera counts (default 2; more repeat the rendered pair's views)",
    )
    parser.add_argument("--json", default=None, help="write all rows to this JSON file")
    parser.add_argument(
        "--cues", default=None, help="comma list of the tracker's cues (default: the tracker's own)"
    )
    parser.add_argument(
        "--refine-cues",
        default=None,
        help="comma list of its refining cues ('' for none; default: the tracker's own)",
    )
    args = parser.parse_args(argv)
    quick = args.quick
    if args.cues:
        TRACKER_OVERRIDES["cues"] = args.cues.split(",")
    if args.refine_cues is not None:
        TRACKER_OVERRIDES["refine"] = {"cues": [c for c in args.refine_cues.split(",") if c]}
    particles = [
        int(v)
        for v in (args.particles or ("100,400,1600" if quick else "100,400,1600,6400")).split(",")
    ]
    sizes = [
        tuple(int(v) for v in s.split("x"))
        for s in (args.sizes or ("320x240,640x480" if quick else "320x240,640x480,1280x720")).split(
            ","
        )
    ]
    n_frames = args.frames or (12 if quick else 40)
    repeats = args.repeats or (1 if quick else 3)
    memory_steps = args.memory_steps or (1000 if quick else 10000)
    paths = {
        "auto": [kernels.HAVE_NUMBA],
        "numpy": [False],
        "both": [True, False] if kernels.HAVE_NUMBA else [False],
    }[args.kernels]
    cv2.setNumThreads(1)
    host = prepare_plugins()
    print(
        f"cuetrack tracking step, {os.cpu_count()} CPUs, one thread; numba {'available' if kernels.HAVE_NUMBA else 'not installed'}; "
        f"load average {os.getloadavg()[0]:.2f}",
        flush=True,
    )

    step_rows, ref_rows, detect_rows = [], [], []
    camera_counts = [int(v) for v in args.cameras.split(",")]
    rendered = {}
    for width, height in sizes:
        rendered[(width, height)] = render(width, height, n_frames)
    extra_rigs = {}  # the 640x480 (or first) size with other numbers of cameras
    base_size = (640, 480) if (640, 480) in rendered else sizes[0]
    for n_cams in camera_counts:
        if n_cams != 2:
            source, frames = rendered[base_size]
            extra_rigs[n_cams] = (
                RepeatedCameras(source, n_cams),
                [RepeatedCameras.frame(f, n_cams) for f in frames],
            )
    for compiled in paths:
        kernels.ENABLED = compiled
        label = "numba" if compiled else "numpy"
        runs = [(size, 2, src) for size, src in rendered.items() if 2 in camera_counts]
        runs += [(base_size, n_cams, src) for n_cams, src in extra_rigs.items()]
        for (width, height), n_cams, (source, frames) in runs:
            for n in particles:
                row = {
                    "kernels": label,
                    "size": f"{width}x{height}",
                    "cameras": n_cams,
                    "particles": n,
                }
                row.update(bench_step(host, source, frames, n, repeats))
                step_rows.append(row)
                print(
                    f"  {label} {width}x{height} {n_cams} cameras {n:5d} particles: "
                    f"{row['fps']:.1f} fps",
                    file=sys.stderr,
                    flush=True,
                )
        source, frames = (
            rendered[(640, 480)] if (640, 480) in rendered else next(iter(rendered.values()))
        )
        ref = bench_reference(host, source, frames, 400, 3 if quick else 8)
        step = (
            next(
                r
                for r in step_rows
                if r["kernels"] == label
                and r["particles"] == 400
                and r["cameras"] == 2
                and r["size"] == f"{source.rig.cameras[0].width}x{source.rig.cameras[0].height}"
            )
            if 400 in particles and 2 in camera_counts
            else None
        )
        ref_row = {
            "kernels": label,
            "size": f"{source.rig.cameras[0].width}x{source.rig.cameras[0].height}",
            "particles": 400,
            **ref,
        }
        ref_row["ratio_skin_body"] = ref["ms_ref_skin_body"] / ref["ms_prod_skin_body"]
        if step is not None:
            # The step with the reference skin and body cues in place of the production ones
            # (as bench_reference timed both: each on a fresh frame, its conversions included;
            # the stereo cue's grey crop, also in the ``colour`` stage, stays in the step).
            ref_step = step["ms_step"] - ref["ms_prod_skin_body"] + ref["ms_ref_skin_body"]
            ref_row["ms_step_ref"] = ref_step
            ref_row["ratio_step"] = ref_step / step["ms_step"]
        ref_rows.append(ref_row)
    kernels.ENABLED = kernels.HAVE_NUMBA
    for (width, height), (source, frames) in rendered.items():
        detect_rows.append(
            {
                "size": f"{width}x{height}",
                **bench_detection(host, source, frames, 3 if quick else 5),
            }
        )
    source, frames = rendered[sizes[0]]
    memory = {
        "size": f"{sizes[0][0]}x{sizes[0][1]}",
        "particles": 400,
        **bench_memory(host, source, frames, 400, memory_steps),
    }

    # The stage columns of the rows (bench_step times the tracker's own cues).
    stage_columns = [k for k in step_rows[0] if k.startswith("ms_") and k != "ms_step"]
    print_table(
        "Tracking step (CPU ms per frame, exclusive per stage)",
        step_rows,
        ["kernels", "size", "cameras", "particles", "fps", "ms_step", *stage_columns],
    )
    print_table(
        "Per-particle reference (calcHist/compareHist loop) vs production skin+body, same particles",
        ref_rows,
        [
            "kernels",
            "size",
            "particles",
            "ms_ref_skin_body",
            "ms_prod_skin_body",
            "ratio_skin_body",
            "ms_step_ref",
            "ratio_step",
            "max_abs_diff",
        ],
    )
    print_table(
        "Detection phase (skin regions + Viola-Jones, both cameras)",
        detect_rows,
        ["size", "ms_detect", "found"],
    )
    print_table("Memory over a long run (frames generated on the fly)", [memory], list(memory))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                {
                    "step": step_rows,
                    "reference": ref_rows,
                    "detection": detect_rows,
                    "memory": memory,
                },
                fh,
                indent=1,
            )


if __name__ == "__main__":
    main()
