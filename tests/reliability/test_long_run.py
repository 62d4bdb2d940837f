"""10,000 frames streamed from the simulator, no files: memory stays flat, steps do not slow down.

``SimulatedSource(loop_frames=60)`` renders a 4-second walk that ends where it starts once and
streams it over and over with increasing timestamps (10,000 renders would take minutes; the
tracker cannot tell). Images are 160x120 with a 200-pixel focal length (the face about 28 pixels
wide, as at 640x480 from 2.5 m); the default particle filter with 100 particles, the face detector
searching whole images (its skin regions of interest are too coarse at 160x120). Every frame goes
through :func:`cuetrack.runner.run_tracker`, camera-health check included.

The stream is tracked in ten consecutive :func:`run_tracker` calls of 1000 frames each on the
same tracker and frame iterator, so the run's own per-frame record (the :class:`RunResult` arrays,
which grow by design) does not hide what the tracker, the source or the health check keep.
Memory: Python's tracemalloc traces chunk 2 (early) and chunk 8 (late); what is still allocated
at a chunk's end, once its result is dropped, was retained by those 1000 frames.
Speed: CPU time per frame (``time.process_time``: other processes on the machine do not count) of
chunk 1 (after a chunk of warm-up) and of chunk 9, both untraced.
"""

from __future__ import annotations

import gc
import itertools
import time
import tracemalloc

import numpy as np
import pytest

from cuetrack.cli.common import prepare_plugins
from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.runner import run_tracker
from cuetrack.sim import SimulatedSource

N_FRAMES = 10_000
LOOP = {"name": "loop", "duration": 4.0, "person": {"keyframes": [
    {"t": 0.0, "x": 0.03, "z": 1.4}, {"t": 2.0, "x": 0.2, "z": 1.6, "yaw": 20}, {"t": 4.0, "x": 0.03, "z": 1.4},
]}}  # fmt: skip
CHUNK = 1000
CPU_EARLY, CPU_LATE = 1, 9  # chunk numbers
MEMORY_EARLY, MEMORY_LATE = 2, 8


def cheap_tracker(rig):
    from hydra import compose, initialize_config_module

    host = prepare_plugins()
    overrides = [
        "tracker.n_particles=100",
        "tracker.initialiser_params.face_detection.use_skin_roi=false",
    ]
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        cfg = compose(config_name="track", overrides=overrides)
    return build_tracker(cfg.tracker, BuildContext(registry=host.registry, rig=rig, seed=0))


@pytest.mark.slow
def test_ten_thousand_frames_keep_memory_flat_and_speed_steady():
    source = SimulatedSource(LOOP, seed=0, n_frames=N_FRAMES, loop_frames=60, fps=15.0,
                             width=160, height=120, camera={"focal": 200.0})  # fmt: skip
    for index in range(60):  # the loop's renders are the source's memory, not the run's
        source.render(index)
    tracker = cheap_tracker(source.rig)
    frames = iter(source)
    cpu: dict[int, float] = {}
    memory: dict[int, tuple[int, int]] = {}
    tracking = 0
    errors: list[np.ndarray] = []
    for chunk in range(N_FRAMES // CHUNK):
        traced = chunk in (MEMORY_EARLY, MEMORY_LATE)
        gc.collect()
        if traced:
            tracemalloc.start()
        started = time.process_time()
        result = run_tracker(tracker, itertools.islice(frames, CHUNK))
        cpu[chunk] = (time.process_time() - started) / CHUNK
        assert list(result.frames) == list(range(chunk * CHUNK, (chunk + 1) * CHUNK))
        assert result.camera_faults == {}
        tracking += result.states.count("tracking")
        truth = source.truth_table()[result.frames, :3]
        errors.append(np.nanmedian(np.linalg.norm(result.positions - truth, axis=1), keepdims=True))
        del result, truth
        if traced:
            gc.collect()
            memory[chunk] = tracemalloc.get_traced_memory()  # (retained, peak) bytes
            tracemalloc.stop()

    assert tracking > 0.99 * N_FRAMES
    median_error = float(np.median(np.concatenate(errors)))
    assert median_error < 0.10, median_error

    (early_kept, early_peak), (late_kept, late_peak) = memory[MEMORY_EARLY], memory[MEMORY_LATE]
    assert late_kept < 64 * 1024, late_kept
    assert late_kept <= early_kept + 32 * 1024, (early_kept, late_kept)
    assert late_peak <= 1.1 * early_peak + 64 * 1024, (early_peak, late_peak)

    early_cpu, late_cpu = cpu[CPU_EARLY], cpu[CPU_LATE]
    assert late_cpu < 1.5 * early_cpu, (early_cpu, late_cpu)
    print(
        f"\nlong run: {N_FRAMES} frames, CPU {1000 * early_cpu:.2f} -> {1000 * late_cpu:.2f} ms/frame, "
        f"retained per 1000 frames {early_kept / 1024:.1f} -> {late_kept / 1024:.1f} KiB, "
        f"peak {early_peak / 1024:.0f} -> {late_peak / 1024:.0f} KiB, median error {100 * median_error:.1f} cm"
    )
