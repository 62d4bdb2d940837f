"""Start delay, false tracks, re-acquisition, visible coverage and invalid frames, by hand.

One 20-frame scene at 10 fps (t = 0.0 ... 1.9 s), the head at (0, 0, 2) m:

- no head (no ground-truth row) in frames 8-9;
- hidden in both views in frames 5-6, in the left view only in frame 12;
- face frontal in both views from frame 3, 40 px wide, except 20 px in the left view in frame 3;
- state ``detecting`` in frames 0-3, ``lost`` in frame 10, else ``tracking``;
- estimate: none in 0-3 and 10; exact in 4-7 and 14-19; (0, 0, 2) in 8-9 (on nothing);
  1 m off in 11; 60 cm off in 12-13.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cuetrack.evaluation.metrics import (
    clear_mot,
    coverage_stats,
    invalid_rows,
    position_error_stats,
    position_errors,
    table1_split,
)
from cuetrack.evaluation.track_quality import (
    frame_durations,
    invalid_warning,
    read_visibility_columns,
    track_quality,
)

N = 20
T = np.arange(N) / 10.0
HEAD = np.array([0.0, 0.0, 2.0])
NAN = np.nan


def scene() -> tuple[np.ndarray, np.ndarray, list[str], dict[str, np.ndarray]]:
    truth = np.tile(HEAD, (N, 1))
    truth[8:10] = NAN
    est = np.tile(HEAD, (N, 1))
    est[0:4] = NAN
    est[10] = NAN
    est[11] = HEAD + [1.0, 0.0, 0.0]
    est[12:14] = HEAD + [0.0, 0.0, 0.6]
    states = ["detecting"] * 4 + ["tracking"] * 16
    states[10] = "lost"
    vis_left, vis_right = np.ones(N), np.ones(N)
    vis_left[5:7] = vis_right[5:7] = 0.0
    vis_left[12] = 0.1
    frontal = (np.arange(N) >= 3).astype(float)
    width_left, width_right = np.full(N, 40.0), np.full(N, 40.0)
    width_left[3] = 20.0
    visibility = {
        "visible_left": vis_left,
        "visible_right": vis_right,
        "frontal_left": frontal,
        "frontal_right": frontal.copy(),
        "face_width_left": width_left,
        "face_width_right": width_right,
    }
    return truth, est, states, visibility


def test_the_hand_made_scene():
    truth, est, states, visibility = scene()
    q = track_quality(T, est, states, truth, visibility)
    # visible in both views: all but 5-6 (hidden), 8-9 (no head), 12 (left hidden): 15 frames;
    # with an estimate: 4, 7, 11, 13-19
    assert q["visible_frames"] == 15 and q["visible_coverage"] == pytest.approx(10 / 15)
    # frontal and 30 px wide in both: 4-7, 10-19; an estimate in all but 10
    assert q["frontal_frames"] == 14 and q["frontal_coverage"] == pytest.approx(13 / 14)
    # frontal from frame 3, first estimate frame 4
    assert q["start_reference"] == "frontal"
    assert q["start_delay_s"] == pytest.approx(0.1) and q["never_started"] == 0
    # tracking in 4-9 and 11-19 (15 frames); false in 8-9 (on nothing), 11 (1 m), 12-13 (60 cm)
    assert q["tracking_state_s"] == pytest.approx(1.5)
    assert q["false_track_frames"] == 5 and q["false_track_s"] == pytest.approx(0.5)
    assert q["false_track_share"] == pytest.approx(1 / 3)
    # back after the hiding (frame 7: on target at once) and after the absence (frame 10: within
    # 50 cm again at frame 14); frame 12 (one view hidden) is no event
    assert q["reacquire_events"] == 2 and q["reacquire_failed"] == 0
    assert q["reacquire_delay_mean_s"] == pytest.approx(0.2)
    assert q["reacquire_delay_max_s"] == pytest.approx(0.4)
    assert q["n_invalid"] == 0


def test_without_frontal_columns_the_start_counts_from_the_first_frame_visible_in_both():
    truth, est, states, visibility = scene()
    for key in ("frontal_left", "frontal_right", "face_width_left", "face_width_right"):
        del visibility[key]
    visibility["visible_left"][:3] = 0.0  # visible in both from frame 3
    q = track_quality(T, est, states, truth, visibility)
    assert q["start_reference"] == "visible" and q["start_delay_s"] == pytest.approx(0.1)
    assert math.isnan(q["frontal_coverage"])
    # without any visibility: from the first ground-truth frame (0) to the first estimate (4)
    q = track_quality(T, est, states, truth, None)
    assert q["start_reference"] == "truth" and q["start_delay_s"] == pytest.approx(0.4)
    assert math.isnan(q["visible_coverage"])
    # re-acquisition: only the absence (8-9) is known; back at 10, within 50 cm at 14
    assert q["reacquire_events"] == 1 and q["reacquire_delay_max_s"] == pytest.approx(0.4)


def test_a_track_that_never_starts_counts_the_rest_of_the_scene():
    truth, _, states, visibility = scene()
    nothing = np.full((N, 3), NAN)
    q = track_quality(T, nothing, ["detecting"] * N, truth, visibility)
    assert q["never_started"] == 1
    assert q["start_delay_s"] == pytest.approx(2.0 - 0.3)  # from frame 3 to the scene's end
    assert q["false_track_s"] == 0 and math.isnan(q["false_track_share"])  # never tracking
    assert q["reacquire_failed"] == q["reacquire_events"] == 2
    # event at 7 waits until the next event (10), the one at 10 until the end (2.0 s)
    assert q["reacquire_delay_max_s"] == pytest.approx(1.0)
    assert q["reacquire_delay_mean_s"] == pytest.approx((0.3 + 1.0) / 2)


def test_without_a_state_column_every_estimate_claims_to_track():
    truth, est, _, visibility = scene()
    q = track_quality(T, est, None, truth, visibility)
    assert q["false_track_frames"] == 5  # the same frames: 8, 9, 11, 12, 13
    q = track_quality(T, est, [""] * N, truth, visibility)
    assert q["false_track_frames"] == 5


def test_an_absurd_estimate_while_tracking_is_a_false_track_and_an_invalid_frame():
    truth, est, states, visibility = scene()
    est[15] = [1e5, 0.0, 2.0]  # 100 km: a unit mistake
    est[16] = [np.inf, 0.0, 2.0]
    q = track_quality(T, est, states, truth, visibility)
    assert q["n_invalid"] == 2 and q["invalid_estimate_frames"] == 2
    assert q["false_track_frames"] == 7
    assert q["visible_coverage"] == pytest.approx(8 / 15)  # not covered


def test_invalid_ground_truth_is_a_failed_frame_in_every_metric():
    """Issue #18: ground truth of 1e308 in 20 of 30 frames is not "mean 2.9 cm, coverage 100 %"."""
    n = 30
    truth = np.tile([0.1, 0.0, 2.0], (n, 1))
    truth[:20, 0] = 1e308
    est = np.tile([0.13, 0.0, 2.0], (n, 1))
    assert invalid_rows(truth).sum() == 20
    stats = position_error_stats(est, truth)
    assert stats["error_frames"] == 10 and stats["mean_error_cm"] == pytest.approx(3.0)
    assert stats["capped_error_cm"] == pytest.approx((20 * 50 + 10 * 3) / 30)
    cov = coverage_stats(est, truth, np.arange(n) / 10)
    assert cov["coverage"] == pytest.approx(10 / 30) and cov["missed_frames"] == 20
    mot = clear_mot(est, truth)
    assert mot["misses"] == 20 and mot["matches"] == 10
    assert table1_split(est, truth)["table1_frames"] == 10
    assert np.isnan(position_errors(est, truth)[:20]).all()
    q = track_quality(np.arange(n) / 10, est, ["tracking"] * n, truth, None)
    assert q["n_invalid"] == 20 and q["invalid_truth_frames"] == 20
    warning = invalid_warning(q, "seq")
    assert warning is not None and "20 invalid frames" in warning and "metres" in warning
    assert invalid_warning({"n_invalid": 0.0}, "seq") is None


def test_partial_nan_and_inf_rows_are_invalid_but_all_nan_rows_are_absent():
    track = np.array([[NAN, NAN, NAN], [1.0, NAN, 2.0], [np.inf, 0, 1], [0, 0, 1001.0], [0, 0, 1]])
    assert invalid_rows(track).tolist() == [False, True, True, True, False]


def test_frame_durations_last_frame_lasts_the_median_interval():
    assert frame_durations(np.array([0.0, 0.1, 0.3, 0.4])) == pytest.approx([0.1, 0.2, 0.1, 0.1])
    assert frame_durations(np.array([5.0])) == pytest.approx([0.0])


def test_visibility_columns_are_read_and_aligned_to_the_job_frames(tmp_path: Path):
    (tmp_path / "visibility.csv").write_text(
        "frame,visible_left,visible_right,frontal_left,frontal_right,face_width_left\n"
        "0,1.0,0.5,1,0,40\n2,0.0,1.0,,1,12.5\n"
    )
    cols = read_visibility_columns(tmp_path, np.array([0, 1, 2]))
    assert cols is not None
    np.testing.assert_array_equal(cols["visible_left"], [1.0, NAN, 0.0])
    np.testing.assert_array_equal(cols["frontal_left"], [1.0, NAN, NAN])
    np.testing.assert_array_equal(cols["face_width_left"], [40.0, NAN, 12.5])
    assert read_visibility_columns(tmp_path / "nowhere", np.array([0])) is None
