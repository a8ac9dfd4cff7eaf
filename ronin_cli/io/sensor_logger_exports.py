"""Sensor Logger's single-file exports, read as the per-sensor tables of its zipped-CSV export.

- **JSON** (Export -> JSON): one array of records, each a flat object naming its sensor
  (``{"sensor": "Gyroscope", "time": "1698501144401773000", "seconds_elapsed": "0.21", "z": ...,
  "y": ..., "x": ...}``), every value a string, the records of one sensor together. Also read: the
  app's HTTP-push body (``{"payload": [...]}``, records ``{"name": "gyroscope", "time": ...,
  "values": {...}}``). A file cut short mid-record (a copy or download that stopped) loses its last,
  incomplete record, with a note.
- **SQLite** (Export -> SQLite): one table per sensor (``Gyroscope``, ``TotalAcceleration``, ...)
  with the CSV files' columns.

Either becomes a :class:`TableRecording` whose tables are named as the zip's files
(``Gyroscope.csv``), so :mod:`ronin_cli.io.sensor_logger` reads it as it reads the zip, and its
``Location`` table is GPS ground truth as ``Location.csv`` is.
"""

from __future__ import annotations

import contextlib
import json
import re
import sqlite3
from collections.abc import Callable

import numpy as np
import pandas as pd

from ronin_cli.errors import RoninError

SQLITE_MAGIC = b"SQLite format 3\x00"
_JSON_RECORD = re.compile(rb'"(?:sensor|name)"\s*:\s*"[^"]+"')
_PEEK_BYTES = 65536


class TableRecording:
    """A recording whose per-sensor tables come from one file (JSON, SQLite), by table name
    (``Gyroscope.csv``, case-insensitive). The same ``has`` / ``where`` / ``table`` / ``notes`` as
    :class:`ronin_cli.io.recording.Recording`."""

    def __init__(self, path: str, loaders: dict[str, Callable[[], pd.DataFrame]], kind: str,
                 notes: list[str] | None = None):
        self.path = path
        self.kind = kind
        self.notes: list[str] = list(notes or [])
        self._loaders = {f"{name.strip().lower()}.csv": load for name, load in loaders.items()}
        self._cache: dict[str, pd.DataFrame] = {}

    def has(self, name: str) -> bool:
        return name.lower() in self._loaders

    def has_data(self, name: str) -> bool:
        """``name`` is there and holds at least one row."""
        return self.has(name) and len(self.table(name)) > 0

    def where(self, name: str) -> str:
        return f"{self.path}:{name[:-4] if name.lower().endswith('.csv') else name}"

    def sensors(self) -> list[str]:
        return sorted(n[:-4] for n in self._loaders)

    def table(self, name: str, sep: str = ",", decimal: str = ".") -> pd.DataFrame:
        """The sensor's table, lower-case column names, numbers parsed where a whole column is
        numeric (a column with a text cell stays text, for the reader to name the cell)."""
        key = name.lower()
        if key not in self._cache:
            frame = self._loaders[key]()
            frame.columns = [str(c).strip().lower() for c in frame.columns]
            if frame.columns.duplicated().any():
                dup = sorted(set(frame.columns[frame.columns.duplicated()]))
                raise RoninError(f"names column(s) {', '.join(dup)} twice", path=self.where(name))
            for column in frame.columns:
                if frame[column].dtype == object:
                    frame[column] = _numeric(frame[column])
            self._cache[key] = frame
        return self._cache[key]


def is_sqlite(path: str) -> bool:
    try:
        with open(path, "rb") as handle:
            return handle.read(16) == SQLITE_MAGIC
    except OSError:
        return False


def looks_like_json_export(path: str) -> bool:
    """A JSON file whose first records name a sensor (``"sensor": "..."`` or ``"name": "..."``)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(_PEEK_BYTES)
    except OSError:
        return False
    head = head.lstrip(b"\xef\xbb\xbf").lstrip()
    return head[:1] in (b"[", b"{") and _JSON_RECORD.search(head) is not None and b'"time"' in head


def sqlite_tables(path: str) -> list[str]:
    """The table names of an SQLite file (raises RoninError when it cannot be opened)."""
    with contextlib.closing(_connect(path)) as con:
        return [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")]


def _connect(path: str) -> sqlite3.Connection:
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        con.execute("SELECT count(*) FROM sqlite_master").fetchone()
    except sqlite3.Error as exc:
        raise RoninError(f"is a damaged SQLite database ({exc})", path=path,
                         hint="Export or copy the recording again") from None
    return con


def read_sqlite_export(path: str) -> TableRecording:
    """A Sensor Logger SQLite export as its tables (read when asked for)."""
    tables = sqlite_tables(path)
    if not tables:
        raise RoninError("is an SQLite database with no tables", path=path,
                         hint="Export or copy the recording again")

    def loader(table: str) -> Callable[[], pd.DataFrame]:
        def load() -> pd.DataFrame:
            con = _connect(path)
            try:
                return pd.read_sql_query(f'SELECT * FROM "{table}"', con)
            except (sqlite3.Error, pd.errors.DatabaseError) as exc:
                raise RoninError(f"its table {table} cannot be read ({exc})", path=path,
                                 hint="Export or copy the recording again") from None
            finally:
                con.close()
        return load

    return TableRecording(path, {t: loader(t) for t in tables}, "SQLite")


def _records(path: str) -> tuple[list, list[str]]:
    with open(path, "rb") as handle:
        text = handle.read().decode("utf-8-sig", errors="replace")
    notes = []
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        data = _cut_short(text, exc, path)
        notes.append("the JSON ends mid-record (cut short): its last, incomplete record is dropped")
    if isinstance(data, dict) and isinstance(data.get("payload"), list):
        data = data["payload"]
    if not isinstance(data, list):
        raise RoninError("is JSON but not an array of sensor records", path=path,
                         hint='Sensor Logger\'s JSON export: [{"sensor": "Gyroscope", "time": ..., ...}, ...]')
    return data, notes


def _cut_short(text: str, exc: json.JSONDecodeError, path: str) -> list:
    """The records before the point where a cut-short array stops (raises for other damage)."""
    stripped = text.rstrip()
    if not stripped.startswith("[") or exc.pos < len(stripped) - 4096:
        raise RoninError(f"is not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})",
                         path=path, hint="Export or copy the recording again") from None
    end = stripped.rfind("}", 0, exc.pos + 1)
    while end > 0:
        try:
            data = json.loads(stripped[:end + 1] + "]")
        except json.JSONDecodeError:
            end = stripped.rfind("}", 0, end)
            continue
        if isinstance(data, list):
            return data
        break
    raise RoninError(f"is not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})",
                     path=path, hint="Export or copy the recording again") from None


def read_json_export(path: str) -> TableRecording:
    """A Sensor Logger JSON export (or HTTP-push body) as one table per sensor."""
    records, notes = _records(path)
    if not records:
        raise RoninError("holds no records", path=path)
    groups: dict[str, list[dict]] = {}
    for i, record in enumerate(records):
        if not isinstance(record, dict):
            raise RoninError(f"record {i + 1} is not an object", path=path)
        name = record.get("sensor", record.get("name"))
        if not isinstance(name, str) or not name.strip():
            raise RoninError(f"record {i + 1} names no sensor (no \"sensor\" field)", path=path,
                             hint='Sensor Logger\'s JSON export: [{"sensor": "Gyroscope", "time": ..., ...}, ...]')
        values = record.get("values")
        if isinstance(values, dict):        # the HTTP-push layout: {"name": ..., "time": ..., "values": {...}}
            record = {**record, **values}
        groups.setdefault(name.strip().lower(), []).append(record)
    tables = {}
    for name, rows in groups.items():
        columns = [c for c in dict.fromkeys(k for r in rows[:100] for k in r)
                   if c not in ("sensor", "name", "values")]
        tables[name] = pd.DataFrame({c: np.array([r.get(c) for r in rows], dtype=object) for c in columns})
    return TableRecording(path, {n: _copier(t) for n, t in tables.items()}, "JSON", notes)


def _numeric(column: pd.Series) -> pd.Series:
    """The column as numbers when every present cell is one (int64 where they are all integers,
    e.g. UNIX ns written as strings), else unchanged (a text cell, for the reader to name)."""
    values = column.to_numpy(dtype=object)
    try:
        floats = values.astype(np.float64)          # parses numeric strings; None -> NaN
    except (ValueError, TypeError):
        return column
    try:
        ints = values.astype(np.int64)
    except (ValueError, TypeError, OverflowError):
        return pd.Series(floats, index=column.index, name=column.name)
    if np.isfinite(floats).all() and np.allclose(ints, floats, rtol=1e-12, atol=1e-9):
        return pd.Series(ints, index=column.index, name=column.name)
    return pd.Series(floats, index=column.index, name=column.name)


def _copier(table: pd.DataFrame) -> Callable[[], pd.DataFrame]:
    return lambda: table.copy()


def open_export(path: str) -> TableRecording:
    """The JSON or SQLite export at ``path`` as tables."""
    return read_sqlite_export(path) if is_sqlite(path) else read_json_export(path)
