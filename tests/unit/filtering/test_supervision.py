"""Each track-supervision policy of the particle filter on its own (cuetrack.filtering.supervision)."""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.filtering.settings import (
    EvidenceSettings,
    LossSettings,
    LowEvidenceSettings,
    ReacquireSettings,
    VerifySettings,
)
from cuetrack.filtering.supervision import (
    EvidenceMonitor,
    Initiator,
    LowEvidenceCoast,
    LowEvidenceLoss,
    OutOfViewLoss,
    ReacquisitionPolicy,
    VerificationPolicy,
)
from cuetrack.interfaces import CandidateInitialiser, Frame, Initialisation, TargetInfo
from cuetrack.state import VELOCITY, make_states

FRAME = Frame(0, 0.0, (np.zeros((4, 4, 3), np.uint8),) * 2)


def _warmed_up(evidences, **settings) -> EvidenceMonitor:
    """A monitor whose warm-up steps were ``evidences``."""
    monitor = EvidenceMonitor(EvidenceSettings(warmup_frames=len(evidences), **settings))
    for e in evidences:
        monitor.update(e, monitor.judge(e, True))
    return monitor


def _settled_monitor(evidences=(-10.0, -11.0, -9.0, -10.0, -10.0), **settings) -> EvidenceMonitor:
    """Warmed up, then one good step at the level (which leaves the level where it is)."""
    monitor = _warmed_up(evidences, **settings)
    level = monitor.level
    assert not monitor.settled
    monitor.update(level, monitor.judge(level, True))
    assert monitor.settled and monitor.level == level
    return monitor


# -- evidence monitor ----------------------------------------------------------------------------


def test_warmup_sets_the_level_to_the_mean_and_the_spread_to_the_variance():
    evidences = [-10.0, -12.0, -8.0, -11.0, -9.0]
    monitor = _warmed_up(evidences)
    assert monitor.level == pytest.approx(np.mean(evidences))
    assert monitor.var == pytest.approx(np.var(evidences))
    assert monitor.frames == 5 and not monitor.settled


def test_warmup_steps_are_never_low_by_evidence_only_by_having_no_particle_in_view():
    monitor = EvidenceMonitor(EvidenceSettings(warmup_frames=3))
    monitor.update(-10.0, monitor.judge(-10.0, True))
    assert not monitor.settled
    assert monitor.judge(-1000.0, True) is False
    assert monitor.judge(-10.0, False) is True


def test_judge_does_not_change_the_monitor():
    monitor = _settled_monitor()
    before = (monitor.level, monitor.var, monitor.frames)
    for evidence in (-10.0, -100.0, 5.0):
        for visible in (True, False):
            monitor.judge(evidence, visible)
    assert (monitor.level, monitor.var, monitor.frames) == before


def test_a_drop_is_low_beyond_the_larger_of_the_fixed_drop_and_the_spread():
    steady = _settled_monitor(low_drop=6.0, low_sigmas=4.0)  # spread 0.63: the fixed 6 counts
    level = steady.level
    assert not steady.judge(level - 5.9, True)
    assert steady.judge(level - 6.1, True)
    swinging = _settled_monitor((-10.0, -20.0, 0.0, -10.0, -10.0), low_drop=6.0, low_sigmas=4.0)
    threshold = 4.0 * np.sqrt(swinging.var)  # about 25: the swings count
    assert threshold > 6.0
    assert not swinging.judge(swinging.level - 0.9 * threshold, True)
    assert swinging.judge(swinging.level - 1.1 * threshold, True)


def test_good_steps_move_the_level_low_steps_do_not():
    monitor = _settled_monitor(rate=0.5)
    level = monitor.level
    monitor.update(level - 100.0, low=True)
    assert monitor.level == level and monitor.frames == 7
    monitor.update(level + 2.0, low=False)
    assert monitor.level == pytest.approx(level + 1.0)


def test_restart_forgets_the_level():
    monitor = _settled_monitor()
    monitor.restart()
    assert monitor.level is None and monitor.frames == 0 and not monitor.settled


# -- low-evidence coast --------------------------------------------------------------------------


def test_coast_weighs_the_likelihood_by_its_exponent_and_decays_velocities():
    coast = LowEvidenceCoast(LowEvidenceSettings(likelihood_weight=0.25, velocity_decay_s=0.5))
    prior, log_lik = np.log(np.full(4, 0.25)), np.array([0.0, -4.0, -8.0, 4.0])
    np.testing.assert_allclose(coast.log_weights(prior, log_lik), prior + 0.25 * log_lik)
    states = make_states(np.zeros((4, 3)), np.ones((4, 3)), 0.1)
    coast.decay_velocities(states, dt=0.5)
    np.testing.assert_allclose(states[:, VELOCITY], np.exp(-1.0))
    still = LowEvidenceCoast(LowEvidenceSettings(velocity_decay_s=0.0))
    states = make_states(np.zeros((4, 3)), np.ones((4, 3)), 0.1)
    still.decay_velocities(states, dt=0.5)
    np.testing.assert_array_equal(states[:, VELOCITY], 1.0)


# -- loss ----------------------------------------------------------------------------------------


def test_low_evidence_loss_after_time_s_of_low_steps_in_a_row():
    loss = LowEvidenceLoss(LossSettings(time_s=1.0))
    for t in (0.0, 0.5, 0.9):
        loss.update(t, low=True)
        assert not loss.is_lost(t)
    loss.update(1.0, low=True)
    assert loss.is_lost(1.0)


def test_a_good_step_restarts_the_low_evidence_clock():
    loss = LowEvidenceLoss(LossSettings(time_s=1.0))
    loss.update(0.0, low=True)
    loss.update(0.6, low=False)
    loss.update(0.7, low=True)
    loss.update(1.5, low=True)
    assert not loss.is_lost(1.5)
    assert loss.is_lost(1.7)


def test_out_of_view_loss_counts_only_low_steps_out_of_view():
    loss = OutOfViewLoss(LossSettings(out_of_view_time_s=0.4))
    loss.update(0.0, low=True, out_of_view=True)
    loss.update(0.3, low=True, out_of_view=False)  # back in view: the clock stops
    loss.update(0.5, low=True, out_of_view=True)
    assert not loss.is_lost(0.8)
    loss.update(0.9, low=True, out_of_view=True)
    assert loss.is_lost(0.9)
    loss.update(1.0, low=False, out_of_view=True)
    assert not loss.is_lost(1.0)


def test_out_of_view_is_judged_by_the_weight_outside_every_image():
    visible = np.array([[True, False, False, False], [False, False, False, True]])  # (C, N)
    log_w = np.log(np.array([0.2, 0.3, 0.3, 0.2]))
    assert OutOfViewLoss.out_of_view(log_w, visible)  # 0.4 in view
    log_w = np.log(np.array([0.3, 0.2, 0.2, 0.3]))
    assert not OutOfViewLoss.out_of_view(log_w, visible)  # 0.6 in view


# -- verification --------------------------------------------------------------------------------


def test_verification_is_due_on_a_doubtful_step_of_a_settled_track_only():
    policy = VerificationPolicy(VerifySettings(drop=2.0, every_s=0.5))
    monitor = _settled_monitor()
    level = monitor.level
    assert policy.due(1.0, level - 2.5, monitor)
    assert not policy.due(1.0, level - 1.5, monitor)  # not doubtful
    warming = EvidenceMonitor(EvidenceSettings(warmup_frames=5))
    warming.update(-10.0, False)
    assert not policy.due(1.0, -100.0, warming)
    never = VerificationPolicy(VerifySettings(drop=-1.0))
    assert not never.due(1.0, level - 50.0, monitor)


def test_verification_is_rate_limited_and_due_does_not_record():
    policy = VerificationPolicy(VerifySettings(drop=2.0, every_s=0.5))
    monitor = _settled_monitor()
    doubtful = monitor.level - 3.0
    assert policy.due(1.0, doubtful, monitor) and policy.due(1.0, doubtful, monitor)
    policy.record(1.0)
    assert not policy.due(1.4, doubtful, monitor)
    assert policy.due(1.5, doubtful, monitor)
    policy.reset()
    assert policy.due(1.1, doubtful, monitor)


def test_a_detection_replaces_the_track_only_beyond_the_margin():
    policy = VerificationPolicy(VerifySettings(margin=2.0))
    assert policy.prefers(-7.9, -10.0)
    assert not policy.prefers(-8.0, -10.0)


# -- re-acquisition ------------------------------------------------------------------------------


def test_reacquisition_is_armed_by_a_loss_and_chooses_the_best_candidate_within_the_drop():
    policy = ReacquisitionPolicy(ReacquireSettings(drop=3.0))
    assert not policy.armed and policy.choose([-1.0]) is None
    policy.lost(-10.0)
    assert policy.armed and policy.lost_level == -10.0
    assert policy.choose([-20.0, -12.5, -14.0]) == 1
    assert policy.choose([-20.0, -13.5]) is None  # the best is still too far below
    assert policy.choose([]) is None
    assert policy.choose([-np.inf]) is None


def test_reacquisition_switched_off_is_never_armed():
    policy = ReacquisitionPolicy(ReacquireSettings(enabled=False))
    policy.lost(-10.0)
    assert not policy.armed


def test_a_reacquired_track_is_provisional_and_keeps_the_older_standard_when_lost():
    policy = ReacquisitionPolicy(ReacquireSettings())
    policy.lost(-10.0)
    policy.started(reacquired=True)
    assert policy.provisional
    policy.lost(-30.0)  # the re-acquired track ran at a lower level: the old standard holds
    assert policy.lost_level == -10.0 and not policy.provisional
    policy.started(reacquired=False)  # a face started this one
    assert not policy.provisional
    policy.lost(-30.0)
    assert policy.lost_level == -30.0
    policy.lost(None)  # a track lost before its level was set
    assert policy.lost_level is None and not policy.armed


# -- detection and start -------------------------------------------------------------------------


class _Finds:
    """Finds the person from frame ``first`` on; offers ``n_candidates`` candidates."""

    def __init__(self, first: int = 0) -> None:
        self.first = first

    def initialise(self, frame, n, rng):
        if frame.index < self.first:
            return None
        states = make_states(rng.normal(0.0, 0.1, (n, 3)) + [0, 0, 2], None, 0.1)
        return Initialisation(
            states, rng.normal(0.0, 1.0, n) + 7.0, TargetInfo(np.zeros(3), 0.1, [])
        )


class _FindsWithCandidates(_Finds):
    def candidates(self, frame, n, rng, limit=4):
        return [self.initialise(frame, n, rng) for _ in range(min(limit, 3))]


def test_initiator_normalises_the_initialisers_log_weights():
    init = Initiator(_Finds(), 50, np.random.default_rng(0)).detect(FRAME)
    assert init is not None and init.states.shape == (50, 7)
    assert np.log(np.exp(init.log_weights).sum()) == pytest.approx(0.0, abs=1e-12)


def test_initiator_finds_nothing_when_the_initialiser_does_not():
    assert Initiator(_Finds(first=5), 50, np.random.default_rng(0)).detect(FRAME) is None


def test_candidates_only_from_an_initialiser_that_offers_them():
    plain = Initiator(_Finds(), 20, np.random.default_rng(0))
    assert not isinstance(plain.initialiser, CandidateInitialiser)
    assert not plain.offers_candidates and plain.candidates(FRAME, 4) == []
    offering = Initiator(_FindsWithCandidates(), 20, np.random.default_rng(0))
    assert offering.offers_candidates
    found = offering.candidates(FRAME, limit=2)
    assert len(found) == 2
    for init in found:
        assert np.exp(init.log_weights).sum() == pytest.approx(1.0)
