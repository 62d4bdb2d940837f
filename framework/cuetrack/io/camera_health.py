"""Camera health: a camera that delivers useless images is treated as unobserved.

A camera that dies rarely stops delivering frames: it sends all-black or constant images (lens
cap, lost exposure control, a blank buffer) or repeats its last image (a stalled driver). Cues
would read these as evidence that the person vanished (black) or stands still (frozen). The check
runs where frames enter tracking (:func:`cuetrack.runner.run_tracker`) and replaces such an image
by ``None``, which every cue already treats as "this camera sees nothing" (see
:class:`cuetrack.interfaces.Frame`).

Checks, per camera and frame:

``black``
    The brightest sampled pixel is at most ``black_max`` grey levels. A dark room still has
    lamps, windows, hot pixels and sensor noise above that.
``blank``
    The sampled pixels' standard deviation is below ``flat_std``: one flat colour (a grey or
    green error frame). Real images have sensor noise of at least a grey level or two.
``frozen``
    Byte-identical to the camera's previous image while another camera's image changed. Real
    sensors never repeat an image exactly; an exact repeat means the camera stopped delivering.
    When every camera repeats (a paused source, a noise-free synthetic still), nothing is
    flagged: there is no working camera to prefer.

One warning (:class:`CameraFaultWarning`) is issued when a camera's fault stretch begins, naming
the camera, the kind and the frame; the recovery is logged. :attr:`CameraHealth.counts` holds
the frames flagged per camera and kind for the run summary.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field

import numpy as np

from cuetrack.interfaces import Frame

log = logging.getLogger(__name__)

#: Statistics are computed on a grid of about this many samples along the shorter image side.
_SAMPLES_PER_SIDE = 120


class CameraFaultWarning(UserWarning):
    """A camera started delivering black, blank or frozen images."""


@dataclass
class CameraHealthConfig:
    """Thresholds of the camera-health check (``camera_health.*`` of ``cuetrack-track``).

    Attributes
    ----------
    enabled : bool
        False: every image is used as delivered.
    black_max : float
        An image whose brightest sampled pixel is at most this (grey levels, 0-255) is black.
    flat_std : float
        An image whose sampled pixels have a standard deviation below this is blank.
    frozen : bool
        Flag an image byte-identical to the same camera's previous one.
    """

    enabled: bool = True
    black_max: float = 10.0
    flat_std: float = 1.0
    frozen: bool = True


def fault_summary(counts: dict[tuple[int, str], int]) -> str | None:
    """``camera faults (treated as unobserved): camera 1 black 15 frames, ...`` or None."""
    if not counts:
        return None
    parts = [f"camera {c} {kind} {n} frames" for (c, kind), n in sorted(counts.items())]
    return f"camera faults (treated as unobserved): {', '.join(parts)}"


@dataclass
class _CameraState:
    previous: np.ndarray | None = None
    fault: str | None = None  # the kind of the current fault stretch
    since: int = 0  # first frame of the current fault stretch


@dataclass
class CameraHealth:
    """Stateful per-camera check of a stream of frames; see the module docstring.

    Parameters
    ----------
    config : CameraHealthConfig

    Attributes
    ----------
    counts : dict of (int, str) to int
        Frames flagged, per ``(camera, kind)``.
    """

    config: CameraHealthConfig = field(default_factory=CameraHealthConfig)
    counts: dict[tuple[int, str], int] = field(default_factory=dict)
    _cameras: list[_CameraState] = field(default_factory=list)

    def check(self, frame: Frame) -> Frame:
        """``frame``, or a copy with ``None`` in place of every faulty camera's image."""
        if not self.config.enabled:
            return frame
        while len(self._cameras) < frame.n_cameras:
            self._cameras.append(_CameraState())
        repeats = [self._repeats(c, image) for c, image in enumerate(frame.images)]
        delivered = [image is not None for image in frame.images]
        others_changed = [
            any(d and not r for k, (d, r) in enumerate(zip(delivered, repeats)) if k != c)
            or frame.n_cameras == 1
            for c in range(frame.n_cameras)
        ]
        kinds: list[str | None] = []
        for c, image in enumerate(frame.images):
            kind = self._blank_kind(image)
            if kind is None and self.config.frozen and repeats[c] and others_changed[c]:
                kind = "frozen"
            kinds.append(kind)
            self._remember(c, image)
            self._track_stretch(c, kind, frame)
        if not any(kinds):
            return frame
        images = tuple(None if kind else image for kind, image in zip(kinds, frame.images))
        return Frame(frame.index, frame.timestamp, images)

    def summary(self) -> str | None:
        """One line for the run summary, or None when no camera was flagged."""
        return fault_summary(self.counts)

    # -- checks ----------------------------------------------------------------------------------

    def _blank_kind(self, image: np.ndarray | None) -> str | None:
        if image is None or image.size == 0:
            return None
        step = max(1, min(image.shape[0], image.shape[1]) // _SAMPLES_PER_SIDE)
        sample = image[::step, ::step]
        if float(sample.max()) <= self.config.black_max:
            return "black"
        if float(sample.std()) < self.config.flat_std:
            return "blank"
        return None

    def _repeats(self, camera: int, image: np.ndarray | None) -> bool:
        previous = self._cameras[camera].previous
        if image is None or previous is None or previous.shape != image.shape:
            return False
        step = max(1, min(image.shape[0], image.shape[1]) // _SAMPLES_PER_SIDE)
        # The sparse grid differs at once for a live camera; the full compare runs only on a repeat.
        if not np.array_equal(previous[::step, ::step], image[::step, ::step]):
            return False
        return bool(np.array_equal(previous, image))

    def _remember(self, camera: int, image: np.ndarray | None) -> None:
        """Keep a copy: a source may reuse its image buffer for the next frame."""
        if image is None or not self.config.frozen:
            return
        state = self._cameras[camera]
        if (
            state.previous is None
            or state.previous.shape != image.shape
            or state.previous.dtype != image.dtype
        ):
            state.previous = image.copy()
        elif state.previous is not image:
            np.copyto(state.previous, image)

    def _track_stretch(self, camera: int, kind: str | None, frame: Frame) -> None:
        state = self._cameras[camera]
        if kind is not None:
            self.counts[(camera, kind)] = self.counts.get((camera, kind), 0) + 1
        if kind == state.fault:
            return
        if state.fault is not None:
            log.info(
                "camera %d: %s from frame %d to %d; %s",
                camera, state.fault, state.since, frame.index - 1,
                "used again" if kind is None else f"now {kind}",
            )  # fmt: skip
        if kind is not None:
            warnings.warn(
                f"camera {camera}: {kind} images from frame {frame.index} (t={frame.timestamp:.2f} s); "
                "treated as unobserved until it recovers",
                CameraFaultWarning,
                stacklevel=3,
            )
        state.fault, state.since = kind, frame.index
