"""Every camera pair of a real caliscope recording: track from the pair, check in the others.

A real recording has no 3D ground truth, but it has more cameras than a tracker uses. For every
pair of the recording's cameras this command imports the pair (``cuetrack-import caliscope``:
sideways cameras turned upright), runs each tracker on it (composed from the ``track`` config as
``tracker=NAME``), projects every estimate into the other cameras and compares it with the faces
the check's face search finds there (:func:`cuetrack.evaluation.face_reprojection.check_search`:
MTCNN over the whole image):

``median_face_widths``
    median distance from the projected estimate to the nearest face box's point (its centre, or
    ``eye_height`` box widths above it: :func:`cuetrack.vision.face_search.eye_points`), in
    widths of that box, over the *events*: a frame with an estimate and a camera of the others
    with a face;
``within_half``
    share of the events within half a face width;
``coverage``
    share of the pair's frames (sync indices both cameras recorded) with an estimate;
``implausible``
    frames whose estimate is behind one of the pair's cameras, nearer than 0.3 m to any camera,
    or more than one face width from every face in a checking camera that detects one.

A pair whose two cameras detect a face in the same frame fewer than ``--min-frontal`` times is
listed as not usable (its cameras never both see the face frontally) and not tracked.

    python -m cuetrack.evaluation.real_pairs ../shared/data/caliscope/4_cam_recording \\
        --trackers particle_filter,triangulation_kalman,triangulation_raw --out runs/real_pairs

writes ``<out>/<recording>.csv`` and ``<out>/<recording>.md`` (each through a temporary file and
a rename) and prints the markdown table.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cuetrack.errors import ConfigError, CuetrackError, DataError
from cuetrack.evaluation.face_reprojection import check_search
from cuetrack.geometry.rig import Rig
from cuetrack.io._csv import atomic_write_text
from cuetrack.vision.face_search import eye_points
from cuetrack.vision.face_search_config import FaceSearchConfig

DEFAULT_TRACKERS = ("particle_filter", "triangulation_kalman", "triangulation_raw")
#: Fewer frames than this with a face detected in both cameras: the pair is not usable.
MIN_FRONTAL_FRAMES = 10
#: Nearer than this to a camera centre (metres) is not a head the camera sees whole.
MIN_DISTANCE = 0.3
#: Farther than this from every detected face (in face widths) is off the face.
OFF_FACE_WIDTHS = 1.0


def camera_frames(
    session: Path, cam: int, upright: bool = True
) -> Iterator[tuple[int, np.ndarray]]:
    """``(sync_index, image)`` of every frame of camera ``cam`` (turned upright if asked)."""
    from cuetrack.io.caliscope import (
        find_video_folder,
        read_caliscope_timestamps,
        read_camera_array,
        upright_image,
        video_file,
    )

    folder = find_video_folder(session)
    stamps = read_caliscope_timestamps(folder / "timestamps.csv")
    if cam not in stamps:
        raise DataError(
            f"no camera {cam} in timestamps.csv; cameras: {sorted(stamps)}", path=folder
        )
    turns = read_camera_array(session)[cam].rotation_count if upright else 0
    capture = cv2.VideoCapture(str(video_file(folder, cam)))
    try:
        for sync in stamps[cam].sync_index:
            ok, image = capture.read()
            if not ok:
                return
            yield int(sync), upright_image(image, turns)
    finally:
        capture.release()


def detect_faces(
    session: Path, cams: Sequence[int], config: FaceSearchConfig, progress: bool = True
) -> dict[int, dict[int, np.ndarray]]:
    """Face boxes of every upright frame: ``{cam: {sync_index: (K, 4) int32}}``."""
    from cuetrack.config.build import BuildContext
    from cuetrack.io.caliscope import find_video_folder, read_caliscope_timestamps
    from cuetrack.progress import progress_bar
    from cuetrack.vision.face_search import FaceSearch

    # The skin plugin's cue hands over its (default) skin model; the core ships none.
    skin = BuildContext(registry=_load_plugins().registry).build("cue", "skin")
    search = FaceSearch(config, skin_model=skin.model)
    stamps = read_caliscope_timestamps(find_video_folder(session) / "timestamps.csv")
    total = sum(len(stamps[c].sync_index) for c in cams if c in stamps)
    out: dict[int, dict[int, np.ndarray]] = {}
    with progress_bar(
        total=total, enabled=progress, desc="faces in every camera", unit="image"
    ) as bar:
        for cam in cams:
            out[cam] = {}
            for sync, image in camera_frames(session, cam):
                out[cam][sync] = search.boxes_in(image)
                bar.update(1)
    return out


@dataclass
class PairResult:
    """One row of the table: a tracker on a pair (or a pair that is not usable)."""

    recording: str
    pair: str
    tracker: str
    usable: bool
    frames: int
    frontal_both: int
    coverage: float = float("nan")
    events: int = 0
    median_face_widths: float = float("nan")
    within_half: float = float("nan")
    implausible: int = 0
    fps: float = float("nan")
    note: str = ""
    extra: dict[str, float] = field(default_factory=dict)


def cross_view_check(
    rig: Rig,
    positions: np.ndarray,
    boxes: list[list[np.ndarray | None]],
    track_cams: Sequence[int],
    eye_height: float = 0.0,
) -> dict[str, Any]:
    """The cross-view figures of one track.

    Parameters
    ----------
    rig : Rig
        Every camera, referenced to the first tracked camera (the imported pair's frame).
    positions : (F, 3) float64
        The track in that frame (NaN rows: no estimate).
    boxes : F lists of C entries, ``(K, 4)`` face boxes or None (no image / not checked)
        Checking cameras' detections; entries of the tracked cameras are ignored.
    track_cams : indices (into ``rig``) of the tracked cameras

    Returns
    -------
    dict with ``coverage``, ``events``, ``median_face_widths``, ``within_half``,
    ``implausible`` (count) and ``distances`` ((events,) face widths, inf where the estimate has
    no projection in a camera that detects a face).
    """
    positions = np.asarray(positions, dtype=np.float64)
    n_frames = positions.shape[0]
    has = np.all(np.isfinite(positions), axis=1)
    safe = np.nan_to_num(positions, nan=0.0)
    centres, _, _ = rig.project(safe)
    depth = np.stack([rig.to_camera(safe, c)[:, 2] for c in range(rig.n_cameras)])  # (C, F)
    camera_centres = np.stack([rig.camera_centre(c) for c in range(rig.n_cameras)])
    nearest_camera = np.min(np.linalg.norm(safe[:, None, :] - camera_centres[None], axis=2), axis=1)
    implausible = has & (
        np.any(depth[list(track_cams)] <= 0, axis=0) | (nearest_camera < MIN_DISTANCE)
    )
    distances: list[float] = []
    for f in np.flatnonzero(has):
        for c in range(rig.n_cameras):
            found = boxes[f][c] if f < len(boxes) else None
            if c in track_cams or found is None or len(found) == 0:
                continue
            if not np.all(np.isfinite(centres[c, f])) or depth[c, f] <= 0:
                d = math.inf
            else:
                delta = np.linalg.norm(eye_points(found, eye_height) - centres[c, f], axis=1)
                d = float(np.min(delta / found[:, 2]))
            distances.append(d)
            if d > OFF_FACE_WIDTHS:
                implausible[f] = True
    events = np.array(distances)
    return {
        "coverage": float(has.mean()) if n_frames else float("nan"),
        "events": int(events.size),
        "median_face_widths": float(np.median(events)) if events.size else float("nan"),
        "within_half": float(np.mean(events <= 0.5)) if events.size else float("nan"),
        "implausible": int(implausible.sum()),
        "distances": events,
    }


def _load_plugins() -> Any:
    """The plugin host, with the plugins' schemas and the ``track`` schema in the ConfigStore."""
    from cuetrack.config.schemas import store_track_schemas
    from cuetrack.config.store import store_schemas
    from cuetrack.plugin_host.host import default_host

    host = default_host()
    store_schemas(host.registry)
    store_track_schemas()
    return host


def compose_tracker_config(tracker: str, overrides: Sequence[str] = ()) -> Any:
    """The ``tracker`` node of the ``track`` config with ``tracker=NAME`` and ``overrides``."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    _load_plugins()
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_module(config_module="cuetrack.conf", version_base="1.3"):
        cfg = compose(config_name="track", overrides=[f"tracker={tracker}", *overrides])
    return cfg.tracker


def track_sequence(
    folder: Path, tracker: str, overrides: Sequence[str] = ()
) -> tuple[np.ndarray, float]:
    """Run ``tracker`` (composed config) over the sequence folder: ``(F, 3)`` positions, frames/s
    of the tracking steps (image decoding excluded)."""
    from cuetrack.config.build import BuildContext, build_tracker
    from cuetrack.io.sequence import SequenceFolder

    node = compose_tracker_config(tracker, overrides)
    source = SequenceFolder(folder)
    host = _load_plugins()
    built = build_tracker(node, BuildContext(registry=host.registry, rig=source.rig, seed=0))
    positions = np.full((len(source), 3), np.nan)
    busy = 0.0
    for i, frame in enumerate(source):
        start = time.perf_counter()
        estimate = built.step(frame)
        busy += time.perf_counter() - start
        if estimate.has_position:
            positions[i] = estimate.position
    return positions, (len(source) / busy if busy > 0 else float("nan"))


def evaluate_recording(
    session: Path,
    trackers: Sequence[str] = DEFAULT_TRACKERS,
    pairs: Sequence[tuple[int, int]] | None = None,
    overrides: Sequence[str] = (),
    min_frontal: int = MIN_FRONTAL_FRAMES,
    work_dir: Path | None = None,
    progress: bool = True,
    on_pair: Callable[[list[PairResult]], None] | None = None,
) -> list[PairResult]:
    """Every pair (or ``pairs``) of the recording's cameras x every tracker: the table's rows.

    Usable pairs are tracked in order of decreasing frames with a face in both cameras;
    ``on_pair`` receives the rows so far after each (to save partial tables).
    """
    from cuetrack.io.caliscope import (
        caliscope_rig,
        find_video_folder,
        import_caliscope,
        read_caliscope_timestamps,
        read_camera_array,
    )
    from cuetrack.progress import progress_bar

    session = Path(session)
    table = read_camera_array(session)
    cams = [c for c, cam in table.items() if not cam.ignore]
    stamps = read_caliscope_timestamps(find_video_folder(session) / "timestamps.csv")
    cams = [c for c in cams if c in stamps]
    if pairs is None:
        pairs = list(combinations(cams, 2))
    for pair in pairs:
        for c in pair:
            if c not in cams:
                raise ConfigError(f"--pairs: camera {c} is not in {session} (cameras {cams})")
    config = check_search()
    boxes = detect_faces(session, cams, config, progress)
    recording = session.resolve().name
    rows: list[PairResult] = []
    usable_pairs = []
    for a, b in pairs:
        common = np.intersect1d(stamps[a].sync_index, stamps[b].sync_index)
        both = sum(
            1 for s in common if len(boxes[a].get(int(s), ())) and len(boxes[b].get(int(s), ()))
        )
        if both < min_frontal:
            rows.append(
                PairResult(
                    recording,
                    f"{a},{b}",
                    "-",
                    False,
                    int(common.size),
                    both,
                    note=f"not usable: a face in both cameras in {both} frames (< {min_frontal})",
                )  # fmt: skip
            )
        else:
            usable_pairs.append((a, b, common, both))
    usable_pairs.sort(key=lambda p: -p[3])
    with tempfile.TemporaryDirectory(dir=work_dir, prefix="real_pairs-") as tmp:
        bar = progress_bar(
            total=len(usable_pairs) * len(trackers), enabled=progress, desc="pairs x trackers"
        )
        try:
            for a, b, _, both in usable_pairs:
                folder = Path(tmp) / f"cam{a}_cam{b}"
                imported = import_caliscope(session, [a, b], folder)
                syncs = imported.sync_indices
                order = [a, b] + [c for c in cams if c not in (a, b)]
                rig = caliscope_rig(session, order, upright=True)
                per_frame: list[list[np.ndarray | None]] = [
                    [None, None, *(boxes[c].get(int(s)) for c in order[2:])] for s in syncs
                ]
                for name in trackers:
                    bar.set_postfix_str(f"cameras {a},{b}: {name}")
                    positions, fps = track_sequence(folder, name, overrides)
                    check = cross_view_check(rig, positions, per_frame, [0, 1], config.eye_height)
                    rows.append(
                        PairResult(
                            recording,
                            f"{a},{b}",
                            name,
                            True,
                            len(syncs),
                            both,
                            coverage=check["coverage"],
                            events=check["events"],
                            median_face_widths=check["median_face_widths"],
                            within_half=check["within_half"],
                            implausible=check["implausible"],
                            fps=fps,
                        )  # fmt: skip
                    )
                    bar.update(1)
                if on_pair is not None:
                    on_pair(sorted(rows, key=lambda r: (r.pair, r.tracker)))
        finally:
            bar.close()
    rows.sort(key=lambda r: (r.pair, r.tracker))
    return rows


CSV_COLUMNS = (
    "recording", "pair", "tracker", "usable", "frames", "frontal_both", "coverage", "events",
    "median_face_widths", "within_half", "implausible", "fps", "note",
)  # fmt: skip


def _number(value: float, digits: int) -> str:
    return "n/a" if isinstance(value, float) and math.isnan(value) else f"{value:.{digits}f}"


def to_csv(rows: Sequence[PairResult]) -> str:
    lines = [",".join(CSV_COLUMNS)]
    for row in rows:
        data = asdict(row)
        lines.append(
            ",".join(
                str(data[k]).replace(",", ";") if k in ("pair", "note") else str(data[k])
                for k in CSV_COLUMNS
            )
        )
    return "\n".join(lines) + "\n"


def to_markdown(rows: Sequence[PairResult]) -> str:
    """The table: one row per pair and tracker; not usable pairs in one row each."""
    titles = (
        "pair", "tracker", "frames", "face in both", "coverage (%)", "check events",
        "median (face widths)", "within 0.5 w (%)", "implausible frames",
    )  # fmt: skip
    lines = ["| " + " | ".join(titles) + " |", "|" + "---|" * len(titles)]
    for r in rows:
        if not r.usable:
            lines.append(f"| {r.pair} | {r.note} | {r.frames} | {r.frontal_both} | | | | | |")
            continue
        lines.append(
            f"| {r.pair} | {r.tracker} | {r.frames} | {r.frontal_both} | "
            f"{_number(100 * r.coverage, 0)} | {r.events} | {_number(r.median_face_widths, 2)} | "
            f"{_number(100 * r.within_half, 0)} | {r.implausible} ({_number(100 * r.implausible / max(r.frames, 1), 0)} %) |"
        )
    return "\n".join(lines) + "\n"


def _parse_pairs(values: Sequence[str] | None) -> list[tuple[int, int]] | None:
    if not values:
        return None
    out = []
    for value in values:
        try:
            a, b = (int(v) for v in value.split(","))
        except ValueError:
            raise ConfigError(f"--pairs {value}: expected two camera ids such as 2,3") from None
        out.append((a, b))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cuetrack.evaluation.real_pairs",
        description="track from every camera pair of a caliscope recording, check in the others",
    )
    parser.add_argument("session", type=Path, help="caliscope session folder")
    parser.add_argument(
        "--trackers", default=",".join(DEFAULT_TRACKERS), help="comma-separated tracker names"
    )
    parser.add_argument("--pairs", nargs="*", help="only these pairs, e.g. 2,3 0,1 (default: all)")
    parser.add_argument(
        "--override", action="append", default=[], help="a tracker config override (repeatable)"
    )
    parser.add_argument("--min-frontal", type=int, default=MIN_FRONTAL_FRAMES)
    parser.add_argument("--out", type=Path, help="folder for <recording>.csv and <recording>.md")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        if not (args.session / "camera_array.toml").is_file():
            raise DataError("no camera_array.toml: not a caliscope session", path=args.session)
        if args.out is not None and not args.out.is_dir():
            raise DataError("output folder does not exist", path=args.out)
        trackers = [t.strip() for t in args.trackers.split(",") if t.strip()]
        name = args.session.resolve().name

        def save(rows: list[PairResult]) -> None:
            if args.out is not None:
                atomic_write_text(args.out / f"{name}.csv", to_csv(rows))
                atomic_write_text(args.out / f"{name}.md", to_markdown(rows))

        rows = evaluate_recording(
            args.session,
            trackers,
            _parse_pairs(args.pairs),
            args.override,
            args.min_frontal,
            work_dir=args.out,
            progress=not args.no_progress,
            on_pair=save,
        )
        print(to_markdown(rows), end="")
        save(rows)
    except CuetrackError as exc:
        print(f"cuetrack: {exc}", file=sys.stderr)
        return exc.exit_code
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
