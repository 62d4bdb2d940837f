"""The baseline on a slice of the simulator's ``walk`` (head 1.6-1.8 m away, face towards us).

Checks the conventions shared with the simulator: ground truth is the head centre, which the
face boxes' triangulated point misses by a head radius unless ``centre_offset`` moves it back.
"""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack_plugins.triangulation_kalman.params import TriangulationKalmanParams
from cuetrack_plugins.triangulation_kalman.tracker import TriangulationKalmanTracker
from cuetrack_plugins.triangulation_raw.params import TriangulationRawParams
from cuetrack_plugins.triangulation_raw.tracker import TriangulationRawTracker

FIRST, N = 150, 6


@pytest.fixture(scope="module")
def walk():
    from cuetrack.sim.source import SimulatedSource

    source = SimulatedSource("walk", seed=0)
    return (
        source,
        [source.frame(i) for i in range(FIRST, FIRST + N)],
        source.truth_table()[FIRST : FIRST + N],
    )


@pytest.mark.slow
def test_head_centre_convention(walk):
    source, frames, truth = walk
    errors = {}
    for offset in (True, False):
        tracker = TriangulationRawTracker(source.rig, TriangulationRawParams(centre_offset=offset))
        estimates = [tracker.step(f) for f in frames]
        assert sum(e.has_position for e in estimates) >= N - 1
        errors[offset] = np.nanmedian(
            [np.linalg.norm(e.position - t[:3]) for e, t in zip(estimates, truth)]
        )
        radii = [e.radius for e in estimates if e.has_position]
        assert np.all(np.abs(np.array(radii) - truth[0, 3]) < 0.03)
    assert errors[True] < 0.03
    assert errors[False] > 0.06  # the face surface, not the head centre


@pytest.mark.slow
def test_smoothed_track(walk):
    source, frames, truth = walk
    tracker = TriangulationKalmanTracker(source.rig, TriangulationKalmanParams())
    errors = [np.linalg.norm(tracker.step(f).position - t[:3]) for f, t in zip(frames, truth)]
    assert np.nanmax(errors) < 0.05
