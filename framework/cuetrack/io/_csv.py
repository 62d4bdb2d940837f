"""Small CSV helpers shared by the readers: header checks and cell parsing with line numbers.

Every problem is a one-line :class:`~cuetrack.errors.DataError` naming the file, the line (1-based,
the header is line 1) and the column, so a user can open the file at the right place.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from cuetrack.errors import DataError


def read_table(
    path: str | os.PathLike[str], required: Iterable[str]
) -> tuple[list[str], list[tuple[int, dict[str, str]]]]:
    """Read a CSV file with a header row.

    Parameters
    ----------
    path : path-like
    required : iterable of str
        Columns the header must contain (any order; further columns are allowed).

    Returns
    -------
    header : list of str
        Column names as written (stripped).
    rows : list of (line number, {column: stripped cell})
        Blank lines are skipped.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError("file not found" if not path.exists() else "is not a file", path=path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as handle:
            lines = list(_numbered_rows(csv.reader(handle)))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"cannot be read as CSV text: {exc}", path=path) from None
    if not lines:
        raise DataError("is empty (expected a header row)", path=path)
    header_line, header_cells = lines[0]
    header = [cell.strip() for cell in header_cells]
    missing = [name for name in required if name not in header]
    if missing:
        raise DataError(
            f"header {','.join(header)!r} lacks column(s) {', '.join(missing)}", path=path
        )
    duplicated = sorted({name for name in header if header.count(name) > 1})
    if duplicated:
        raise DataError(f"header repeats column(s) {', '.join(duplicated)}", path=path)
    rows = []
    for line, cells in lines[1:]:
        if len(cells) != len(header):
            raise DataError(
                f"line {line}: {len(cells)} cells, but the header has {len(header)} columns",
                path=path,
            )
        rows.append((line, {name: cell.strip() for name, cell in zip(header, cells)}))
    return header, rows


def _numbered_rows(reader: Iterator[list[str]]) -> Iterator[tuple[int, list[str]]]:
    for cells in reader:
        if not cells or all(not cell.strip() for cell in cells):
            continue  # blank line
        yield reader.line_num, cells  # type: ignore[attr-defined]


#: Integer cells are frame indices, stored as int64.
_INT64_MAX = 2**63 - 1


def parse_int(cell: str, path: Path, line: int, column: str) -> int:
    """An integer cell (``12``; ``12.0`` is accepted as other tools write floats) that fits int64."""
    try:
        value: int | None = int(cell)
    except ValueError:
        value = None
    if value is None:
        try:
            number = float(cell)
        except ValueError:
            number = math.nan
        if math.isfinite(number) and number == int(number):
            value = int(number)
    if value is None:
        raise DataError(
            f"line {line}: column '{column}' must be an integer, got {cell!r}", path=path
        )
    if abs(value) > _INT64_MAX:
        raise DataError(f"line {line}: column '{column}' is out of range, got {cell!r}", path=path)
    return value


def parse_float(
    cell: str, path: Path, line: int, column: str, *, allow_missing: bool = False
) -> float:
    """A finite number; with ``allow_missing`` an empty cell or ``nan`` gives NaN."""
    if cell == "" and allow_missing:
        return math.nan
    try:
        value = float(cell)
    except ValueError:
        raise DataError(
            f"line {line}: column '{column}' must be a number, got {cell!r}", path=path
        ) from None
    if math.isnan(value) and allow_missing:
        return value
    if not math.isfinite(value):
        raise DataError(f"line {line}: column '{column}' is {cell!r} (must be finite)", path=path)
    return value


def format_number(value: float) -> str:
    """Shortest text that reads back to the same float; ``nan`` for NaN."""
    value = float(value)
    return "nan" if math.isnan(value) else repr(value)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (never half-written).

    Kept for the callers that import it from here; see :mod:`cuetrack.io.atomic`.
    """
    from cuetrack.io.atomic import atomic_write_text as write

    write(path, text)
