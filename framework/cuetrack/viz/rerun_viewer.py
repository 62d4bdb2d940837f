"""``viewer=rerun``: a run logged to the Rerun viewer (``rerun-sdk``, the ``viewer`` extra).

What is logged, on the timelines ``frame`` (frame index) and ``time`` (the frame's timestamp):

- ``world``: camera 0's coordinates (x right, y down, z forward, metres), as in the rig;
- ``world/cam{c}``: each camera's pose (static) and ``world/cam{c}/image`` its pinhole (the
  camera frustum in 3D) and image (JPEG), with ``.../particles`` (the particle cloud projected
  into that camera, brighter for heavier particles) and ``.../estimate`` (the estimated head:
  its projected centre with the projected radius);
- ``world/particles`` (the cloud in 3D) and ``world/head`` (the estimate, a sphere of the
  estimated radius), ``world/trajectory`` (the estimates so far);
- ``tracker/n_eff`` (effective sample size: the evidence spread over the particles),
  ``tracker/log_evidence``, ``tracker/state`` (0 detecting, 1 tracking, 2 lost) and
  ``tracker/phase`` (a text log line at every change of state).

The particle cloud comes from the tracker's read-only ``particle_cloud()`` where it has one
(the particle filter); other trackers are shown by their estimates only. ``rerun`` is imported
only here, when a run asks for the viewer: without ``viewer=rerun`` nothing of this runs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cuetrack.errors import ConfigError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Estimate, Frame
from cuetrack.io.atomic import commit, discard, partial_file
from cuetrack.viz.rerun_config import RerunViewerConfig

STATE_CODES = {"detecting": 0, "tracking": 1, "lost": 2}
INSTALL_HINT = "pip install -e '.[viewer]' (or pip install rerun-sdk)"
_ESTIMATE_COLOUR = (255, 64, 32)
_TRAIL_COLOUR = (255, 200, 0)


def import_rerun() -> Any:
    """The ``rerun`` module, or a one-line :class:`ConfigError` saying how to install it."""
    import importlib

    try:  # by name: an optional dependency, typed as Any here
        return importlib.import_module("rerun")
    except ImportError:
        raise ConfigError(f"viewer=rerun needs the Rerun SDK: {INSTALL_HINT}") from None


def _weight_colours(weights: np.ndarray) -> np.ndarray:
    """``(N, 3) uint8``: dark blue for light particles to bright cyan for the heaviest."""
    level = weights / weights.max() if weights.size and weights.max() > 0 else weights
    level = np.sqrt(np.clip(level, 0.0, 1.0))[:, None]
    dark, bright = np.array([30.0, 40.0, 120.0]), np.array([80.0, 255.0, 255.0])
    return (dark + level * (bright - dark)).astype(np.uint8)


class RerunViewer:
    """Log a run to Rerun: a file (``save``) or the viewer (``spawn``).

    Parameters
    ----------
    rig : Rig
    save : path-like, optional
        Write the recording here; it is written beside it under a temporary name
        (``<name>.partial-XXXXXXXX.rrd``, :mod:`cuetrack.io.atomic`) and renamed by
        :meth:`close`, so an interrupted run leaves no half file at ``save``.
    spawn : bool
        Start the Rerun viewer and stream to it.
    images, jpeg_quality, max_particles, trail_frames
        As :class:`~cuetrack.viz.rerun_config.RerunViewerConfig`.
    name : str
        The recording's application id.
    """

    def __init__(
        self,
        rig: Rig,
        config: RerunViewerConfig | None = None,
        *,
        save: str | os.PathLike[str] | None = None,
        spawn: bool = False,
        name: str = "cuetrack",
    ) -> None:
        config = config if config is not None else RerunViewerConfig()
        images, jpeg_quality = config.images, config.jpeg_quality
        max_particles, trail_frames = config.max_particles, config.trail_frames
        if save is None and not spawn:
            raise ConfigError("viewer: give viewer.save=FILE.rrd or viewer.spawn=true")
        if not (isinstance(jpeg_quality, int) and 1 <= jpeg_quality <= 100):
            raise ConfigError(f"viewer.jpeg_quality must be 1-100, got {jpeg_quality!r}")
        for key, value in (("max_particles", max_particles), ("trail_frames", trail_frames)):
            if not (isinstance(value, int) and value >= 0):
                raise ConfigError(f"viewer.{key} must be a whole number >= 0, got {value!r}")
        rr = import_rerun()
        self.rr = rr
        self.rig = rig
        self.images = bool(images)
        self.jpeg_quality = int(jpeg_quality)
        self.max_particles = int(max_particles)
        self.trail_frames = int(trail_frames)
        self.path = None if save is None else Path(save)
        self._temporary: Path | None = None
        self._trail: list[np.ndarray] = []
        self._state: str | None = None
        self.rec = rr.RecordingStream(name)
        if self.path is not None:
            # <name>.partial-XXXXXXXX.rrd beside the target (io.atomic: created exclusively,
            # an unpredictable name); Rerun's file sink truncates and fills it.
            self._temporary = partial_file(self.path, suffix=".rrd")
        try:
            if self._temporary is not None:
                self.rec.save(self._temporary)
            if spawn:
                self.rec.spawn()
            self._log_rig()
        except BaseException:
            discard(self._temporary)  # nothing recorded yet: no partial file left behind
            raise

    # -- static ------------------------------------------------------------------------------

    def _log_rig(self) -> None:
        rr, rec = self.rr, self.rec
        rec.log("world", rr.ViewCoordinates.RDF, static=True)
        for c, camera in enumerate(self.rig.cameras):
            # The rig maps world to camera coordinates: x_cam = R X + T.
            rec.log(
                f"world/cam{c}",
                rr.Transform3D(
                    translation=self.rig.T[c],
                    mat3x3=self.rig.R[c],
                    relation=rr.TransformRelation.ChildFromParent,
                ),
                static=True,
            )
            rec.log(
                f"world/cam{c}/image",
                rr.Pinhole(
                    image_from_camera=camera.K,
                    width=camera.width,
                    height=camera.height,
                    camera_xyz=rr.ViewCoordinates.RDF,
                    image_plane_distance=0.3,
                ),
                static=True,
            )
        rec.log("tracker/n_eff", rr.SeriesLines(names="n_eff"), static=True)
        rec.log("tracker/log_evidence", rr.SeriesLines(names="log evidence"), static=True)
        rec.log(
            "tracker/state", rr.SeriesLines(names="0 detecting, 1 tracking, 2 lost"), static=True
        )

    # -- per frame ---------------------------------------------------------------------------

    def log(self, frame: Frame, estimate: Estimate, tracker: Any = None) -> None:
        """Log one frame: images, particle cloud, estimate, trajectory and the tracker's state."""
        rr, rec = self.rr, self.rec
        rec.set_time("frame", sequence=int(frame.index))
        rec.set_time("time", duration=float(frame.timestamp))
        if self.images:
            self._log_images(frame)
        cloud = self._cloud(tracker)
        if cloud is not None:
            positions, weights = cloud
            colours = _weight_colours(weights)
            rec.log("world/particles", rr.Points3D(positions, colors=colours, radii=0.005))
            self._log_projected("particles", positions, None, colours)
        else:
            rec.log("world/particles", rr.Clear(recursive=False))
        if estimate.has_position:
            position = np.asarray(estimate.position, dtype=np.float64)
            radius = float(estimate.radius) if np.isfinite(estimate.radius) else 0.1
            rec.log(
                "world/head",
                rr.Ellipsoids3D(centers=[position], radii=[radius], colors=[_ESTIMATE_COLOUR]),
            )
            self._log_projected("estimate", position[None], radius, None)
            self._trail = (
                (self._trail + [position])[-self.trail_frames :] if self.trail_frames else []
            )
        else:
            rec.log("world/head", rr.Clear(recursive=False))
            self._log_projected("estimate", np.zeros((0, 3)), None, None)
        if len(self._trail) >= 2:
            rec.log(
                "world/trajectory",
                rr.LineStrips3D([np.array(self._trail)], colors=[_TRAIL_COLOUR], radii=0.004),
            )
        self._log_state(estimate)

    def _cloud(self, tracker: Any) -> tuple[np.ndarray, np.ndarray] | None:
        """``(positions (K, 3), weights (K,))`` of the heaviest particles, or None."""
        accessor = getattr(tracker, "particle_cloud", None)
        cloud = accessor() if callable(accessor) else None
        if cloud is None or self.max_particles == 0:
            return None
        states, weights = cloud
        keep = np.argsort(weights)[::-1][: self.max_particles]
        return np.asarray(states[keep, :3], np.float64), np.asarray(weights[keep], np.float64)

    def _log_images(self, frame: Frame) -> None:
        quality = [int(cv2.IMWRITE_JPEG_QUALITY), self.jpeg_quality]
        for c, image in enumerate(frame.images):
            if image is None:
                self.rec.log(f"world/cam{c}/image", self.rr.Clear(recursive=False))
                continue
            ok, encoded = cv2.imencode(".jpg", image, quality)
            if ok:
                self.rec.log(
                    f"world/cam{c}/image",
                    self.rr.EncodedImage(contents=encoded.tobytes(), media_type="image/jpeg"),
                )

    def _log_projected(
        self, name: str, points: np.ndarray, radius: float | None, colours: np.ndarray | None
    ) -> None:
        """Project ``points (K, 3)`` into every camera; ``radius`` (metres) sizes them."""
        rr = self.rr
        points = np.asarray(points, np.float64).reshape(-1, 3)
        for c, camera in enumerate(self.rig.cameras):
            local = self.rig.to_camera(points, c)
            uv, _ = camera.project(local)
            seen = np.isfinite(uv).all(axis=1)  # NaN behind the camera or off the lens model
            radii: Any = 1.5
            if radius is not None:
                radii = camera.K[0, 0] * radius / local[seen, 2]
            self.rec.log(
                f"world/cam{c}/image/{name}",
                rr.Points2D(
                    uv[seen],
                    radii=radii,
                    colors=_ESTIMATE_COLOUR if colours is None else colours[seen],
                ),
            )

    def _log_state(self, estimate: Estimate) -> None:
        rr, rec = self.rr, self.rec
        state = str(estimate.state)
        rec.log("tracker/state", rr.Scalars(float(STATE_CODES.get(state, -1))))
        if np.isfinite(estimate.n_eff):
            rec.log("tracker/n_eff", rr.Scalars(float(estimate.n_eff)))
        evidence = estimate.extra.get("log_evidence")
        if evidence is not None and np.isfinite(evidence):
            rec.log("tracker/log_evidence", rr.Scalars(float(evidence)))
        if state != self._state:
            rec.log("tracker/phase", rr.TextLog(state))
            self._state = state

    def close(self) -> Path | None:
        """Flush; with ``save``, rename the finished recording into place and return its path."""
        self.rec.flush()
        self.rec.disconnect()
        if self._temporary is None or self.path is None:
            return None
        return commit(self._temporary, self.path)

    def abandon(self) -> None:
        """Stop logging after a failed run; a partial recording is removed, never left at save."""
        self.rec.disconnect()
        discard(self._temporary)
