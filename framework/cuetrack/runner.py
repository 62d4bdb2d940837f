"""Running a tracker over a source: the loop every command shares.

Timing covers ``tracker.step`` only, so the reported frames per second exclude image decoding.
Every frame passes the camera-health check first (:mod:`cuetrack.io.camera_health`): a black,
blank or frozen camera is unobserved for that frame.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from cuetrack.interfaces import Estimate, Frame, Tracker
from cuetrack.io.camera_health import CameraHealth, CameraHealthConfig


@dataclass
class RunResult:
    """What a run produced.

    Attributes
    ----------
    frames : (F,) int64
    timestamps : (F,) float64
    positions : (F, 3) float64, NaN where the tracker had no estimate
    states : list of str
    step_seconds : (F,) float64, time spent in ``tracker.step``
    interrupted : bool
    camera_faults : dict of (camera, kind) to int
        Frames the camera-health check flagged (the camera was unobserved there).
    """

    frames: np.ndarray
    timestamps: np.ndarray
    positions: np.ndarray
    states: list[str]
    step_seconds: np.ndarray
    interrupted: bool = False
    extra: dict[str, float] = field(default_factory=dict)
    camera_faults: dict[tuple[int, str], int] = field(default_factory=dict)

    @property
    def fps(self) -> float:
        total = float(np.sum(self.step_seconds))
        return float(len(self.frames) / total) if total > 0 else float("nan")

    @property
    def estimate_fraction(self) -> float:
        if len(self.frames) == 0:
            return 0.0
        return float(np.mean(np.all(np.isfinite(self.positions), axis=1)))


def run_tracker(
    tracker: Tracker,
    frames: Iterable[Frame],
    on_estimate: Callable[[Frame, Estimate], None] | None = None,
    max_frames: int | None = None,
    progress: Callable[[], None] | None = None,
    camera_health: CameraHealthConfig | None = None,
) -> RunResult:
    """Step ``tracker`` through ``frames``; ``on_estimate`` sees every (frame, estimate).

    ``camera_health`` sets the thresholds of the camera-health check (None: the defaults; the
    check is off with ``enabled=False``); ``on_estimate`` sees the checked frame.

    A KeyboardInterrupt ends the loop early and is re-raised by the caller's choice: the result
    up to that point is returned with ``interrupted=True``.
    """
    idx: list[int] = []
    ts: list[float] = []
    pos: list[np.ndarray] = []
    states: list[str] = []
    secs: list[float] = []
    interrupted = False
    health = CameraHealth(camera_health if camera_health is not None else CameraHealthConfig())
    try:
        for frame in frames:
            if max_frames is not None and len(idx) >= max_frames:
                break
            frame = health.check(frame)
            t0 = time.perf_counter()
            estimate = tracker.step(frame)
            secs.append(time.perf_counter() - t0)
            idx.append(frame.index)
            ts.append(frame.timestamp)
            pos.append(np.asarray(estimate.position, dtype=np.float64))
            states.append(estimate.state)
            if on_estimate is not None:
                on_estimate(frame, estimate)
            if progress is not None:
                progress()
    except KeyboardInterrupt:
        interrupted = True
    return RunResult(
        frames=np.asarray(idx, dtype=np.int64),
        timestamps=np.asarray(ts, dtype=np.float64),
        positions=np.asarray(pos, dtype=np.float64).reshape(-1, 3),
        states=states,
        step_seconds=np.asarray(secs, dtype=np.float64),
        interrupted=interrupted,
        camera_faults=dict(health.counts),
    )
