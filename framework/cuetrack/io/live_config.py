"""The structured schemas of ``cuetrack-track``'s config group ``source`` (checked at compose time).

``conf/source/sequence.yaml`` and ``conf/source/cameras.yaml`` extend ``schema/source/sequence``
and ``schema/source/cameras``, so ``source=cameras`` picks the live option and
``source.devices=[0,1]`` sets one of its typed fields::

    cuetrack-track source=cameras source.devices=[0,1] source.calibration=calibration.yml
    cuetrack-track source=cameras 'source.devices=[left.avi,right.avi]' source.calibration=c.yml
    cuetrack-track source=cameras 'source.devices=[left/,right/]' source.fps=15 source.loop=true \\
        source.calibration=calibration.yml

No heavy imports here: this module is imported whenever the schemas are stored.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Optional

from hydra.core.config_store import ConfigStore


@dataclass
class SequenceSourceConfig:
    """``source=sequence`` (the default): the folder ``sequence=PATH``, else the built-in scene.

    Attributes
    ----------
    kind : str
        `sequence`: read `sequence=PATH`, else render the built-in scene.
    """

    kind: str = "sequence"


@dataclass
class CameraSourceConfig:
    """``source=cameras``: live capture with ``cv2.VideoCapture``.

    Attributes
    ----------
    kind : str
        ``cameras``.
    devices : list of int or str
        One entry per camera, in rig order (left first): an int is a camera index (``0`` opens
        ``/dev/video0`` on Linux), a string a video file or an image folder (relative to the
        directory the command started in; images in name order) or a stream URL
        (``rtsp://...``). Files and folders stand in for cameras: in real time they are replayed
        at their frame rate through the same reader code as cameras.
    calibration : str
        Required: the rig, ``calibration.yml`` (OpenCV YAML) or caliscope's
        ``camera_array.toml`` (any registered calibration loader). Never guessed: a run without
        it is a one-line error.
    cameras : list of int or None
        Which cameras of the calibration the devices are (calibration ids, in device order);
        None: all of them, and there must be as many as devices.
    realtime : bool
        True: never fall behind the cameras by more than the buffer; a frame the tracker
        had no time for is dropped (and counted). Video files and image folders are replayed on
        a clock at their frame rate. False: deliver every frame, however slow the tracker (files:
        as fast as it goes).
    buffer_s : float
        Real time: how long a stretch of frames each camera may hold while the tracker is busy
        before the oldest is dropped, seconds (``ceil(buffer_s * fps)`` frames, at least 1). It
        absorbs a slow step now and then (a face search that (re)starts the track costs several
        frame periods) at the cost of up to this much latency until the tracker has caught up.
        In seconds, not frames, because those slow steps take a time, whatever the frame rate.
    buffer_frames : int or None
        The same in frames, instead of ``buffer_s``; 1: always the newest frame (lowest latency,
        but any slow step loses frames).
    loop : bool
        Video files and image folders start over at their end (stop with Ctrl-C or
        ``max_frames``).
    max_skew_s : float or None
        Largest capture-time difference of two frames paired into one time step; None: half the
        frame period.
    fps : float or None
        Frame rate to request from the cameras (None: the driver's default), and the frame rate
        of image folders (None: 30).
    fourcc : str or None
        Pixel format to request, e.g. ``MJPG`` (many USB cameras reach their full frame rate
        only with it).
    frame_timeout_s : float
        A camera that delivers no frame for this long ends the live session (with a warning).
    """

    kind: str = "cameras"
    devices: list[Any] = field(default_factory=lambda: [0, 1])
    calibration: Optional[str] = None
    cameras: Optional[list[int]] = None
    realtime: bool = True
    buffer_s: float = 1.0
    buffer_frames: Optional[int] = None
    loop: bool = False
    max_skew_s: Optional[float] = None
    fps: Optional[float] = None
    fourcc: Optional[str] = None
    frame_timeout_s: float = 5.0


def camera_source_config(params: Any) -> CameraSourceConfig:
    """``params`` (a :class:`CameraSourceConfig`, or the composed ``cfg.source`` node of its
    schema, or any object with its fields) as a :class:`CameraSourceConfig`; lists become plain
    lists. A field ``params`` lacks keeps its default."""
    if isinstance(params, CameraSourceConfig):
        return params
    values = {}
    for f in fields(CameraSourceConfig):
        try:
            value = params[f.name] if hasattr(params, "keys") else getattr(params, f.name)
        except (KeyError, AttributeError):
            continue
        if value is not None and not isinstance(value, (str, int, float, bool)):
            value = list(value)  # a ListConfig
        values[f.name] = value
    return CameraSourceConfig(**values)


def store_source_schemas(cs: ConfigStore | None = None) -> None:
    """Store ``schema/source/sequence`` and ``schema/source/cameras`` (idempotent)."""
    cs = cs or ConfigStore.instance()
    cs.store(group="schema/source", name="sequence", node=SequenceSourceConfig)
    cs.store(group="schema/source", name="cameras", node=CameraSourceConfig)
