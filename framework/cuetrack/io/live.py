"""Live cameras as a :class:`cuetrack.interfaces.Source`: ``cv2.VideoCapture`` per camera.

One reader thread per camera grabs frames and stamps each with its capture time; the consumer
(the tracking loop) pairs the cameras' frames by nearest capture time. In real-time mode each
camera hands over through a buffer of ``buffer_s`` seconds of frames (or ``buffer_frames``);
when it is full the oldest frame is replaced by the newest, so a slow tracker never falls further
behind than the buffer, and the replaced frames are counted in
:attr:`CameraSource.dropped_frames`. A tracker that keeps up on average loses nothing to a slow
step now and then. Otherwise (``realtime=False``) the buffers block the readers, and every frame
is delivered.

Devices are camera indices (``0``), video files, image folders or stream URLs. cv2.VideoCapture
opens all but folders (read by :class:`ImageFolderCapture`, which behaves like a capture), so
the live path is tested without cameras. Video files and image folders are stamped with their
own media time (``CAP_PROP_POS_MSEC``, or frame / fps); in real-time mode they are replayed on a
clock at their frame rate, as a camera would deliver them, and ``loop=True`` starts them over at
their end (times go on increasing).

Latency: every frame carries the moment its images were handed over (the camera delivered them,
or the replay clock reached them); :meth:`CameraSource.estimate_done` records the time from that
moment to the tracker's estimate (p50/p99/max in :meth:`CameraSource.latency_report`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from types import TracebackType
from typing import Any

import cv2
import numpy as np

from cuetrack.errors import ConfigError, DataError
from cuetrack.geometry.rig import Rig
from cuetrack.interfaces import Frame
from cuetrack.io.live_config import CameraSourceConfig, camera_source_config

log = logging.getLogger(__name__)

#: Frame rate assumed when a capture reports none (many webcams report 0).
DEFAULT_FPS = 30.0
# Frames each camera may queue when nothing is dropped (realtime=False): bounded memory.
_QUEUE_FRAMES = 4
# Frames delivered but not yet estimated whose hand-over time is kept (bounded memory).
_MAX_PENDING_LATENCIES = 1000
# Suffixes of the images an image folder device is read from.
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm", ".webp")
# How often blocked threads look at the stop flag, in seconds.
_POLL_S = 0.05
# How long closing waits for each reader thread to finish its current grab.
_JOIN_S = 2.0

Device = int | str


@dataclass(frozen=True)
class _Grab:
    """One camera frame: ``image`` (H, W, 3) uint8 BGR, its capture time ``t`` in seconds and
    ``at``, the ``time.monotonic()`` at which the reader handed it over (for latency)."""

    image: np.ndarray
    t: float
    at: float = 0.0


class _End:
    """Marker: a camera's stream ended; ``reason`` says why, ``warn`` whether that is a fault."""

    def __init__(self, reason: str, warn: bool) -> None:
        self.reason = reason
        self.warn = warn


class _Channel:
    """Hand-over from one reader thread to the consumer: a FIFO of ``capacity`` frames.

    ``overwrite=True``: when full, the oldest frame not yet taken is dropped for the new one and
    counted in :attr:`dropped`. ``overwrite=False``: when full, the reader waits.
    """

    def __init__(self, overwrite: bool, capacity: int) -> None:
        self.overwrite = overwrite
        self.capacity = max(1, int(capacity))
        self.dropped = 0
        self._items: deque[_Grab] = deque()
        self._end: _End | None = None
        self._error: BaseException | None = None
        self._closed = False
        self._cond = threading.Condition()

    def put(self, item: _Grab) -> bool:
        """Hand over ``item``; False once the consumer has closed the channel."""
        with self._cond:
            if self._closed:
                return False
            if self.overwrite:
                while len(self._items) >= self.capacity:
                    self._items.popleft()
                    self.dropped += 1
            else:
                while len(self._items) >= self.capacity and not self._closed:
                    self._cond.wait(_POLL_S)
            if self._closed:
                return False
            self._items.append(item)
            self._cond.notify_all()
            return True

    def pending(self) -> int:
        """Frames handed over but not taken."""
        with self._cond:
            return len(self._items)

    def finish(self, end: _End) -> None:
        with self._cond:
            self._end = end
            self._cond.notify_all()

    def fail(self, error: BaseException) -> None:
        with self._cond:
            self._error = error
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def get(self, timeout: float) -> _Grab | _End | None:
        """The oldest frame, the stream's end, or None after ``timeout`` seconds of nothing.

        Raises the reader's error, if it had one.
        """
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                if self._error is not None:
                    raise self._error
                if self._items:
                    item = self._items.popleft()
                    self._cond.notify_all()
                    return item
                if self._end is not None:
                    return self._end
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(min(remaining, _POLL_S))


# ----------------------------------------------------------------------------------------------
# opening captures


def _is_file(device: Device) -> bool:
    """A video file or an image folder: frames with their own times, replayed on a clock."""
    return isinstance(device, str) and "://" not in device


def _describe(device: Device, position: int) -> str:
    what = f"camera index {device}" if isinstance(device, int) else str(device)
    return f"{what} (source.devices[{position}])"


class ImageFolderCapture:
    """An image folder read like a ``cv2.VideoCapture``: its images in name order at ``fps``.

    Only what the readers use: ``isOpened``, ``grab``, ``retrieve``, ``read``, ``get`` (frame
    size, fps, frame count, position in ms), ``set(CAP_PROP_POS_FRAMES, 0)`` and ``release``.
    An unreadable image is a failed ``retrieve`` (skipped, as a corrupt video frame is).
    """

    def __init__(self, folder: str | os.PathLike[str], fps: float) -> None:
        self.folder = Path(folder)
        self.files = sorted(
            p for p in self.folder.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES and p.is_file()
        )
        self.fps = float(fps)
        self.position = 0
        self._pending: Path | None = None
        first = cv2.imread(str(self.files[0]), cv2.IMREAD_COLOR) if self.files else None
        self.size = (first.shape[1], first.shape[0]) if first is not None else (0, 0)

    def isOpened(self) -> bool:  # noqa: N802 (cv2.VideoCapture's name)
        return bool(self.files) and self.size != (0, 0)

    def grab(self) -> bool:
        if self.position >= len(self.files):
            return False
        self._pending = self.files[self.position]
        self.position += 1
        return True

    def retrieve(self) -> tuple[bool, np.ndarray | None]:
        image = cv2.imread(str(self._pending), cv2.IMREAD_COLOR) if self._pending else None
        return image is not None, image

    def read(self) -> tuple[bool, np.ndarray | None]:
        return self.retrieve() if self.grab() else (False, None)

    def get(self, prop: int) -> float:
        values = {
            cv2.CAP_PROP_FRAME_WIDTH: self.size[0],
            cv2.CAP_PROP_FRAME_HEIGHT: self.size[1],
            cv2.CAP_PROP_FPS: self.fps,
            cv2.CAP_PROP_FRAME_COUNT: len(self.files),
            cv2.CAP_PROP_POS_MSEC: 1000.0 * (self.position - 1) / self.fps,
        }
        return float(values.get(prop, 0.0))

    def set(self, prop: int, value: float) -> bool:
        if prop != cv2.CAP_PROP_POS_FRAMES:
            return False
        self.position = int(value)
        return True

    def release(self) -> None:
        self._pending = None


@contextlib.contextmanager
def _quiet_opencv() -> Iterator[None]:
    """Silence OpenCV's own warnings while probing: our error says it in one line."""
    logging_api = cv2.utils.logging
    level = logging_api.getLogLevel()
    logging_api.setLogLevel(logging_api.LOG_LEVEL_ERROR)
    try:
        yield
    finally:
        logging_api.setLogLevel(level)


def normalise_device(device: Any) -> Device:
    """An int camera index, or a string (video file or URL); digit strings become indices."""
    if isinstance(device, bool):
        raise ConfigError(f"source.devices: {device!r} is neither a camera index nor a path")
    if isinstance(device, int):
        return device
    text = str(device).strip()
    if not text:
        raise ConfigError("source.devices: an empty device name")
    if text.isdigit() and not Path(text).exists():
        return int(text)
    return text


def open_capture(
    device: Device,
    position: int,
    width: int,
    height: int,
    fps: float | None = None,
    fourcc: str | None = None,
) -> cv2.VideoCapture:
    """Open one device and check that it delivers ``width`` x ``height`` images.

    Cameras and streams are asked for that size (and ``fps``, ``fourcc`` when given); a video
    file is taken as it is.

    Raises
    ------
    DataError
        The device does not open, a video file does not exist, or the image size differs from the
        calibration's; one line naming the device.
    """
    label = _describe(device, position)
    capture: Any
    if _is_file(device) and Path(str(device)).is_dir():
        capture = ImageFolderCapture(str(device), fps or DEFAULT_FPS)
        if not capture.isOpened():
            raise DataError(
                f"{label}: an image folder without readable images "
                f"({', '.join(_IMAGE_SUFFIXES[:3])}, ...)"
            )
        return _checked_size(capture, label, width, height)
    if _is_file(device) and not Path(str(device)).is_file():
        raise DataError(f"{label}: video file or image folder not found")
    with _quiet_opencv():
        capture = cv2.VideoCapture(device)
        if not capture.isOpened():
            capture.release()
            if isinstance(device, int):
                raise DataError(
                    f"{label} does not open: no such camera, or another program is using it"
                )
            raise DataError(f"{label}: cannot be opened as a video")
        if not _is_file(device):
            if fourcc:
                if len(fourcc) != 4:
                    capture.release()
                    raise ConfigError(f"source.fourcc: {fourcc!r} must be four characters")
                capture.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*fourcc))  # type: ignore[attr-defined]
            capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            if fps:
                capture.set(cv2.CAP_PROP_FPS, float(fps))
            # Drivers that honour it then hold no stale frames behind the one being grabbed.
            capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)
    return _checked_size(capture, label, width, height)


def _checked_size(capture: Any, label: str, width: int, height: int) -> Any:
    actual = (
        int(round(capture.get(cv2.CAP_PROP_FRAME_WIDTH))),
        int(round(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))),
    )
    if actual[0] > 0 and actual != (width, height):
        capture.release()
        raise DataError(
            f"{label}: delivers {actual[0]}x{actual[1]} images but the calibration says "
            f"{width}x{height}"
        )
    return capture


def _capture_fps(capture: cv2.VideoCapture) -> float | None:
    fps = float(capture.get(cv2.CAP_PROP_FPS))
    return fps if math.isfinite(fps) and 0 < fps < 1000 else None


# ----------------------------------------------------------------------------------------------
# one reader thread per camera


class _Reader(threading.Thread):
    """Grabs frames from one capture into one channel until stopped or the stream ends.

    With ``loop`` a file that ends starts over (``CAP_PROP_POS_FRAMES`` 0); its times go on from
    the last one plus a frame period.
    """

    def __init__(
        self,
        capture: Any,
        channel: _Channel,
        label: str,
        size: tuple[int, int],
        is_file: bool,
        paced: bool,
        start: float,
        fps: float,
        frame_timeout_s: float,
        stop: threading.Event,
        loop: bool = False,
    ) -> None:
        super().__init__(name=f"cuetrack-camera {label}", daemon=True)
        self.capture = capture
        self.channel = channel
        self.label = label
        self.size = size
        self.is_file = is_file
        self.paced = paced
        self.start_time = start
        self.fps = fps
        self.frame_timeout_s = frame_timeout_s
        self.stop = stop
        self.loop = loop
        self.grabbed = 0
        self._offset = 0.0  # media time at which the current pass of a looped file started
        self._in_pass = 0  # frames grabbed in the current pass

    def run(self) -> None:
        try:
            end = self._loop()
            if end is not None:
                self.channel.finish(end)
        except BaseException as exc:  # handed to the consumer, which raises it
            self.channel.fail(exc)
        finally:
            self.capture.release()

    def _loop(self) -> _End | None:
        last_good = time.monotonic()
        previous_t = -math.inf
        while not self.stop.is_set():
            if not self.capture.grab():
                if self.is_file and self.loop and self._in_pass > 0 and self._rewind(previous_t):
                    continue
                if self.is_file:
                    return _End(f"{self.label}: end of video after {self.grabbed} frames", False)
                # A camera can miss a frame; only a long silence ends the session.
                if time.monotonic() - last_good > self.frame_timeout_s:
                    return _End(
                        f"{self.label}: no frame for {self.frame_timeout_s:g} s "
                        f"(after {self.grabbed} frames); the live session ends",
                        True,
                    )
                self.stop.wait(_POLL_S / 5)
                continue
            grabbed_at = time.monotonic()
            last_good = grabbed_at
            self._in_pass += 1
            t = self._timestamp(grabbed_at, previous_t)
            ok, image = self.capture.retrieve()
            if not ok or image is None:
                continue  # a corrupt frame: the next one will do
            image = self._checked(image)
            if self.paced and not self._wait_until(self.start_time + t):
                return None
            previous_t = t
            # Handed over: a camera's frame when the driver gave it, a file's when its time came.
            at = time.monotonic() if self.is_file else grabbed_at
            if not self.channel.put(_Grab(image, t, at)):
                return None
            self.grabbed += 1
        return None

    def _rewind(self, previous_t: float) -> bool:
        """Start a looped file over; False if it cannot seek back."""
        if not self.capture.set(cv2.CAP_PROP_POS_FRAMES, 0):
            return False
        self._offset = previous_t + 1.0 / self.fps
        self._in_pass = 0
        return True

    def _timestamp(self, grabbed_at: float, previous_t: float) -> float:
        """Capture time in seconds since the session started."""
        if not self.is_file:
            return grabbed_at - self.start_time
        t = self._offset + float(self.capture.get(cv2.CAP_PROP_POS_MSEC)) / 1000.0
        if not (math.isfinite(t) and t > previous_t):  # a container without usable timestamps
            t = self._offset + (self._in_pass - 1) / self.fps
        return t

    def _checked(self, image: np.ndarray) -> np.ndarray:
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        elif image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        height, width = image.shape[:2]
        if (width, height) != self.size:
            raise DataError(
                f"{self.label}: frame {self.grabbed} is {width}x{height} but the calibration says "
                f"{self.size[0]}x{self.size[1]}"
            )
        return image

    def _wait_until(self, when: float) -> bool:
        """Sleep until the monotonic time ``when``; False if stopped meanwhile."""
        delay = when - time.monotonic()
        return not (delay > 0 and self.stop.wait(delay))


# ----------------------------------------------------------------------------------------------
# the source


class CameraSource:
    """Two or more live cameras (or video files / streams) as a :class:`~cuetrack.interfaces.Source`.

    Every device is opened and checked when the source is created (a device that does not open,
    a missing video file, an image size other than the calibration's: a one-line
    :class:`~cuetrack.errors.DataError`). Iterating starts one reader thread per camera and
    yields a :class:`~cuetrack.interfaces.Frame` (consecutive indices from 0) for each set of
    frames whose capture times lie within :attr:`max_skew_s`; a frame without such partners is
    skipped and counted in :attr:`unpaired_frames`. Iteration ends when a video file ends, a
    camera stops delivering (a logged warning) or the consumer stops; the threads are stopped
    and the captures released then, also on KeyboardInterrupt.

    Parameters
    ----------
    config : CameraSourceConfig
        The ``source=cameras`` settings (their defaults live there, nowhere else). Used here:
        ``devices`` (one per camera of ``rig``, in rig order: camera indices, video files, image
        folders or stream URLs; do not mix files or folders with cameras, their clocks differ),
        ``realtime``, ``buffer_s``, ``buffer_frames``, ``loop``, ``max_skew_s``, ``fps``,
        ``fourcc``, ``frame_timeout_s``, and ``calibration``, which only names where ``rig`` came from in
        :meth:`start_line` (``cameras`` is the rig's selection, made when it was loaded).
    rig : Rig
        The cameras' calibration; each device must deliver its camera's image size (cameras are
        asked for it).
    name : str, optional
        Default: the devices, e.g. ``cameras 0+1`` or ``left+right`` for video files.

    Attributes
    ----------
    rig : Rig
    name : str
    fps : float
        Nominal frame rate (the first capture's, else ``fps``, else 30).
    buffer_frames : int
        Real time: frames each camera may hold (``buffer_frames``, else ``buffer_s`` at ``fps``).
    timestamps_are_media_time : bool
        True for video files (times are the videos' own), False for cameras (seconds since
        iteration started, from ``time.monotonic`` at each grab).
    delivered_frames, dropped_frames, unpaired_frames : int
        Counts of the current (or last) iteration. ``dropped_frames``: grabbed but replaced by a
        newer frame before the consumer took it. ``unpaired_frames``: without a partner frame
        within ``max_skew_s``, or left over when another camera's stream ended.
    grabbed_frames : tuple of int
        Frames each camera grabbed and handed over: after a stream ended, every one of them was
        delivered, dropped or unpaired.
    latencies_s : list of float
        Per frame passed to :meth:`estimate_done`: seconds from the hand-over of its images (the
        earliest of its cameras') to the estimate.
    calibration : Path or None
        Where ``rig`` was read from (``config.calibration``), for the start line.
    """

    def __init__(self, config: CameraSourceConfig, rig: Rig, *, name: str | None = None) -> None:
        max_skew_s, fps, frame_timeout_s = config.max_skew_s, config.fps, config.frame_timeout_s
        buffer_frames, loop = config.buffer_frames, config.loop
        self.devices = tuple(normalise_device(d) for d in config.devices)
        if len(self.devices) < 2:
            raise ConfigError(f"source.devices: need at least 2 cameras, got {len(self.devices)}")
        if len(self.devices) != rig.n_cameras:
            raise ConfigError(
                f"source.devices: {len(self.devices)} devices but the calibration has "
                f"{rig.n_cameras} cameras (choose them with source.cameras=[...])"
            )
        files = [_is_file(d) for d in self.devices]
        if any(files) and not all(files):
            raise ConfigError(
                "source.devices: video files and cameras cannot be mixed (their clocks differ)"
            )
        if max_skew_s is not None and not (math.isfinite(max_skew_s) and max_skew_s >= 0):
            raise ConfigError(f"source.max_skew_s: must be >= 0, got {max_skew_s}")
        if not (math.isfinite(frame_timeout_s) and frame_timeout_s > 0):
            raise ConfigError(f"source.frame_timeout_s: must be positive, got {frame_timeout_s}")
        if fps is not None and not (math.isfinite(fps) and fps > 0):
            raise ConfigError(f"source.fps: must be positive, got {fps}")
        if buffer_frames is not None and (
            isinstance(buffer_frames, bool)
            or not isinstance(buffer_frames, int)
            or buffer_frames < 1
        ):
            raise ConfigError(
                f"source.buffer_frames: must be a whole number >= 1, got {buffer_frames!r}"
            )
        if not (math.isfinite(config.buffer_s) and config.buffer_s >= 0):
            raise ConfigError(f"source.buffer_s: must be >= 0 seconds, got {config.buffer_s}")
        if loop and not all(files):
            raise ConfigError("source.loop: only video files and image folders can loop")
        self.loop = bool(loop)
        self.calibration = Path(config.calibration) if config.calibration is not None else None
        self.rig = rig
        self.realtime = bool(config.realtime)
        self.timestamps_are_media_time = all(files)
        self.frame_timeout_s = float(frame_timeout_s)
        self._request = (fps, config.fourcc)
        self._labels = tuple(_describe(d, i) for i, d in enumerate(self.devices))
        self._captures: list[cv2.VideoCapture] | None = self._open_all()
        self.fps = _capture_fps(self._captures[0]) or (float(fps) if fps else DEFAULT_FPS)
        self.max_skew_s = float(max_skew_s) if max_skew_s is not None else 0.5 / self.fps
        self.buffer_frames = (
            int(buffer_frames)
            if buffer_frames is not None
            else max(1, math.ceil(float(config.buffer_s) * self.fps - 1e-9))
        )
        self.name = name or self._default_name()
        self.delivered_frames = 0
        self.dropped_frames = 0
        self.unpaired_frames = 0
        self.grabbed_frames: tuple[int, ...] = (0,) * len(self.devices)
        self.end_reason: str | None = None
        self.latencies_s: list[float] = []
        self._handed_over: dict[int, float] = {}  # frame index -> hand-over time, until estimated

    def _default_name(self) -> str:
        if self.timestamps_are_media_time:
            return "+".join(Path(str(d)).stem for d in self.devices)
        return "cameras " + "+".join(str(d) for d in self.devices)

    def _open_all(self) -> list[cv2.VideoCapture]:
        fps, fourcc = self._request
        captures: list[cv2.VideoCapture] = []
        try:
            for position, (device, camera) in enumerate(zip(self.devices, self.rig.cameras)):
                captures.append(
                    open_capture(device, position, camera.width, camera.height, fps, fourcc)
                )
        except BaseException:
            for capture in captures:
                capture.release()
            raise
        return captures

    def __repr__(self) -> str:
        return (
            f"CameraSource({list(self.devices)!r}, realtime={self.realtime}, fps={self.fps:g}, "
            f"max_skew_s={self.max_skew_s:g})"
        )

    def live_report(self) -> str:
        """One line: what the last iteration delivered, dropped and could not pair."""
        return (
            f"live: {self.delivered_frames} frames delivered; dropped {self.dropped_frames} "
            f"(came while tracking was busy); unpaired {self.unpaired_frames} "
            f"(no partner within {1000 * self.max_skew_s:.0f} ms)"
        )

    def estimate_done(self, index: int) -> None:
        """Record that the estimate of delivered frame ``index`` is ready (for the latency)."""
        handed_over = self._handed_over.pop(index, None)
        if handed_over is not None:
            self.latencies_s.append(time.monotonic() - handed_over)

    def latency_ms(self) -> dict[str, float]:
        """``{"p50", "p99", "max"}`` capture-to-estimate latency in ms (NaN without frames)."""
        if not self.latencies_s:
            return {"p50": math.nan, "p99": math.nan, "max": math.nan}
        ms = 1000.0 * np.asarray(self.latencies_s)
        p50, p99 = np.percentile(ms, [50, 99])
        return {"p50": float(p50), "p99": float(p99), "max": float(ms.max())}

    def latency_report(self) -> str:
        """One line: capture-to-estimate latency over the frames estimated."""
        if not self.latencies_s:
            return "latency: no frame estimated"
        ms = self.latency_ms()
        buffer = (
            f"buffer {self.buffer_frames} frames = {1000 * self.buffer_frames / self.fps:.0f} ms"
            if self.realtime
            else "realtime=false"
        )
        return (
            f"latency (capture to estimate): p50 {ms['p50']:.0f} ms, p99 {ms['p99']:.0f} ms, "
            f"max {ms['max']:.0f} ms over {len(self.latencies_s)} frames ({buffer})"
        )

    def live_summary(self) -> dict[str, Any]:
        """What the last iteration did, for the run folder's ``live.json``."""
        return {
            "calibration": None if self.calibration is None else str(self.calibration),
            "baseline_m": self.baseline_m(),
            "devices": [str(d) for d in self.devices],
            "fps": self.fps,
            "realtime": self.realtime,
            "buffer_frames": self.buffer_frames,
            "loop": self.loop,
            "delivered_frames": self.delivered_frames,
            "dropped_frames": self.dropped_frames,
            "unpaired_frames": self.unpaired_frames,
            "grabbed_frames": list(self.grabbed_frames),
            "latency_ms": self.latency_ms(),
            "estimated_frames": len(self.latencies_s),
            "end_reason": self.end_reason,
        }

    def baseline_m(self) -> float:
        """Distance between the centres of the first two cameras, metres."""
        return float(np.linalg.norm(self.rig.camera_centre(1) - self.rig.camera_centre(0)))

    def start_line(self) -> str:
        """The line printed when a live run starts: which calibration and which devices."""
        where = str(self.calibration) if self.calibration is not None else "(given in Python)"
        cameras = self.rig.cameras
        sizes = sorted({f"{c.width}x{c.height}" for c in cameras})
        mode = (
            f"real time, buffer {self.buffer_frames} frames ({self.buffer_frames / self.fps:.2f} s)"
            if self.realtime
            else "every frame (realtime=false)"
        )
        return (
            f"calibration {where}: {self.rig.n_cameras} cameras ({', '.join(sizes)}), baseline "
            f"{self.baseline_m():.3f} m; devices {', '.join(str(d) for d in self.devices)} at "
            f"{self.fps:g} fps, {mode}{', looped' if self.loop else ''}"
        )

    def first_frame(self) -> Frame:
        """One frame from every device, before the session starts (to warm a tracker up).

        Video files and image folders are read through captures of their own, so the session
        still starts at their first frame; cameras give their current frame.
        """
        fps, fourcc = self._request
        images = []
        for position, (device, camera) in enumerate(zip(self.devices, self.rig.cameras)):
            own = _is_file(device)
            if own:
                capture = open_capture(device, position, camera.width, camera.height, fps, fourcc)
            else:
                if self._captures is None:
                    self._captures = self._open_all()
                capture = self._captures[position]
            try:
                ok, image = capture.read()
            finally:
                if own:
                    capture.release()
            if not ok or image is None:
                raise DataError(f"{self._labels[position]}: delivers no frame")
            images.append(image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))
        return Frame(0, 0.0, tuple(images))

    def close(self) -> None:
        """Release captures opened but not used by an iteration. Idempotent."""
        if self._captures is not None:
            for capture in self._captures:
                capture.release()
            self._captures = None

    def __enter__(self) -> CameraSource:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def __iter__(self) -> Iterator[Frame]:
        captures = self._captures if self._captures is not None else self._open_all()
        self._captures = None  # the readers own (and release) them now
        self.delivered_frames = self.dropped_frames = self.unpaired_frames = 0
        self.end_reason = None
        self.latencies_s = []
        self._handed_over = {}
        stop = threading.Event()
        capacity = self.buffer_frames if self.realtime else _QUEUE_FRAMES
        channels = [_Channel(self.realtime, capacity) for _ in captures]
        start = time.monotonic()
        readers = [
            _Reader(
                capture,
                channel,
                label,
                (camera.width, camera.height),
                is_file=self.timestamps_are_media_time,
                paced=self.realtime and self.timestamps_are_media_time,
                start=start,
                fps=self.fps,
                frame_timeout_s=self.frame_timeout_s,
                stop=stop,
                loop=self.loop,
            )
            for capture, channel, label, camera in zip(
                captures, channels, self._labels, self.rig.cameras
            )
        ]
        started: list[_Reader] = []
        try:
            for reader in readers:
                reader.start()
                started.append(reader)
            yield from self._pairs(channels)
        finally:
            stop.set()
            for channel in channels:
                channel.close()
            for reader in started:
                reader.join(_JOIN_S)
            for reader in readers[len(started) :]:
                reader.capture.release()
            self.dropped_frames = sum(channel.dropped for channel in channels)
            self.grabbed_frames = tuple(reader.grabbed for reader in readers)
            if self.end_reason is not None:  # a stream ended: the others' last frames lack partners
                self.unpaired_frames += sum(channel.pending() for channel in channels)

    def _pairs(self, channels: list[_Channel]) -> Iterator[Frame]:
        """Pair the channels' frames by capture time (the consumer's side)."""
        heads: list[_Grab | None] = [None] * len(channels)
        # Waiting for a camera covers its frame period as well as its silence.
        timeout = self.frame_timeout_s + 2.0 / self.fps
        while True:
            for c, channel in enumerate(channels):
                if heads[c] is not None:
                    continue
                item = channel.get(timeout)
                if item is None or isinstance(item, _End):
                    if item is None:
                        item = _End(f"{self._labels[c]}: no frame for {timeout:.1f} s", True)
                    self._end(item.reason, item.warn)
                    self.unpaired_frames += sum(h is not None for h in heads)
                    return
                heads[c] = item
            grabs = [h for h in heads if h is not None]
            times = np.array([g.t for g in grabs])
            if times.max() - times.min() <= self.max_skew_s:
                heads = [None] * len(channels)
                self._handed_over[self.delivered_frames] = min(g.at for g in grabs)
                if len(self._handed_over) > _MAX_PENDING_LATENCIES:  # nobody calls estimate_done
                    self._handed_over.pop(next(iter(self._handed_over)))
                self.delivered_frames += 1
                # Running totals, so a consumer can show them while the session goes on.
                self.dropped_frames = sum(channel.dropped for channel in channels)
                yield Frame(
                    self.delivered_frames - 1,
                    float(times.mean()),
                    tuple(g.image for g in grabs),
                )
            else:
                # The oldest frame cannot pair with anything later: give it up.
                heads[int(np.argmin(times))] = None
                self.unpaired_frames += 1

    def _end(self, reason: str, warn: bool) -> None:
        self.end_reason = reason
        (log.warning if warn else log.info)("%s", reason)


# ----------------------------------------------------------------------------------------------
# from the config group ``source=cameras``


def _calibration_path(value: Any, resolve: Callable[[str], Path]) -> Path:
    if value is None:
        # Never guessed (a calibration.yml left in the current folder is often another rig's).
        raise ConfigError(
            "source.calibration is required for live cameras: pass source.calibration=PATH "
            "(the calibration.yml written by cuetrack-calibrate, or caliscope's camera_array.toml)"
        )
    path = resolve(str(value))
    if not path.exists():
        raise ConfigError(f"source.calibration: '{path}' not found")
    return path


def open_camera_source(
    params: Any,
    load_rig: Callable[[Path, list[int] | None], Rig],
    resolve: Callable[[str], Path] = lambda p: Path(p).resolve(),
) -> CameraSource:
    """A :class:`CameraSource` from the ``source=cameras`` config (:class:`CameraSourceConfig`,
    or the composed ``cfg.source`` node of that schema).

    ``load_rig(path, cameras)`` reads the calibration (:func:`cuetrack.config.rigs.load_rig`:
    any registered calibration loader). ``resolve`` turns the user's relative paths
    (calibration, video files, image folders) into absolute ones, e.g. relative to the
    directory the command started in.
    """
    calibration = _calibration_path(params.calibration, resolve)
    config = camera_source_config(params)
    rig = load_rig(calibration, None if config.cameras is None else list(config.cameras))
    devices = [normalise_device(d) for d in config.devices]
    devices = [str(resolve(str(d))) if _is_file(d) else d for d in devices]
    return CameraSource(replace(config, devices=devices, calibration=str(calibration)), rig)
