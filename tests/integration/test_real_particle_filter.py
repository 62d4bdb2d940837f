"""The particle filter on the real caliscope recording: two cameras track, the other two check.

There is no 3D ground truth. The estimate from two cameras is projected into the two cameras the
tracker does not use and compared with the faces found there (the checks' own search, MTCNN), in face widths
(docs/results.md reports the whole recording: about 0.2-0.3). Skipped without ``../shared``.
"""

from __future__ import annotations

import numpy as np
import pytest

from cuetrack.cli.common import prepare_plugins
from cuetrack.config.build import BuildContext, build_tracker
from cuetrack.interfaces import Frame
from cuetrack.vision.face_search import FaceSearch

N_FRAMES = 40  # about 7 s of the 6 fps recording; the wide pair's drift starts after 2 s
FPS = 6.0


@pytest.fixture(scope="module")
def recording(shared_data):
    """``load(track_cams)`` -> (rig of cameras 0-3 referenced to camera 0, 4-camera Frames).

    The frames are the sync indices both tracked cameras recorded (as ``cuetrack-import caliscope``
    makes them); the checking cameras may lack an image in some.
    """
    from cuetrack.config.rigs import load_rig
    from cuetrack.evaluation.face_reprojection import caliscope_frames

    session = shared_data / "caliscope" / "charuco_calibration"
    rig = load_rig(session, cameras=[0, 1, 2, 3])

    def load(track_cams: list[int]):
        frames = []
        for i, views in enumerate(caliscope_frames(session, [0, 1, 2, 3], track_cams)):
            frames.append(Frame(i, i / FPS, views))
            if len(frames) == N_FRAMES:
                break
        return rig, frames

    return load


def _track(rig, frames, cams: list[int], overrides: list[str]) -> np.ndarray:
    """``(F, 3)`` estimates in ``rig``'s frame (NaN rows without one), default tracker plus ``overrides``."""
    from hydra import compose, initialize_config_module

    host = prepare_plugins()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        cfg = compose(config_name="track", overrides=overrides)
    tracker = build_tracker(
        cfg.tracker, BuildContext(registry=host.registry, rig=rig.subset(cams), seed=0)
    )
    out = np.full((len(frames), 3), np.nan)
    for i, frame in enumerate(frames):
        estimate = tracker.step(
            Frame(frame.index, frame.timestamp, tuple(frame.images[c] for c in cams))
        )
        if estimate.has_position:
            out[i] = estimate.position
    # The subset rig is referenced to its first camera: back to the rig's reference frame.
    return (out - rig.T[cams[0]]) @ rig.R[cams[0]]


def _median_face_widths(rig, positions: np.ndarray, frames, cams: list[int]) -> np.ndarray:
    """Per camera of ``cams``: median distance of the projected estimate to the nearest face."""
    from cuetrack.evaluation.face_reprojection import check_search, nearest_face_distances

    checked = (
        tuple(image if c in cams else None for c, image in enumerate(f.images)) for f in frames
    )
    from cuetrack_plugins.skin.default_model import default_skin_model

    search = FaceSearch(check_search(), skin_model=default_skin_model())
    _, widths, _ = nearest_face_distances(rig, positions, checked, search)
    out = []
    for c in cams:
        found = widths[c][np.isfinite(widths[c])]
        assert len(found) >= N_FRAMES // 4, f"camera {c}: a face in only {len(found)} frames"
        out.append(np.median(found))
    return np.array(out)


def test_default_tracker_on_cameras_0_1_lands_on_the_face_in_2_and_3(recording):
    rig, frames = recording([0, 1])
    positions = _track(rig, frames, [0, 1], [])
    assert np.all(np.isfinite(positions)), "starts by itself and keeps an estimate"
    widths = _median_face_widths(rig, positions, frames, [2, 3])
    assert np.all(widths < 0.35), widths


def test_default_tracker_holds_the_depth_on_the_wide_close_pair_2_3(recording):
    """Cameras 2 and 3 (optical axes 22 degrees apart, 35 at the head, 1 m away): compared on a
    plane, the stereo cue's correlation peaks 40 cm behind the head; on the head's sphere (the
    ``auto`` choice there) it holds the depth (measured-defaults.md, 7). Since the MTCNN face
    search (2026-12-21) the plane holds it on these 40 frames too (0.24 / 0.43 face widths in
    cameras 0 / 1, before more than 0.6 in one), so only the default is checked here."""
    rig, frames = recording([2, 3])
    positions = _track(rig, frames, [2, 3], [])
    assert np.mean(np.isfinite(positions[:, 0])) > 0.9
    widths = _median_face_widths(rig, positions, frames, [0, 1])
    assert np.all(widths < 0.6), widths
