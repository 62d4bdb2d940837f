"""Overlay video of a tracked sequence (the paper's Fig. 4).

Each video frame shows both camera views with the estimate's head circle and torso box (the body
cue's region of Eq. 16: a square of side ``2 r'`` centred ``2 r'`` below the head) projected into
them, the ground-truth head circle where the sequence has one, and a bird's-eye X-Z panel with the
estimate's and the ground truth's trails. Particles are not drawn: tracks.csv does not carry them.

Colours (BGR): estimate green, torso box cyan, ground truth white.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cuetrack.errors import DataError
from cuetrack.geometry.rig import Rig

ESTIMATE = (60, 200, 60)
TORSO = (220, 200, 40)
TRUTH = (255, 255, 255)
TEXT = (255, 255, 255)
PANEL_BG = (40, 40, 40)
GRID = (80, 80, 80)
CAMERA = (0, 140, 255)
#: Head radius drawn when tracks.csv has none (metres).
DEFAULT_RADIUS = 0.1
#: Height of every panel in the video, pixels.
PANEL_HEIGHT = 360


@dataclass(frozen=True)
class TrackTable:
    """A tracks.csv indexed by frame.

    Attributes
    ----------
    frames : (F,) int64
    xyz : (F, 3) float64, NaN where there is no estimate
    r : (F,) float64, NaN where unknown
    state : (F,) str
    """

    frames: np.ndarray
    xyz: np.ndarray
    r: np.ndarray
    state: np.ndarray

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> TrackTable:
        from cuetrack.io.tracks import read_tracks

        cols = read_tracks(path)
        n = len(cols["frame"])
        r = cols.get("r", np.full(n, np.nan))
        state = cols.get("state", np.full(n, "", dtype=object))
        xyz = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
        return cls(cols["frame"], xyz, np.asarray(r, dtype=np.float64), np.asarray(state))

    def row(self, frame: int) -> int | None:
        hit = np.flatnonzero(self.frames == frame)
        return int(hit[0]) if hit.size else None


class BirdsEye:
    """Maps X-Z positions (metres) into a square panel and draws trails on it.

    Parameters
    ----------
    points : (N, 3) float64
        Everything that must fit (tracks, ground truth, camera centres); NaN rows ignored.
    size : int
        Panel side in pixels.
    """

    def __init__(self, points: np.ndarray, size: int = PANEL_HEIGHT) -> None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if pts.size == 0:
            pts = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 3.0]])
        lo = pts[:, [0, 2]].min(axis=0)
        hi = pts[:, [0, 2]].max(axis=0)
        centre = (lo + hi) / 2
        half = max(float(np.max(hi - lo)) / 2 * 1.15, 0.5)
        self.origin = centre - half
        self.span = 2 * half
        self.size = int(size)

    def to_pixels(self, xyz: np.ndarray) -> np.ndarray:
        """``(N, 2) int32`` panel pixels of ``(N, 3)`` points (z upwards on the panel)."""
        xz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)[:, [0, 2]]
        uv = (xz - self.origin) / self.span * (self.size - 1)
        uv[:, 1] = (self.size - 1) - uv[:, 1]
        return np.round(uv).astype(np.int32)

    def background(self, cameras: np.ndarray) -> np.ndarray:
        """The panel with a 0.5 m grid and the camera centres ``(C, 3)``."""
        panel = np.full((self.size, self.size, 3), PANEL_BG, dtype=np.uint8)
        step = 0.5
        for value in np.arange(
            np.floor(self.origin[0] / step) * step, self.origin[0] + self.span, step
        ):
            u = int(round((value - self.origin[0]) / self.span * (self.size - 1)))
            cv2.line(panel, (u, 0), (u, self.size - 1), GRID, 1)
        for value in np.arange(
            np.floor(self.origin[1] / step) * step, self.origin[1] + self.span, step
        ):
            v = (self.size - 1) - int(round((value - self.origin[1]) / self.span * (self.size - 1)))
            cv2.line(panel, (0, v), (self.size - 1, v), GRID, 1)
        for u, v in self.to_pixels(cameras):
            tri = np.array([[u, v - 7], [u - 6, v + 5], [u + 6, v + 5]], dtype=np.int32)
            cv2.fillPoly(panel, [tri], CAMERA)
        font = cv2.FONT_HERSHEY_SIMPLEX
        cv2.putText(panel, "bird's-eye X-Z, 0.5 m grid", (6, 16), font, 0.45, TEXT, 1, cv2.LINE_AA)
        cv2.putText(panel, "estimate", (6, self.size - 30), font, 0.45, ESTIMATE, 1, cv2.LINE_AA)
        cv2.putText(panel, "ground truth", (6, self.size - 12), font, 0.45, TRUTH, 1, cv2.LINE_AA)
        cv2.putText(
            panel, "cameras", (self.size - 70, self.size - 12), font, 0.45, CAMERA, 1, cv2.LINE_AA
        )
        return panel

    def trail(self, panel: np.ndarray, xyz: np.ndarray, colour: tuple[int, int, int]) -> None:
        """Draw a polyline of ``(N, 3)`` positions (NaN rows break it) and a dot at the last one."""
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        ok = np.all(np.isfinite(xyz), axis=1)
        if not ok.any():
            return
        pix = self.to_pixels(np.where(ok[:, None], xyz, 0.0))
        edges = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            cv2.polylines(panel, [pix[a:b].reshape(-1, 1, 2)], False, colour, 1, cv2.LINE_AA)
        if ok[-1]:
            cv2.circle(panel, tuple(int(c) for c in pix[-1]), 5, colour, -1, cv2.LINE_AA)


def draw_head(
    image: np.ndarray,
    rig: Rig,
    camera: int,
    position: np.ndarray,
    radius: float,
    colour: tuple[int, int, int],
    torso: bool = False,
) -> bool:
    """Draw the projected head circle (and torso box) of one 3D head into ``image`` in place.

    Parameters
    ----------
    image : (H, W, 3) uint8 BGR
    rig : Rig
    camera : int
    position : (3,) float64, metres
    radius : float, metres
    colour : BGR
    torso : bool
        Also draw the body region of Eq. 16 (side ``2 r'``, centred ``2 r'`` below the head).

    Returns
    -------
    bool
        Whether the head projects in front of the camera (anything was drawn).
    """
    position = np.asarray(position, dtype=np.float64).reshape(1, 3)
    if not np.all(np.isfinite(position)):
        return False
    centres, radii, _ = rig.project(position, np.array([radius]))
    u, v = centres[camera, 0]
    rr = radii[camera, 0]
    if not (np.isfinite(u) and np.isfinite(v) and np.isfinite(rr) and rr > 0):
        return False
    limit = 4 * max(image.shape[:2])
    if abs(u) > limit or abs(v) > limit:
        return False
    centre = (int(round(u)), int(round(v)))
    cv2.circle(image, centre, max(int(round(rr)), 2), colour, 2, cv2.LINE_AA)
    cv2.drawMarker(image, centre, colour, cv2.MARKER_CROSS, 8, 1, cv2.LINE_AA)
    if torso:
        top_left = (int(round(u - rr)), int(round(v + rr)))
        bottom_right = (int(round(u + rr)), int(round(v + 3 * rr)))
        cv2.rectangle(image, top_left, bottom_right, TORSO, 2, cv2.LINE_AA)
    return True


def _fit(image: np.ndarray | None, size: tuple[int, int]) -> np.ndarray:
    width, height = size
    if image is None:
        blank = np.zeros((height, width, 3), dtype=np.uint8)
        cv2.putText(blank, "no image", (10, height // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.7, TEXT, 1)
        return blank
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)


class OverlayRenderer:
    """Composes overlay frames for one sequence and one track.

    Parameters
    ----------
    rig : Rig
    track : TrackTable
    truth : GroundTruth or None
    """

    def __init__(self, rig: Rig, track: TrackTable, truth: Any = None) -> None:
        self.rig = rig
        self.track = track
        self.truth = truth
        cams = np.stack([rig.camera_centre(c) for c in range(rig.n_cameras)])
        extent = [track.xyz, cams]
        if truth is not None and len(truth):
            extent.append(truth.xyz)
        self.birdseye = BirdsEye(np.concatenate(extent), PANEL_HEIGHT)
        self.panel = self.birdseye.background(cams)
        self.view_sizes = [
            (int(round(c.width * PANEL_HEIGHT / c.height)) // 2 * 2, PANEL_HEIGHT)
            for c in rig.cameras
        ]
        self.size = (sum(w for w, _ in self.view_sizes) + PANEL_HEIGHT, PANEL_HEIGHT)
        self._est_trail: list[np.ndarray] = []
        self._truth_trail: list[np.ndarray] = []

    def _truth_at(self, frame: int) -> tuple[np.ndarray, float] | None:
        if self.truth is None:
            return None
        value = self.truth.at(frame)
        if value is None:
            return None
        radius = float(value[3]) if np.isfinite(value[3]) else DEFAULT_RADIUS
        return value[:3], radius

    def render(self, frame: Any) -> np.ndarray:
        """``(H, W, 3) uint8 BGR`` overlay of one :class:`~cuetrack.interfaces.Frame`.

        Frames must be given in order: the bird's-eye trails accumulate.
        """
        row = self.track.row(frame.index)
        est = np.full(3, np.nan) if row is None else self.track.xyz[row]
        radius = (
            DEFAULT_RADIUS
            if row is None or not np.isfinite(self.track.r[row])
            else float(self.track.r[row])
        )
        state = "" if row is None else str(self.track.state[row])
        truth = self._truth_at(frame.index)
        self._est_trail.append(est)
        self._truth_trail.append(np.full(3, np.nan) if truth is None else truth[0])

        views = []
        for cam, size in enumerate(self.view_sizes):
            image = frame.images[cam] if cam < len(frame.images) else None
            canvas = None if image is None else image.copy()
            if canvas is not None:
                if truth is not None:
                    draw_head(canvas, self.rig, cam, truth[0], truth[1], TRUTH)
                draw_head(canvas, self.rig, cam, est, radius, ESTIMATE, torso=True)
            view = _fit(canvas, size)
            name = ("left", "right")[cam] if cam < 2 else f"camera {cam}"
            cv2.putText(
                view, name, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 3, cv2.LINE_AA
            )
            cv2.putText(view, name, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, TEXT, 1, cv2.LINE_AA)
            views.append(view)
        panel = self.panel.copy()
        self.birdseye.trail(panel, np.array(self._truth_trail), TRUTH)
        self.birdseye.trail(panel, np.array(self._est_trail), ESTIMATE)
        out = np.concatenate([*views, panel], axis=1)
        label = f"frame {frame.index}  t={frame.timestamp:.2f}s  {state}"
        cv2.putText(
            out,
            label,
            (8, PANEL_HEIGHT - 10),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.55,
            (0, 0, 0),
            3,
            cv2.LINE_AA,
        )
        cv2.putText(
            out, label, (8, PANEL_HEIGHT - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.55, TEXT, 1, cv2.LINE_AA
        )
        return out


def render_overlay_video(
    source: Any,
    tracks: str | os.PathLike[str] | TrackTable,
    out: str | os.PathLike[str],
    max_frames: int | None = None,
    progress: bool = True,
    *,
    overwrite: bool = True,
) -> Path:
    """Write the overlay video of ``source`` (a SequenceFolder) and its track (mp4v in ``out``).

    The video is written beside ``out`` under a temporary name (:mod:`cuetrack.io.atomic`),
    read back to check that it holds every frame (OpenCV's writer does not report a full disk),
    and renamed to ``out``: an earlier video there is replaced only by a complete one.

    Parameters
    ----------
    source : SequenceFolder
        Iterable of frames with ``rig``, ``fps``, ``groundtruth``.
    tracks : path or TrackTable
        The tracker's output (tracks.csv).
    out : path-like
        The video file (``.mp4``).
    max_frames : int, optional
    progress : bool
        Show a progress bar.
    overwrite : bool
        Replace an existing ``out`` (else DataError when it appeared meanwhile).

    Returns
    -------
    Path

    Raises
    ------
    DataError
        The video cannot be opened for writing, or does not read back complete.
    """
    from cuetrack.io.atomic import atomic_path
    from cuetrack.progress import progress_bar

    out = Path(out)
    track = tracks if isinstance(tracks, TrackTable) else TrackTable.read(tracks)
    renderer = OverlayRenderer(source.rig, track, getattr(source, "groundtruth", None))
    fps = float(getattr(source, "fps", 15.0) or 15.0)
    total = len(source) if hasattr(source, "__len__") else None
    if max_frames is not None and total is not None:
        total = min(total, int(max_frames))
    with atomic_path(out, overwrite=overwrite) as partial:
        fourcc = cv2.VideoWriter_fourcc(*"mp4v")  # type: ignore[attr-defined]
        writer = cv2.VideoWriter(str(partial), fourcc, fps, renderer.size)
        if not writer.isOpened():
            raise DataError("cannot be opened for writing as an mp4v video", path=out)
        written = 0
        try:
            with progress_bar(
                total=total, enabled=progress, desc=f"video {out.name}", unit="frame", leave=False
            ) as bar:
                for count, frame in enumerate(source):
                    if max_frames is not None and count >= max_frames:
                        break
                    writer.write(renderer.render(frame))
                    written += 1
                    bar.update()
        finally:
            writer.release()
        _check_video_complete(partial, written, out)
    return out


def _check_video_complete(path: Path, written: int, out: Path) -> None:
    """DataError unless the video at ``path`` decodes ``written`` frames' worth of container."""
    if written == 0:
        return
    capture = cv2.VideoCapture(str(path))
    try:
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if capture.isOpened() else 0
    finally:
        capture.release()
    if count != written:
        raise DataError(
            f"cannot be written completely ({count} of {written} frames read back): is the "
            f"disk full?",
            path=out,
        )


def render_overlay_frames(source: Any, track: TrackTable) -> Iterator[tuple[int, np.ndarray]]:
    """``(frame index, (H, W, 3) uint8 BGR overlay)`` for every frame of ``source`` (stills, tests)."""
    renderer = OverlayRenderer(source.rig, track, getattr(source, "groundtruth", None))
    for frame in source:
        yield frame.index, renderer.render(frame)
