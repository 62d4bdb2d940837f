"""The structured schema of ``cuetrack-calibrate``'s config (checked by Hydra at compose time),
and the board checks that every calibration path shares."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from cuetrack.errors import ConfigError

#: Largest plausible board square, metres: a bigger one is almost always millimetres given as
#: metres (``board.square=25`` for 25 mm), which would scale every baseline by 1000.
MAX_SQUARE_M = 0.5

BOARD_KINDS = ("chessboard", "charuco")


def check_square_size(square: object, key: str = "board.square") -> float:
    """The board square side in metres, or a one-line :class:`ConfigError` naming ``key``.

    Every board (chessboard, ChArUco, a caliscope ``charuco.toml``) goes through this one check,
    so the same mistake gets the same message whichever path reads it.

    Raises
    ------
    ConfigError
        Not a positive finite number, or over :data:`MAX_SQUARE_M` (likely millimetres).
    """
    if isinstance(square, bool) or not isinstance(square, numbers.Real):
        raise ConfigError(f"{key} must be a positive size in metres, got {square!r}")
    value = float(square)
    if not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{key} must be a positive size in metres, got {square!r}")
    if value > MAX_SQUARE_M:
        raise ConfigError(
            f"{key} = {value:g} m is over {MAX_SQUARE_M:g} m for one square: is it in millimetres? "
            f"give metres ({key}={value / 1000:g} for {value:g} mm)"
        )
    return value


@dataclass
class BoardConfig:
    """The calibration board.

    Attributes
    ----------
    kind : str
        ``chessboard`` (OpenCV's plain pattern) or ``charuco`` (a chessboard with ArUco markers in
        its white squares, as caliscope uses; partly hidden boards still count).
    columns, rows : int
        Inner corners per board row and column for a chessboard (9 x 6 for OpenCV's sample),
        squares across and down for ChArUco (caliscope's ``columns``, ``rows``).
    square : float
        Side of one square in metres; sets the unit of the baseline ``T``.
    marker : float or None
        ChArUco: side of one marker in metres; None: 0.75 of ``square`` (caliscope's default).
    dictionary : str
        ChArUco: the predefined ArUco dictionary, e.g. ``DICT_4X4_1000``.
    inverted : bool
        ChArUco: printed with black and white swapped (images are inverted before detection).
    file : str or None
        ChArUco: caliscope's ``charuco.toml`` (or its session folder); sets ``kind=charuco`` and
        every other board key, which must then be left out.
    """

    kind: str = "chessboard"
    columns: int = MISSING
    rows: int = MISSING
    square: float = MISSING
    marker: Optional[float] = None
    dictionary: str = "DICT_4X4_50"
    inverted: bool = False
    file: Optional[str] = None


#: The former name, when only chessboards were known.
ChessboardConfig = BoardConfig


@dataclass
class CalibrateConfig:
    """``cuetrack-calibrate``.

    Attributes
    ----------
    left, right : str
        Glob patterns of image files (paired by position in sorted order), or video files (paired
        frame by frame). Relative paths are relative to the directory the command started in.
    inputs : list of str or None
        ChArUco, instead of ``left``/``right``: one video or glob per camera (two or more, camera
        0 first), calibrated jointly (every camera's pose and every board pose fitted together);
        the calibration written holds every camera.
    board : BoardConfig
    output : str
        The calibration.yml to write (formats.md).
    every : int
        Use every k-th pair (sampling videos); 1 uses all.
    intrinsics : str or None
        A calibration (calibration.yml, caliscope camera_array.toml) whose cameras' intrinsics
        are held fixed: only ``R``, ``T`` are estimated (the intrinsics estimated from the views
        are reported beside them). None: estimate the intrinsics from the views.
    intrinsics_cameras : list of int or None
        Which cameras of ``intrinsics`` are left and right (its camera ids), or with ``inputs``
        which camera each input is; None: it must hold exactly as many cameras.
    min_corners : int
        ChArUco: a view counts when at least this many corners are found (in both images for the
        stereo fit); OpenCV's pose estimation needs 6.
    overwrite : bool
        Allow replacing an existing ``output``.
    """

    left: str = MISSING
    right: str = MISSING
    inputs: Optional[list[str]] = None
    board: BoardConfig = field(default_factory=BoardConfig)
    output: str = MISSING
    every: int = 1
    intrinsics: Optional[str] = None
    intrinsics_cameras: Optional[list[int]] = None
    min_corners: int = 6
    overwrite: bool = False


def store_calibrate_schema() -> None:
    """Store :class:`CalibrateConfig` as ``schema/calibrate`` (idempotent)."""
    ConfigStore.instance().store(group="schema", name="calibrate", node=CalibrateConfig)
