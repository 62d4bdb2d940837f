"""The structured schemas of ``cuetrack-track``'s config group ``source`` (checked at compose time).

``conf/source/sequence.yaml`` and ``conf/source/cameras.yaml`` extend ``schema/source/sequence``
and ``schema/source/cameras``, so ``source=cameras`` picks the live option and
``source.devices=[0,1]`` sets one of its typed fields::

    cuetrack-track source=cameras source.devices=[0,1] source.calibration=calibration.yml
    cuetrack-track source=cameras 'source.devices=[left.avi,right.avi]' source.realtime=false

No heavy imports here: this module is imported whenever the schemas are stored.
"""

from __future__ import annotations

from dataclasses import dataclass, field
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
        ``/dev/video0`` on Linux), a string a video file (relative to the directory the command
        started in) or a stream URL (``rtsp://...``). Video files go through the same capture
        code as cameras, which is how the live path is tested.
    calibration : str or None
        The rig: ``calibration.yml`` (OpenCV YAML) or caliscope's ``camera_array.toml`` (any
        registered calibration loader). None: ``calibration.yml`` in the directory the command
        started in.
    cameras : list of int or None
        Which cameras of the calibration the devices are (calibration ids, in device order);
        None: all of them, and there must be as many as devices.
    realtime : bool
        True: never fall behind the cameras; a frame the tracker had no time for is dropped (and
        counted). With video files this replays them on a clock at their frame rate. False:
        deliver every frame, however slow the tracker (video files: as fast as it goes).
    max_skew_s : float or None
        Largest capture-time difference of two frames paired into one time step; None: half the
        frame period.
    fps : float or None
        Frame rate to request from the cameras (None: the driver's default).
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
    max_skew_s: Optional[float] = None
    fps: Optional[float] = None
    fourcc: Optional[str] = None
    frame_timeout_s: float = 5.0


def store_source_schemas(cs: ConfigStore | None = None) -> None:
    """Store ``schema/source/sequence`` and ``schema/source/cameras`` (idempotent)."""
    cs = cs or ConfigStore.instance()
    cs.store(group="schema/source", name="sequence", node=SequenceSourceConfig)
    cs.store(group="schema/source", name="cameras", node=CameraSourceConfig)
