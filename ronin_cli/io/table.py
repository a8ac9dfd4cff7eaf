"""Reading numeric CSV tables with errors a user can act on."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from ronin_cli.errors import RoninError


def header_name(cell: str) -> str:
    """A header cell as the readers match it: without surrounding spaces, quotes or a byte-order
    mark, lower case (``"TIME_S"`` and ``time_s`` name the same column)."""
    return str(cell).strip().lstrip("\ufeff").strip().strip('"').strip("'").strip().lower()


def require_file(path: str) -> None:
    """Raise unless ``path`` is an existing, non-empty file."""
    if not os.path.exists(path):
        raise RoninError("file not found", path=path, hint="Check the path")
    if os.path.isdir(path):
        raise RoninError("is a folder, expected a file", path=path)
    if os.path.getsize(path) == 0:
        raise RoninError("file is empty", path=path, hint="The logger may have crashed before writing")


def read_numeric_csv(path: str, *, header: bool, min_rows: int = 2,
                     notes: list[str] | None = None) -> tuple[list[str], np.ndarray]:
    """Read a comma-separated table of numbers.

    Returns the column names (from the header row through :func:`header_name`, or ``col0..`` without one) and a (N, C)
    float64 array. Raises on an unreadable, empty, header-only or non-numeric table, naming the
    first bad cell. Empty rows at the very end (an export's trailing separator line) and a last row
    cut short (a logger stopped mid-write) are dropped, with a line in ``notes``.
    """
    require_file(path)
    try:
        # index_col=False: rows that end in a separator (an empty last field, a common export
        # quirk) keep their columns instead of shifting them under the header by one
        frame = pd.read_csv(path, header=0 if header else None, skipinitialspace=True,
                            comment=None, low_memory=False, index_col=False)
    except pd.errors.EmptyDataError:
        raise RoninError("file has no data", path=path) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise RoninError(f"cannot parse as CSV ({str(exc).splitlines()[0]})", path=path,
                         hint="Expected comma-separated numbers") from None
    if header:
        frame.columns = [header_name(c) for c in frame.columns]
    else:
        frame.columns = [f"col{i}" for i in range(frame.shape[1])]
    empty = frame.isna().all(axis=1).to_numpy()
    if empty.any() and empty[-1]:
        last = int(np.nonzero(~empty)[0][-1]) + 1 if (~empty).any() else 0
        dropped = frame.shape[0] - last
        frame = frame.iloc[:last]
        if notes is not None:
            notes.append(f"dropped {dropped} empty row(s) at the end of the file")
    if frame.shape[0] > 1 and frame.iloc[-1].isna().any():
        fields = len(_last_line(path).split(","))
        if fields < frame.shape[1]:
            # A logger stopped mid-write: the last line is cut short. Drop it rather than refuse the log.
            frame = frame.iloc[:-1]
            if notes is not None:
                notes.append(cut_short_note((fields, frame.shape[1])))
    if header:
        names = list(frame.columns)
        # pandas renames a repeated header cell "x" to "x.1"
        duplicated = [c for c in set(names) if names.count(c) > 1]
        duplicated += [c.rsplit(".", 1)[0] for c in names
                       if "." in c and c.rsplit(".", 1)[1].isdigit() and c.rsplit(".", 1)[0] in names]
        if duplicated:
            raise RoninError(f"the header names column(s) {', '.join(sorted(duplicated))} more than once",
                             path=path, hint="Rename or drop the repeated column")
    if frame.shape[0] == 0:
        raise RoninError("file has a header row but no data rows", path=path)
    if frame.shape[0] < min_rows:
        raise RoninError(f"file has only {frame.shape[0]} data row(s)", path=path)
    for column in frame.columns:
        series = frame[column]
        if series.dtype == object or pd.api.types.is_string_dtype(series.dtype):
            numeric = pd.to_numeric(series, errors="coerce")
            bad = numeric.isna() & series.notna()
            if bad.any():
                row = int(np.nonzero(bad.to_numpy())[0][0])
                raise RoninError(
                    f"non-numeric value {series.iloc[row]!r} in column '{column}' at data row "
                    f"{row + 1}", path=path, hint="Every cell must be a number")
            frame[column] = numeric
    return list(frame.columns), frame.to_numpy(dtype=np.float64)


def cut_short_cells(path: str, sep: str = ",") -> tuple[int, int] | None:
    """(cells of the last non-empty line, cells of the header) when the last line of a
    ``sep``-separated file has fewer cells than its first (a logger stopped mid-write), else None."""
    cells, header = len(_last_line(path).split(sep)), len(first_line(path).split(sep))
    return (cells, header) if cells < header else None


def cut_short_note(cells: tuple[int, int]) -> str:
    """The note a reader leaves when it drops such a line."""
    return f"dropped the last row: cut short ({cells[0]} of {cells[1]} cells), as when a logger stops mid-write"


def _last_line(path: str) -> str:
    """The last non-empty line of a text file (read from its end)."""
    with open(path, "rb") as handle:
        handle.seek(0, os.SEEK_END)
        handle.seek(max(0, handle.tell() - 65536))
        tail = handle.read().decode("utf-8", errors="replace")
    lines = [line for line in tail.splitlines() if line.strip(", \t")]
    return lines[-1] if lines else ""


def first_line(path: str) -> str:
    """The first non-blank line of a text file (blank lines above a header are an export quirk);
    an empty string for a binary or empty file."""
    with open(path, "rb") as handle:
        head = handle.read(4096)
    try:
        return next((ln for ln in head.decode("utf-8").splitlines() if ln.strip()), "")
    except UnicodeDecodeError:
        return ""
