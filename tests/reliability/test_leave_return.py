"""A person who walks out of every view and comes back: lost, detecting, tracking; no false track.

The simulator's ``leave_return`` scenario (the person leaves to the right from 1.5 s, is out of
both views from about 2.8 s to 8.7 s, and walks back in), 11 s at 10 fps and 320x240 with a
400-pixel focal length (so the face is as large in pixels as at 640x480), tracked by the
installed ``cuetrack-track`` with the default particle filter. ``visibility.csv`` of the rendered
folder says in which frames the head is in a view.
"""

from __future__ import annotations

import itertools
import subprocess

import numpy as np
import pytest

from cuetrack.io.sequence import SequenceFolder
from cuetrack.io.tracks import read_tracks
from cuetrack.sim import ensure_sequence

from .conftest import command, environment

FPS = 10.0
LOSS_TIME_S = 1.5  # the particle filter's default loss.time_s


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    sequence = ensure_sequence(
        "leave_return", seed=0, n_frames=110, cache_dir=tmp_path_factory.mktemp("sim"),
        width=320, height=240, fps=FPS, camera={"focal": 400.0},
    )  # fmt: skip
    work = tmp_path_factory.mktemp("track")
    out = work / "tracks.csv"
    proc = subprocess.run(
        command("cuetrack-track", f"sequence={sequence}", f"output={out}"),
        capture_output=True, text=True, env=environment(work / "runs"), cwd=work, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    visibility = np.loadtxt(sequence / "visibility.csv", delimiter=",", skiprows=1)
    in_view = (visibility[:, 1] > 0) | (visibility[:, 2] > 0)
    return read_tracks(out), in_view, SequenceFolder(sequence)


def test_state_goes_tracking_lost_detecting_tracking(run):
    tracks, in_view, _ = run
    states = list(tracks["state"])
    assert len(states) == 110
    assert [state for state, _ in itertools.groupby(states)] == [
        "tracking",
        "lost",
        "detecting",
        "tracking",
    ]


def test_the_track_is_lost_after_the_person_left(run):
    tracks, in_view, _ = run
    left = int(np.argmin(in_view))  # first frame with the head in no view
    lost = list(tracks["state"]).index("lost")
    assert not in_view[left : lost + 1].any()
    assert (lost - left) / FPS <= LOSS_TIME_S + 0.2, (left, lost)


def test_no_estimate_inside_a_view_while_the_person_is_out_of_every_view(run):
    """Until the loss the filter predicts where the person went (outside both images); from the
    loss until the person is back there is no estimate at all."""
    tracks, in_view, source = run
    xyz = np.column_stack([tracks[k] for k in "xyz"])
    out = np.flatnonzero(~in_view)
    has_estimate = np.all(np.isfinite(xyz[out]), axis=1)
    lost = list(tracks["state"]).index("lost")
    assert not has_estimate[out >= lost].any()
    coasted = xyz[out][has_estimate]
    assert len(coasted) > 0
    centres, _, _ = source.rig.project(coasted, np.full(len(coasted), 0.1))
    for camera, cam in enumerate(source.rig.cameras):
        u, v = centres[camera, :, 0], centres[camera, :, 1]
        inside = (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
        assert not inside.any(), (camera, centres[camera, inside])


def test_the_person_is_found_again_soon_after_coming_back(run):
    tracks, in_view, source = run
    states = list(tracks["state"])
    lost = states.index("lost")
    back = lost + int(np.argmax(in_view[lost:]))  # the head enters a view again
    found = lost + states[lost:].index("tracking")
    assert found >= back
    # The person walks back in sideways (no frontal face yet): re-acquired by appearance (the
    # lost track's shirt and skin) within a few frames of being in both views, not seconds later
    # when the face turns to the cameras.
    assert (found - back) / FPS < 0.6, (back, found)
    # Within half a second the cues hold the track on the person (the first frames: see below).
    truth = source.groundtruth.xyz
    xyz = np.column_stack([tracks[k] for k in "xyz"])
    error = np.linalg.norm(xyz[found + 5 :] - truth[found + 5 :], axis=1)
    assert np.all(error < 0.10), error.round(3)


@pytest.mark.xfail(
    strict=True,
    reason="since the MTCNN face search (2026-12-21) the track restarts from a face turned about "
    "53 degrees, whose triangulation is 33 cm too deep; the cues correct it within 5 frames. "
    "A start that waits for a frontal, confirmed face is issue #17's.",
)
def test_the_found_track_is_on_the_person_from_its_first_frame(run):
    tracks, in_view, source = run
    states = list(tracks["state"])
    lost = states.index("lost")
    found = lost + states[lost:].index("tracking")
    truth = source.groundtruth.xyz
    error = np.linalg.norm(
        np.column_stack([tracks[k] for k in "xyz"])[found:] - truth[found:], axis=1
    )
    assert np.all(error < 0.10), error.round(3)
