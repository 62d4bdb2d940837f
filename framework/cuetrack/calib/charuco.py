"""ChArUco board corners: board description, caliscope's ``charuco.toml``, detection.

A ChArUco board is a chessboard whose white squares carry ArUco markers, so every inner corner
has an id and a partly hidden board still gives identified corners (caliscope's calibration
boards). Detection uses ``cv2.aruco.CharucoDetector`` (OpenCV >= 4.7), which finds the markers,
interpolates the chessboard corners between them and refines those to sub-pixel accuracy.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cuetrack.calib.config import check_square_size
from cuetrack.calib.stereo_inputs import to_grey
from cuetrack.errors import ConfigError, DataError

CM_PER_INCH = 2.54


def aruco_dictionary_id(name: str) -> int:
    """The OpenCV id of a predefined ArUco dictionary such as ``"DICT_4X4_1000"``.

    Raises
    ------
    DataError
        An unknown name (the message lists the known ones).
    """
    known = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_") and n.isupper())
    if name not in known:
        raise DataError(f"unknown ArUco dictionary '{name}'; known: {', '.join(known)}")
    return int(getattr(cv2.aruco, name))


@dataclass(frozen=True)
class CharucoBoardSpec:
    """A ChArUco board.

    Attributes
    ----------
    columns, rows : int
        Squares across and down (caliscope's ``columns``, ``rows``); the board has
        ``(columns - 1) * (rows - 1)`` inner corners, ids ``0 ..`` row by row.
    square : float
        Side of one square, metres.
    marker : float
        Side of one ArUco marker, metres (< ``square``).
    dictionary : str
        Predefined ArUco dictionary name, e.g. ``"DICT_4X4_1000"``.
    inverted : bool
        Printed with black and white swapped: images are inverted before detection.
    legacy_pattern : bool
        OpenCV < 4.6 marker layout (matters only for an even number of rows).
    """

    columns: int
    rows: int
    square: float
    marker: float
    dictionary: str = "DICT_4X4_50"
    inverted: bool = False
    legacy_pattern: bool = False

    def __post_init__(self) -> None:
        for key in ("columns", "rows"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise DataError(f"ChArUco board {key} must be a whole number >= 2, got {value!r}")
        for key in ("square", "marker"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise DataError(f"ChArUco board {key} must be a positive length, got {value!r}")
        try:  # the same sanity check as every board: a square over 0.5 m is millimetres
            check_square_size(self.square, "ChArUco board square")
        except ConfigError as exc:
            raise DataError(str(exc)) from None
        if self.marker >= self.square:
            raise DataError(
                f"ChArUco marker ({self.marker:g} m) must be smaller than the square "
                f"({self.square:g} m)"
            )
        aruco_dictionary_id(self.dictionary)

    @classmethod
    def from_caliscope(cls, path: str | os.PathLike[str]) -> CharucoBoardSpec:
        """Read caliscope's ``charuco.toml`` (a file, or a session folder holding one).

        Keys: ``columns``, ``rows``, ``dictionary``, ``aruco_scale`` (marker / square),
        ``inverted``, and the square size: ``square_size_override_cm`` when set, else the
        largest square that fits ``board_width`` x ``board_height`` in ``units``
        (``"inch"`` or ``"cm"``), as caliscope computes it.
        """
        path = Path(path)
        if path.is_dir():
            path = path / "charuco.toml"
        try:
            table = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise DataError("ChArUco board file not found", path=path) from None
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise DataError(f"cannot be read as TOML: {exc}", path=path) from None
        return cls.from_caliscope_table(table, path)

    @classmethod
    def from_caliscope_table(
        cls, table: Mapping[str, Any], path: object = None
    ) -> CharucoBoardSpec:
        """:meth:`from_caliscope` on an already parsed table; ``path`` only names errors."""

        def get(key: str, kind: type | tuple[type, ...], default: Any = None) -> Any:
            if key not in table:
                if default is None:
                    raise DataError(f"missing key '{key}'", path=path)
                return default
            value = table[key]
            if isinstance(value, bool) and kind is not bool:
                raise DataError(f"key '{key}' must be a number, got {value!r}", path=path)
            if not isinstance(value, kind):
                raise DataError(f"key '{key}' has the wrong type: {value!r}", path=path)
            return value

        columns, rows = get("columns", int), get("rows", int)
        override = table.get("square_size_override_cm")
        if override is not None and not (isinstance(override, bool) or override == 0):
            square_cm = get("square_size_override_cm", (int, float))
        else:
            units = get("units", str, "inch")
            if units not in ("inch", "cm"):
                raise DataError(f"key 'units' must be 'inch' or 'cm', got '{units}'", path=path)
            scale = CM_PER_INCH if units == "inch" else 1.0
            width = get("board_width", (int, float)) * scale
            height = get("board_height", (int, float)) * scale
            square_cm = min(width / columns, height / rows) if columns and rows else 0
        aruco_scale = get("aruco_scale", (int, float), 0.75)
        try:
            return cls(
                columns=columns,
                rows=rows,
                square=float(square_cm) / 100.0,
                marker=float(square_cm) * float(aruco_scale) / 100.0,
                dictionary=get("dictionary", str, "DICT_4X4_50"),
                inverted=bool(get("inverted", bool, False)),
            )
        except DataError as exc:
            raise DataError(str(exc), path=path) from None

    @property
    def n_corners(self) -> int:
        """Number of inner (chessboard) corners."""
        return (self.columns - 1) * (self.rows - 1)

    def board(self) -> cv2.aruco.CharucoBoard:
        """The OpenCV board object."""
        dictionary = cv2.aruco.getPredefinedDictionary(aruco_dictionary_id(self.dictionary))
        board = cv2.aruco.CharucoBoard(
            (self.columns, self.rows), self.square, self.marker, dictionary
        )  # fmt: skip
        board.setLegacyPattern(self.legacy_pattern)
        return board

    def corner_positions(self) -> np.ndarray:
        """``(n_corners, 3) float64`` inner-corner positions on the board (z = 0), metres, by id."""
        return np.asarray(self.board().getChessboardCorners(), dtype=np.float64).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class CharucoCorners:
    """The corners found in one image.

    Attributes
    ----------
    ids : (K,) int64
        Corner ids, increasing.
    pixels : (K, 2) float64
        Their sub-pixel image positions (OpenCV convention: pixel centres at integers).
    """

    ids: np.ndarray
    pixels: np.ndarray

    def __len__(self) -> int:
        return int(self.ids.size)


class CharucoCornerDetector:
    """Find ChArUco corners in images of one board.

    Parameters
    ----------
    spec : CharucoBoardSpec
    """

    def __init__(self, spec: CharucoBoardSpec) -> None:
        self.spec = spec
        self._board = spec.board()  # the detector keeps a reference; keep ours alive too
        self._detector = cv2.aruco.CharucoDetector(self._board)

    def detect(self, image: np.ndarray) -> CharucoCorners:
        """Corners in one image.

        Parameters
        ----------
        image : (H, W) or (H, W, 3) uint8
            Grey or BGR frame, as it comes from the camera (inverted boards are handled here).

        Returns
        -------
        CharucoCorners
            Possibly empty.
        """
        grey = to_grey(image)
        if self.spec.inverted:
            grey = cv2.bitwise_not(grey)
        corners, ids, _, _ = self._detector.detectBoard(grey)
        if ids is None or len(ids) == 0:
            return CharucoCorners(np.zeros(0, np.int64), np.zeros((0, 2)))
        ids = np.asarray(ids, dtype=np.int64).ravel()
        pixels = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
        order = np.argsort(ids)
        return CharucoCorners(ids[order], pixels[order])

    def detect_mirrored(self, image: np.ndarray) -> CharucoCorners:
        """Corners in the image flipped left-right (``cv2.flip(image, 1)``), in the flipped
        image's pixel coordinates.

        A board whose markers are found only here is seen mirrored: from behind (a transparent
        or double-sided board; the un-mirrored pixels ``W - 1 - u`` then fit the camera as it
        is) or by a camera whose images are mirrored (the flipped image fits a camera).
        """
        return self.detect(cv2.flip(np.ascontiguousarray(image), 1))

    def corner_table(self, detections: Sequence[CharucoCorners]) -> np.ndarray:
        """Stack detections into ``(len(detections), n_corners, 2) float64``, NaN where unseen.

        With one detection per camera this is the ``(C, N, 2)`` pixel array that
        :func:`cuetrack.geometry.triangulation.triangulate_rays` takes.
        """
        table = np.full((len(detections), self.spec.n_corners, 2), np.nan)
        for row, found in zip(table, detections):
            row[found.ids] = found.pixels
        return table
