"""Rendering speed of the simulator: one stereo pair per frame, on one core.

    python benchmarks/bench_render.py                 # 640x480, every scenario
    python benchmarks/bench_render.py --size 320x240 --frames 20 walk occlusion

Prints a table: per scenario, the one-off setup (pixel rays and static background) and the
per-frame time of a stereo pair (median and worst over frames spread across the scenario), as
CPU seconds and wall seconds. The issue's target is a 640x480 pair in under 0.5 s on one core.
"""

from __future__ import annotations

import argparse
import os

# One core: keep BLAS and OpenCV from spreading over several (set before numpy/cv2 load).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from cuetrack.sim import SimulatedSource, list_scenarios  # noqa: E402


def bench(name: str, width: int, height: int, frames: int) -> dict[str, float]:
    source = SimulatedSource(name, seed=0, width=width, height=height)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    source.renderer  # noqa: B018 - builds the rays and background
    setup_cpu, setup_wall = time.process_time() - cpu0, time.perf_counter() - wall0
    picks = np.linspace(0, len(source) - 1, frames).round().astype(int)
    cpu, wall = [], []
    for k in picks:
        c, w = time.process_time(), time.perf_counter()
        source.render(int(k))
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return {
        "setup_cpu": setup_cpu,
        "setup_wall": setup_wall,
        "median_cpu": float(np.median(cpu)),
        "max_cpu": float(np.max(cpu)),
        "median_wall": float(np.median(wall)),
        "max_wall": float(np.max(wall)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", help="default: every shipped scenario")
    parser.add_argument("--size", default="640x480", help="WIDTHxHEIGHT (default 640x480)")
    parser.add_argument("--frames", type=int, default=12, help="frames timed per scenario")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    cv2.setNumThreads(1)
    names = args.scenarios or list_scenarios()
    print(f"stereo pair {width}x{height}, {args.frames} frames per scenario, one thread")
    header = (
        f"{'scenario':<14}{'setup cpu s':>12}{'pair cpu s':>12}{'worst cpu s':>12}"
        f"{'pair wall s':>12}{'worst wall s':>13}"
    )
    print(header)
    print("-" * len(header))
    worst = 0.0
    for name in names:
        r = bench(name, width, height, args.frames)
        worst = max(worst, r["max_cpu"])
        print(
            f"{name:<14}{r['setup_cpu']:>12.3f}{r['median_cpu']:>12.3f}{r['max_cpu']:>12.3f}"
            f"{r['median_wall']:>12.3f}{r['max_wall']:>13.3f}"
        )
    print(f"worst stereo pair: {worst:.3f} s CPU (target < 0.5 s at 640x480)")


if __name__ == "__main__":
    main()
