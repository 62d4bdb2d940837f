"""Real recordings have no 3D ground truth: check a track against the faces the cameras see.

For every frame the track's 3D head position is projected into each camera and compared with the
centre of the nearest face that MTCNN finds there over the whole image (:func:`check_search`: the
check's detector is fixed here, not taken from the trackers' defaults; before 2026-12-21 it was
the Haar cascade inside skin regions, which found few of the recording's faces in cameras 0 and
1 and false ones on the ChArUco board), or of the point ``--eye-height`` box widths above it (0.116: the eye
line, which is the head centre's height by anatomy; ``FaceSearchConfig.eye_height``). Distances
are in pixels and in face-box widths; the median signed offsets (x right, y down, face widths)
show a bias that the median distance mixes with the frame-to-frame scatter. Projected into
cameras the tracker did *not* use, this is a cross-view check: a wrong depth lands off the face
there.

    python -m cuetrack.evaluation.face_reprojection SESSION_DIR TRACKS.csv --track-cams 0 1 --cams 0 1 2 3

reads a caliscope session (videos, timestamps.csv, camera_array.toml) directly, so the check also
covers cameras that are not part of the tracked sequence.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

from cuetrack.errors import CuetrackError, DataError
from cuetrack.geometry.rig import Rig
from cuetrack.vision.face_search import eye_points
from cuetrack.vision.face_search_config import FaceSearchConfig


def check_search(eye_height: float = 0.0) -> FaceSearchConfig:
    """The face search of the cross-view checks (here and :mod:`cuetrack.evaluation.real_pairs`):
    MTCNN over the whole image, whatever the trackers' defaults are."""
    return FaceSearchConfig(detector="mtcnn", use_skin_roi=False, eye_height=eye_height)


def nearest_face_distances(
    rig: Rig, positions: np.ndarray, images: Iterable[tuple[np.ndarray | None, ...]], search
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance of each frame's projected position to the nearest detected face, per camera.

    Parameters
    ----------
    rig : Rig with C cameras (the images' cameras, in order)
    positions : (F, 3) float64, reference-camera metres; NaN rows have no estimate
    images : iterable of F tuples of C images ((H, W, 3) uint8 BGR or None)
    search : cuetrack.vision.face_search.FaceSearch (its ``boxes_in(bgr)``)

    Returns
    -------
    pixels : (C, F) float64, NaN where no estimate, no face or the point is behind the camera
    widths : (C, F) float64, the same in face-box widths
    offsets : (C, F, 2) float64, the signed offset (projection minus eye point, x right, y down)
        in face-box widths: a median far from zero is a bias (e.g. an estimate low on the face)
    """
    positions = np.asarray(positions, dtype=np.float64)
    centres, _, _ = rig.project(np.nan_to_num(positions, nan=0.0))
    has = np.all(np.isfinite(positions), axis=1)
    n_cam, n_frames = rig.n_cameras, positions.shape[0]
    pixels = np.full((n_cam, n_frames), np.nan)
    widths = np.full((n_cam, n_frames), np.nan)
    offsets = np.full((n_cam, n_frames, 2), np.nan)
    for f, frame_images in enumerate(images):
        if f >= n_frames:
            break
        if not has[f]:
            continue
        for c, image in enumerate(frame_images):
            if image is None or not np.all(np.isfinite(centres[c, f])):
                continue
            boxes = search.boxes_in(image)
            if len(boxes) == 0:
                continue
            delta = centres[c, f] - eye_points(boxes, search.config.eye_height)
            d = np.linalg.norm(delta, axis=1)
            k = int(np.argmin(d))
            pixels[c, f] = d[k]
            widths[c, f] = d[k] / boxes[k, 2]
            offsets[c, f] = delta[k] / boxes[k, 2]
    return pixels, widths, offsets


def caliscope_frames(
    session_dir: Path, cams: list[int], track_cams: list[int], upright: bool = True
):
    """Synchronised images of ``cams``, one tuple per sync index the tracked pair shares.

    The frames are the sync indices that all of ``track_cams`` recorded (the rule of
    ``cuetrack-import caliscope``), so frame ``i`` here is frame ``i`` of the imported sequence.
    ``upright``: frames of sideways cameras turned upright (as the import writes them; their
    calibration is then ``caliscope_rig(..., upright=True)``).
    """
    from cuetrack.io.caliscope import (
        find_video_folder,
        read_caliscope_timestamps,
        read_camera_array,
        upright_image,
    )

    folder = find_video_folder(session_dir)
    stamps = read_caliscope_timestamps(folder / "timestamps.csv")
    for cam in cams:
        if cam not in stamps:
            raise DataError(
                f"no camera {cam} in timestamps.csv; cameras: {sorted(stamps)}", path=folder
            )
    table = read_camera_array(session_dir)
    turns = {cam: table[cam].rotation_count if upright and cam in table else 0 for cam in cams}
    common = stamps[track_cams[0]].sync_index
    for cam in track_cams[1:]:
        common = np.intersect1d(common, stamps[cam].sync_index)
    captures = {cam: cv2.VideoCapture(str(folder / f"cam_{cam}.mp4")) for cam in cams}
    position = {cam: -1 for cam in cams}
    current: dict[int, np.ndarray | None] = {cam: None for cam in cams}
    try:
        for sync in common:
            out = []  # type: ignore[var-annotated]
            for cam in cams:
                where = np.flatnonzero(stamps[cam].sync_index == sync)
                if where.size == 0:
                    out.append(None)
                    continue
                target = int(where[0])
                while position[cam] < target:
                    ok, image = captures[cam].read()
                    position[cam] += 1
                    current[cam] = upright_image(image, turns[cam]) if ok else None
                out.append(current[cam])
            yield tuple(out)
    finally:
        for cap in captures.values():
            cap.release()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m cuetrack.evaluation.face_reprojection")
    parser.add_argument("session", type=Path, help="caliscope session folder")
    parser.add_argument("tracks", type=Path, help="tracks.csv of a sequence imported from it")
    parser.add_argument(
        "--track-cams", type=int, nargs="+", required=True, help="the cameras tracked (left first)"
    )
    parser.add_argument("--cams", type=int, nargs="+", required=True, help="cameras to check")
    parser.add_argument(
        "--eye-height",
        type=float,
        default=FaceSearchConfig.eye_height,
        help="compare with the point this many box widths above the box centre "
        "(0.116: the eye line, see FaceSearchConfig.eye_height)",
    )
    args = parser.parse_args(argv)
    try:
        from cuetrack.config.build import BuildContext
        from cuetrack.io.caliscope import caliscope_rig
        from cuetrack.io.tracks import read_tracks
        from cuetrack.plugin_host.host import default_host
        from cuetrack.vision.face_search import FaceSearch

        tracks = read_tracks(args.tracks)
        positions = np.stack([tracks["x"], tracks["y"], tracks["z"]], axis=1)
        # Reference = the first tracked camera, as in the imported sequence's calibration.
        order = args.track_cams + [c for c in args.cams if c not in args.track_cams]
        rig_all = caliscope_rig(args.session, order, upright=True)  # as the import writes it
        rig = _rereferenced(rig_all, order, args.cams)
        # The skin plugin's cue hands over its (default) skin model; the core ships none.
        skin = BuildContext(registry=default_host().registry).build("cue", "skin")
        search = FaceSearch(check_search(args.eye_height), skin_model=skin.model)
        frames = caliscope_frames(args.session, args.cams, args.track_cams)
        pixels, widths, offsets = nearest_face_distances(rig, positions, frames, search)
    except CuetrackError as exc:
        print(f"cuetrack: {exc}", file=sys.stderr)
        sys.exit(2)
    has = np.all(np.isfinite(positions), axis=1)
    print(f"frames: {len(positions)}   with estimate: {100 * has.mean():.1f} %")
    print(
        f"{'camera':>7} {'tracked':>8} {'frames':>7} {'median px':>10} {'median face widths':>19} {'within 0.5 w':>13}"
        f" {'median dx':>10} {'median dy':>10}"
    )
    for c, cam in enumerate(args.cams):
        ok = np.isfinite(widths[c])
        med_px = np.median(pixels[c, ok]) if ok.any() else np.nan
        med_w = np.median(widths[c, ok]) if ok.any() else np.nan
        within = np.mean(widths[c, ok] < 0.5) if ok.any() else np.nan
        dx, dy = np.median(offsets[c, ok], axis=0) if ok.any() else (np.nan, np.nan)
        tracked = "yes" if cam in args.track_cams else "no"
        print(
            f"{cam:>7} {tracked:>8} {int(ok.sum()):>7} {med_px:>10.1f} {med_w:>19.3f} {100 * within:>12.1f}%"
            f" {dx:>+10.3f} {dy:>+10.3f}"
        )


def _rereferenced(rig_all: Rig, order: list[int], cams: list[int]) -> Rig:
    """The cameras ``cams`` of ``rig_all`` (referenced to ``order[0]``) keeping that reference."""
    idx = [order.index(c) for c in cams]
    return Rig(tuple(rig_all.cameras[i] for i in idx), rig_all.R[idx], rig_all.T[idx])


if __name__ == "__main__":  # pragma: no cover
    main()
