"""Face detections in the particle filter's proposal (cuetrack.filtering.proposal)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from cuetrack.errors import ConfigError
from cuetrack.filtering.proposal import DetectionProposal
from cuetrack.filtering.settings import ParticleFilterSettings, ProposalSettings
from cuetrack.filtering.weights import log_sum_exp
from cuetrack.interfaces import Frame, ProposingInitialiser
from cuetrack.state import POSITION, RADIUS, VELOCITY, make_states


@dataclass
class Head:
    position: np.ndarray
    radius: float = 0.1


class ScriptedInitialiser:
    """Finds the head near the cloud in the frames of ``near_frames`` and anywhere in the
    frames of ``whole_frames``; records each call (a stand-in for a face search, whose own
    behaviour on images is tests/unit/plugins/face_detection's)."""

    def __init__(self, head, near_frames=(), whole_frames=()):
        self.head = head
        self.near_frames, self.whole_frames = set(near_frames), set(whole_frames)
        self.calls: list[tuple[str, int]] = []

    def initialise(self, frame, n_particles, rng):
        return None

    def detect(self, frame):
        self.calls.append(("whole", frame.index))
        return self.head if frame.index in self.whole_frames else None

    def detect_near(self, frame, position, cov, radius):
        self.calls.append(("near", frame.index))
        assert position.shape == (3,) and cov.shape == (3, 3) and radius > 0
        return self.head if frame.index in self.near_frames else None


def _frame(index: int, t: float) -> Frame:
    return Frame(index, t, (np.zeros((4, 4, 3), np.uint8),) * 2)


def _cloud(n=400, seed=0):
    rng = np.random.default_rng(seed)
    positions = np.array([0.0, 0.0, 2.0]) + 0.05 * rng.standard_normal((n, 3))
    states = make_states(positions, 0.3 * rng.standard_normal((n, 3)), 0.09)
    return states, np.log(rng.uniform(0.5, 1.5, n))


def test_the_scripted_initialiser_is_a_proposing_one():
    assert isinstance(ScriptedInitialiser(Head(np.zeros(3))), ProposingInitialiser)


def test_a_share_of_the_particles_moves_to_the_face_at_the_mean_weight():
    face = np.array([0.5, -0.1, 2.5])
    init = ScriptedInitialiser(Head(face), near_frames={1})
    proposal = DetectionProposal(ProposalSettings(share=0.25), init, np.random.default_rng(1))
    states, log_w = _cloud()
    moved, new_log_w = proposal.mix(_frame(1, 0.1), states, log_w)
    changed = np.any(moved != states, axis=1)
    assert changed.sum() == 100
    distance = np.linalg.norm(moved[changed][:, POSITION] - face, axis=1)
    assert distance.max() < 4 * np.sqrt(3) * 0.03 and abs(distance.mean() - 0.048) < 0.01
    # Velocities and radii are the particles' own; only the positions move.
    assert np.array_equal(moved[:, VELOCITY], states[:, VELOCITY])
    assert np.array_equal(moved[:, RADIUS], states[:, RADIUS])
    mean_log_w = log_sum_exp(log_w) - np.log(400)
    assert np.allclose(new_log_w[changed], mean_log_w)
    assert np.array_equal(new_log_w[~changed], log_w[~changed])
    assert init.calls == [("near", 1)]  # found near the cloud: no whole-image search
    assert not np.shares_memory(moved, states)


def test_the_whole_images_are_searched_at_most_every_whole_every_s():
    init = ScriptedInitialiser(Head(np.array([1.0, 0.0, 3.0])), whole_frames={0, 3})
    proposal = DetectionProposal(
        ProposalSettings(share=0.1, whole_every_s=0.5), init, np.random.default_rng(2)
    )
    states, log_w = _cloud()
    results = []
    for index, t in enumerate([0.0, 0.2, 0.4, 0.6, 0.8]):
        moved, _ = proposal.mix(_frame(index, t), states, log_w)
        results.append(moved is not states)
    assert [c for c in init.calls if c[0] == "whole"] == [("whole", 0), ("whole", 3)]
    assert results == [True, False, False, True, False]
    proposal.reset()  # a new track: the whole images may be searched at once
    proposal.mix(_frame(5, 0.9), states, log_w)
    assert init.calls[-1] == ("whole", 5)


def test_nothing_found_leaves_the_cloud_as_it_is():
    init = ScriptedInitialiser(Head(np.zeros(3)))
    proposal = DetectionProposal(ProposalSettings(share=0.5), init, np.random.default_rng(3))
    states, log_w = _cloud()
    moved, new_log_w = proposal.mix(_frame(0, 0.0), states, log_w)
    assert moved is states and new_log_w is log_w


def test_share_zero_searches_nothing():
    init = ScriptedInitialiser(Head(np.zeros(3)), near_frames={0})
    proposal = DetectionProposal(ProposalSettings(share=0.0), init, np.random.default_rng(4))
    states, log_w = _cloud()
    assert proposal.mix(_frame(0, 0.0), states, log_w)[0] is states
    assert init.calls == []


@pytest.mark.parametrize(
    "key, value", [("share", 1.5), ("share", -0.1), ("position_std", 0.0), ("whole_every_s", -1)]
)
def test_bad_settings_name_their_key(key, value):
    settings = ParticleFilterSettings(proposal=ProposalSettings(**{key: value}))
    with pytest.raises(ConfigError, match=f"tracker.proposal.{key}"):
        settings.validate()
