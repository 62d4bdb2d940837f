"""The generic SIR tracker on a target whose pixel positions are observed with known noise.

The cue and initialiser here are small real components (not mocks): a Gaussian likelihood of the
projected head centre around the target's noisy pixel positions, and an initialiser that starts
around the first observation's triangulation.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from cuetrack.filtering.motion import ConstantVelocityMotion, ConstantVelocityParams
from cuetrack.filtering.particle_filter import ParticleFilterTracker
from cuetrack.filtering.resampling import RESAMPLERS
from cuetrack.filtering.settings import (
    EvidenceSettings,
    LossSettings,
    LowEvidenceSettings,
    ParticleFilterSettings,
    ReacquireSettings,
    RefineSettings,
    VerifySettings,
)
from cuetrack.geometry.camera import Camera
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Estimate, Frame, Initialisation, TargetInfo
from cuetrack.state import make_states


def _rig() -> Rig:
    K = np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]])
    cam = Camera(K, np.zeros(5), 640, 480)
    # A wide baseline: this test checks the filter machinery, not the weak depth of a 20 cm rig.
    return Rig.stereo(cam, cam, np.eye(3), np.array([-0.6, 0.0, 0.0]))


class PixelCue:
    """log N(projected centre; observed pixel, sigma^2) per camera; observations keyed by frame."""

    name = "pixel"

    def __init__(self, observed: dict[int, np.ndarray | None], sigma_px: float = 2.0) -> None:
        self.observed = observed
        self.sigma = sigma_px

    def start(self, frame, views, target):
        pass

    def log_likelihood(self, views, frame):
        obs = self.observed[frame.index]
        if obs is None:  # the target is hidden: no information
            return np.zeros(views.n_particles)
        d2 = np.sum((views.centres - obs[:, None, :]) ** 2, axis=2)  # (C, N)
        ll = -0.5 * d2 / self.sigma**2
        return np.where(views.visible, ll, -50.0).sum(axis=0)


class FlooredPixelCue(PixelCue):
    """PixelCue whose per-camera log likelihood never drops below the unseen value (-50)."""

    def log_likelihood(self, views, frame):
        d2 = np.sum((views.centres - self.observed[frame.index][:, None, :]) ** 2, axis=2)
        ll = np.maximum(-0.5 * d2 / self.sigma**2, -50.0)
        return np.where(views.visible, ll, -50.0).sum(axis=0)


class StartAt:
    def __init__(self, position):
        self.position = np.asarray(position, dtype=float)

    def initialise(self, frame, n, rng):
        pos = self.position + rng.normal(0, 0.05, (n, 3))
        states = make_states(pos, None, 0.1)
        return Initialisation(states, np.zeros(n), TargetInfo(self.position, 0.1, [None, None]))


def _trajectory(n: int, fps: float):
    t = np.arange(n) / fps
    truth = np.stack(
        [-0.3 + 0.6 * np.sin(0.8 * t), 0.1 * np.sin(2 * t), 2.5 + 0.7 * np.sin(0.5 * t)], axis=1
    )
    return t, truth


def _run(tracker, rig, t, truth, rng, hidden=()):
    centres, _, _ = rig.project(truth, np.full(len(truth), 0.1))
    observed = {}
    for i in range(len(t)):
        noisy = centres[:, i] + rng.normal(0, 0.5, (2, 2))
        observed[i] = None if i in hidden else noisy
    tracker.cues[0].observed = observed
    estimates: list[Estimate] = []
    for i, ti in enumerate(t):
        images = (np.zeros((480, 640, 3), np.uint8),) * 2
        estimates.append(tracker.step(Frame(i, float(ti), images)))
    return np.array([e.position for e in estimates]), [e.state for e in estimates]


def _tracker(rig, start, seed, resampler="systematic", n=400, cue=None, initialiser=None, **groups):
    """``groups``: settings groups of :class:`ParticleFilterSettings` (``loss=LossSettings(...)``)."""
    return ParticleFilterTracker(
        rig=rig,
        motion=ConstantVelocityMotion(
            ConstantVelocityParams(0.05, 0.3, 0.0, 0.05, 0.2, jump_fraction=0.0)
        ),
        cues=[cue if cue is not None else PixelCue({})],
        initialiser=initialiser if initialiser is not None else StartAt(start),
        resampler=RESAMPLERS[resampler],
        rng=np.random.default_rng(seed),
        settings=ParticleFilterSettings(n_particles=n, **groups),
    )


@pytest.mark.parametrize("resampler", ["systematic", "stratified", "multinomial", "residual"])
def test_tracks_a_moving_point_with_every_resampler(resampler, rng):
    rig = _rig()
    t, truth = _trajectory(90, 15.0)
    tracker = _tracker(rig, truth[0], 1, resampler)
    est, states = _run(tracker, rig, t, truth, rng)
    err = np.linalg.norm(est - truth, axis=1)
    assert states[0] == "tracking" and all(s == "tracking" for s in states)
    assert np.mean(err) < 0.10, np.mean(err)


def test_predicts_through_a_short_gap_and_is_seed_deterministic(rng):
    rig = _rig()
    t, truth = _trajectory(60, 15.0)
    hidden = set(range(30, 40))  # 0.67 s without information
    a, sa = _run(_tracker(rig, truth[0], 7), rig, t, truth, np.random.default_rng(3), hidden)
    b, _ = _run(_tracker(rig, truth[0], 7), rig, t, truth, np.random.default_rng(3), hidden)
    assert np.array_equal(a, b)
    assert all(s == "tracking" for s in sa)
    assert np.linalg.norm(a[-1] - truth[-1]) < 0.15


def test_loss_after_a_long_bad_stretch_then_detection_again(rng):
    rig = _rig()
    t, truth = _trajectory(80, 10.0)
    tracker = _tracker(
        rig,
        truth[0],
        5,
        loss=LossSettings(time_s=1.0),
        low_evidence=LowEvidenceSettings(redetect=False),
    )
    centres, _, _ = rig.project(truth, np.full(len(truth), 0.1))
    # Frames 20-49: the observation jumps 150 px away (the person is gone, clutter remains).
    observed = {}
    for i in range(len(t)):
        offset = np.array([150.0, 0.0]) if 20 <= i < 50 else 0.0
        observed[i] = centres[:, i] + offset
    tracker.cues[0].observed = observed
    states = []
    for i, ti in enumerate(t):
        states.append(
            tracker.step(Frame(i, float(ti), (np.zeros((480, 640, 3), np.uint8),) * 2)).state
        )
    assert "lost" in states[20:40]
    first_lost = states.index("lost")
    assert states[first_lost + 1] in ("tracking", "detecting")
    assert states[-1] == "tracking"


def test_estimates_are_never_nan_while_tracking(rng):
    rig = _rig()
    t, truth = _trajectory(40, 15.0)
    est, states = _run(_tracker(rig, truth[0], 2, n=50), rig, t, truth, rng)
    for e, s in zip(est, states):
        assert (s == "tracking") == bool(np.all(np.isfinite(e)))


class FindsFrom:
    """Finds the person (at the truth) only from frame ``first`` on, as a detector would."""

    def __init__(self, truth, first):
        self.truth, self.first = truth, first

    def initialise(self, frame, n, rng):
        if frame.index < self.first and frame.index > 0:
            return None
        pos = self.truth[frame.index] + rng.normal(0, 0.02, (n, 3))
        return Initialisation(
            make_states(pos, None, 0.1),
            np.zeros(n),
            TargetInfo(self.truth[frame.index], 0.1, [None, None]),
        )


def test_low_evidence_is_flagged_and_the_detector_restarts_the_track(rng):
    rig = _rig()
    t, truth = _trajectory(80, 10.0)
    tracker = _tracker(
        rig,
        truth[0],
        4,
        initialiser=FindsFrom(truth, 45),
        # not lost: the detector, not the loss timer, ends the bad stretch
        loss=LossSettings(time_s=10.0),
        # this cue is sharp (2 px): its log evidence swings by tens
        evidence=EvidenceSettings(low_drop=100.0),
    )
    centres, _, _ = rig.project(truth, np.full(len(truth), 0.1))
    observed = {
        i: centres[:, i] + (np.array([150.0, 0.0]) if 20 <= i < 45 else 0.0) for i in range(len(t))
    }
    tracker.cues[0].observed = observed
    est = []
    for i, ti in enumerate(t):
        est.append(tracker.step(Frame(i, float(ti), (np.zeros((480, 640, 3), np.uint8),) * 2)))
    coasting = [bool(e.extra.get("coasting")) for e in est]
    # the jump is flagged at once, and stays flagged while the filter predicts through it
    assert all(coasting[21:28]) and not any(coasting[50:])
    assert all(e.state == "tracking" for e in est)
    # when the clutter ends the cloud is far from the person: low evidence, and the detector
    # (which finds the person from frame 45) restarts the track there
    assert np.linalg.norm(est[46].position - truth[46]) < 0.1
    assert np.mean([np.linalg.norm(e.position - g) for e, g in zip(est[50:], truth[50:])]) < 0.1


def test_a_target_leaving_every_view_is_lost_after_out_of_view_time(rng):
    """Stands, then walks out to the right at 1 m/s: lost soon after the cloud leaves the images."""
    rig = _rig()
    fps, n = 15.0, 90
    t = np.arange(n) / fps
    truth = np.stack([np.maximum(t - 1.0, 0.0) * 1.0, np.zeros(n), np.full(n, 2.5)], axis=1)
    centres, _, visible = rig.project(truth, np.full(n, 0.1))
    # The target's true projection, also once it is beyond the image edge. As with the image cues,
    # an unseen particle scores the worst value an in-view one can get (the floor): nothing holds
    # the cloud at the image border, the motion model carries it out.
    tracker = _tracker(
        rig,
        truth[0],
        4,
        cue=FlooredPixelCue({i: centres[:, i] for i in range(n)}, sigma_px=6.0),
        # keep walking in the prediction (the default decay parks it at the edge)
        low_evidence=LowEvidenceSettings(redetect=False, velocity_decay_s=0.0),
        # long: only the out-of-view rule can end the track early
        loss=LossSettings(time_s=3.0, out_of_view_time_s=0.4),
        # StartAt would "find" the person at the start point: not here
        verify=VerifySettings(drop=-1.0),
    )
    states = [
        tracker.step(Frame(i, float(ti), (np.zeros((480, 640, 3), np.uint8),) * 2)).state
        for i, ti in enumerate(t)
    ]
    gone = int(np.flatnonzero(~visible.all(axis=0))[0])
    assert all(s == "tracking" for s in states[:gone])
    lost_at = states.index("lost")
    # Low evidence once the cloud has followed it out, then 0.4 s: well before the 3 s loss.time_s.
    assert gone < lost_at <= gone + int(1.5 * fps), (gone, lost_at)


@pytest.mark.parametrize("verify_drop", [3.0, -1.0])
def test_verification_moves_a_slid_cloud_back_to_the_detection(verify_drop, rng):
    """A cloud pushed 1 m off a standing target (beyond the cue's reach), the loss criterion unable to fire."""
    rig = _rig()
    fps, n = 15.0, 40
    t = np.arange(n) / fps
    truth = np.tile([0.1, 0.0, 2.5], (n, 1))
    centres, _, _ = rig.project(truth, np.full(n, 0.1))
    tracker = _tracker(
        rig,
        truth[0],
        6,
        cue=FlooredPixelCue({i: centres[:, i] for i in range(n)}, sigma_px=6.0),
        low_evidence=LowEvidenceSettings(redetect=False),
        # the evidence is never judged low: only verification can help
        evidence=EvidenceSettings(low_drop=1e9),
        verify=VerifySettings(drop=verify_drop, every_s=0.5),
    )
    errors = []
    for i, ti in enumerate(t):
        if i == 10:
            tracker.states[:, 0] += 1.0  # every particle now scores the cue's floor
        est = tracker.step(Frame(i, float(ti), (np.zeros((480, 640, 3), np.uint8),) * 2))
        errors.append(np.linalg.norm(est.position - truth[i]))
    if verify_drop >= 0:
        assert max(errors[13:]) < 0.1, np.round(errors, 2)
    else:
        assert min(errors[20:]) > 0.2, "without verification the slid cloud is not found again"


class CandidatesOnly:
    """Finds the face on frame 0 only; later offers unconfirmed candidates: a decoy and the truth."""

    def __init__(self, truth, decoy, offer_truth=True):
        self.truth, self.decoy, self.offer_truth = (
            truth,
            np.asarray(decoy, dtype=float),
            offer_truth,
        )

    def _cloud(self, centre, n, rng):
        pos = centre + rng.normal(0, 0.05, (n, 3))
        return Initialisation(
            make_states(pos, None, 0.1), np.zeros(n), TargetInfo(centre, 0.1, [None, None])
        )

    def initialise(self, frame, n, rng):
        return self._cloud(self.truth[0], n, rng) if frame.index == 0 else None

    def candidates(self, frame, n, rng, limit=4):
        out = [self._cloud(self.decoy, n, rng)]
        if self.offer_truth:
            out.append(self._cloud(self.truth[frame.index], n, rng))
        return out[:limit]


def _leave_and_return(offer_truth: bool, reacquire: bool = True):
    """Stands 1 s, walks out to the right and back in (0.7 m/s); the states and errors per frame."""
    rig = _rig()
    fps, n = 15.0, 165
    t = np.arange(n) / fps
    x = np.interp(t, [0.0, 1.0, 4.5, 6.0, 9.5, 11.0], [0.0, 0.0, 2.5, 2.5, 0.0, 0.0])
    truth = np.stack([x, np.zeros(n), np.full(n, 2.5)], axis=1)
    centres, _, visible = rig.project(truth, np.full(n, 0.1))
    tracker = _tracker(
        rig,
        truth[0],
        3,
        cue=FlooredPixelCue({i: centres[:, i] for i in range(n)}, sigma_px=6.0),
        initialiser=CandidatesOnly(truth, decoy=[-0.8, 0.3, 3.5], offer_truth=offer_truth),
        reacquire=ReacquireSettings(enabled=reacquire),
        verify=VerifySettings(drop=-1.0),
    )
    est = [
        tracker.step(Frame(i, float(ti), (np.zeros((480, 640, 3), np.uint8),) * 2))
        for i, ti in enumerate(t)
    ]
    errors = np.array(
        [
            np.linalg.norm(e.position - g) if e.position is not None else np.nan
            for e, g in zip(est, truth)
        ]
    )
    return [e.state for e in est], errors, visible.all(axis=0)


def test_a_lost_person_is_reacquired_from_the_candidate_the_cues_recognise():
    states, errors, visible = _leave_and_return(offer_truth=True)
    lost_at = states.index("lost")
    back = lost_at + int(np.flatnonzero(visible[lost_at:])[0])  # first frame in view again
    # Detecting while out of view (the decoy scores the cue's floor: refused), then tracking again
    # as the person comes back into view, at the person, not at the decoy.
    again = lost_at + 1 + states[lost_at + 1 :].index("tracking")
    assert all(s == "detecting" for s in states[lost_at + 1 : again])
    assert back - 2 <= again <= back + 1, (again, back)
    assert errors[again] < 0.1 and np.mean(errors[again:]) < 0.1, np.round(errors[again:], 2)


@pytest.mark.parametrize("offer_truth, reacquire", [(False, True), (True, False)])
def test_no_reacquisition_from_a_decoy_or_when_switched_off(offer_truth, reacquire):
    states, _, _ = _leave_and_return(offer_truth=offer_truth, reacquire=reacquire)
    lost_at = states.index("lost")
    assert all(s == "detecting" for s in states[lost_at + 1 :])


def _refined_run(cues, refine_cues, layers, seed, rng_seed=5):
    rig = _rig()
    t, truth = _trajectory(60, 15.0)
    tracker = ParticleFilterTracker(
        rig=rig,
        motion=ConstantVelocityMotion(
            ConstantVelocityParams(0.05, 0.3, 0.0, 0.05, 0.2, jump_fraction=0.0)
        ),
        cues=cues,
        refine_cues=refine_cues,
        initialiser=StartAt(truth[0]),
        resampler=RESAMPLERS["systematic"],
        rng=np.random.default_rng(seed),
        settings=ParticleFilterSettings(n_particles=300, refine=RefineSettings(layers=layers)),
    )
    centres, _, _ = rig.project(truth, np.full(len(truth), 0.1))
    observed = {
        i: centres[:, i] + np.random.default_rng(rng_seed + i).normal(0, 0.3, (2, 2))
        for i in range(len(t))
    }
    for cue in [*cues, *refine_cues]:
        cue.observed = observed
    est = np.array(
        [
            tracker.step(Frame(i, float(ti), (np.zeros((480, 640, 3), np.uint8),) * 2)).position
            for i, ti in enumerate(t)
        ]
    )
    return np.linalg.norm(est - truth, axis=1), est


def test_annealed_refinement_follows_a_sharp_cue_that_one_layer_cannot():
    """A cue ten times sharper than the cloud: weighed with the others it leaves one particle; in
    annealed layers after them it pins the head (mean error a fraction of the broad cue's)."""
    broad, sharp = 6.0, 0.4  # pixels
    only_broad, _ = _refined_run([PixelCue({}, broad)], [], 1, seed=3)
    together, _ = _refined_run([PixelCue({}, broad), PixelCue({}, sharp)], [], 1, seed=3)
    layered, _ = _refined_run([PixelCue({}, broad)], [PixelCue({}, sharp)], 3, seed=3)
    one_layer, _ = _refined_run([PixelCue({}, broad)], [PixelCue({}, sharp)], 1, seed=3)
    means = {
        k: float(np.mean(v))
        for k, v in {
            "broad": only_broad,
            "together": together,
            "layered": layered,
            "one_layer": one_layer,
        }.items()
    }
    assert means["layered"] < 0.5 * means["broad"], means
    assert means["layered"] < 0.7 * means["together"], means
    assert means["layered"] < means["one_layer"], means


def test_refinement_is_seed_deterministic():
    a = _refined_run([PixelCue({}, 6.0)], [PixelCue({}, 0.4)], 3, seed=9)[1]
    b = _refined_run([PixelCue({}, 6.0)], [PixelCue({}, 0.4)], 3, seed=9)[1]
    c = _refined_run([PixelCue({}, 6.0)], [PixelCue({}, 0.4)], 3, seed=10)[1]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize(
    ("key", "settings"),
    [
        ("refine.layers", ParticleFilterSettings(refine=RefineSettings(layers=0))),
        ("refine.layers", ParticleFilterSettings(refine=RefineSettings(layers=1.5))),  # type: ignore[arg-type]
        ("refine.jitter_m", ParticleFilterSettings(refine=RefineSettings(jitter_m=-0.01))),
        ("refine.velocity_gain", ParticleFilterSettings(refine=RefineSettings(velocity_gain=2.0))),
        ("n_particles", ParticleFilterSettings(n_particles=0)),
        ("resample_below", ParticleFilterSettings(resample_below=1.5)),
    ],
)
def test_bad_settings_are_config_errors_naming_the_key(key, settings):
    from cuetrack.errors import ConfigError

    with pytest.raises(ConfigError, match="^" + re.escape(f"tracker.{key} must")):
        ParticleFilterTracker(
            rig=_rig(),
            motion=ConstantVelocityMotion(
                ConstantVelocityParams(0.05, 0.3, 0.0, 0.05, 0.2, jump_fraction=0.0)
            ),
            cues=[PixelCue({})],
            initialiser=StartAt(np.zeros(3)),
            resampler=RESAMPLERS["systematic"],
            rng=np.random.default_rng(0),
            settings=settings,
        )


def test_a_detection_proposal_needs_an_initialiser_that_finds_the_head():
    from cuetrack.errors import ConfigError
    from cuetrack.filtering.settings import ProposalSettings

    with pytest.raises(ConfigError, match=r"^tracker.proposal.share > 0 needs .* not StartAt$"):
        _tracker(_rig(), np.zeros(3), 0, proposal=ProposalSettings(share=0.2))
    assert _tracker(_rig(), np.zeros(3), 0).proposal is None  # off by default
