"""Limits checked before the work: an image's size from its header, a model file's expanded size.

A small file can decode into a huge array (a 1.1 MB PNG of 20000x20000 pixels is 1.2 GB of
BGR; a 1.1 MB ``.npz`` can expand to 1.26 GB). These checks read a few bytes (the PNG ``IHDR``
chunk, the JPEG ``SOFn`` segment, the zip directory) and refuse before anything is decoded.
"""

from __future__ import annotations

import os
import struct
import zipfile
from pathlib import Path

from cuetrack.errors import DataError

#: Largest image decoded from a file that has no calibrated size to compare with (8192 x 8192).
MAX_IMAGE_PIXELS = 8192 * 8192
#: Largest expanded size of a model archive (the biggest skin model, 180 x 256 float64, is 0.4 MB).
MAX_MODEL_BYTES = 16 * 2**20

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# JPEG start-of-frame markers (baseline, progressive, lossless, ...); C4, C8 and CC are others.
_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
# How far into a JPEG to look for its SOF (EXIF thumbnails and ICC profiles come first).
_JPEG_SCAN_BYTES = 1 << 20


def image_size_from_header(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """``(width, height)`` of a PNG or JPEG file from its header; None for other formats or a
    header that cannot be parsed (the decoder then has its say)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(32)
            if head.startswith(_PNG_SIGNATURE) and head[12:16] == b"IHDR":
                width, height = struct.unpack(">II", head[16:24])
                return int(width), int(height)
            if head.startswith(b"\xff\xd8"):
                handle.seek(0)
                return _jpeg_size(handle.read(_JPEG_SCAN_BYTES))
    except OSError:
        return None
    return None


def _jpeg_size(data: bytes) -> tuple[int, int] | None:
    position = 2
    while position + 9 <= len(data):
        if data[position] != 0xFF:
            return None
        marker = data[position + 1]
        if marker == 0xFF:  # fill byte
            position += 1
            continue
        if marker in (0x01, *range(0xD0, 0xD8)):  # markers without a length
            position += 2
            continue
        (length,) = struct.unpack(">H", data[position + 2 : position + 4])
        if marker in _JPEG_SOF:
            height, width = struct.unpack(">HH", data[position + 5 : position + 9])
            return int(width), int(height)
        if marker == 0xDA:  # start of scan before any SOF: malformed
            return None
        position += 2 + length
    return None


def check_image_pixels(
    path: str | os.PathLike[str], max_pixels: int = MAX_IMAGE_PIXELS
) -> tuple[int, int] | None:
    """DataError if the header of ``path`` announces more than ``max_pixels``; returns the
    header's ``(width, height)`` (None when the format is not parsed here)."""
    size = image_size_from_header(path)
    if size is not None and size[0] * size[1] > max_pixels:
        raise DataError(
            f"image header says {size[0]}x{size[1]} pixels, more than the limit of "
            f"{max_pixels / 1e6:.0f} megapixels; not decoded",
            path=path,
        )
    return size


def check_archive_size(path: str | os.PathLike[str], max_bytes: int = MAX_MODEL_BYTES) -> None:
    """DataError if the zip archive (``.npz``) at ``path`` is, or expands to, more than
    ``max_bytes``; read from the zip directory, nothing is decompressed."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise DataError(f"cannot be read: {exc.strerror}", path=path) from None
    if size > max_bytes:
        raise DataError(
            f"is {size / 2**20:.1f} MiB, more than a model can be ({max_bytes / 2**20:.0f} MiB); "
            f"not loaded",
            path=path,
        )
    try:
        with zipfile.ZipFile(path) as archive:
            expanded = sum(info.file_size for info in archive.infolist())
    except (zipfile.BadZipFile, OSError, EOFError, ValueError):
        return  # not a zip: the loader reports what it is
    if expanded > max_bytes:
        raise DataError(
            f"expands to {expanded / 2**20:.0f} MiB, more than a model can be "
            f"({max_bytes / 2**20:.0f} MiB); not loaded",
            path=path,
        )
