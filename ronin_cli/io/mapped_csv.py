"""Any CSV-like IMU log, read by a column map the user gives (``--columns``).

Every app has its own column names, axis order, signs, clock and units. A map names, for each
quantity, its columns (by header name, or ``#N`` for the N-th column, counting from 1, of a file
without a header row), a ``-`` before a column to negate it, and the unit after a colon::

    time=timestamp:ms; gyro=gx,gy,gz:deg/s; acc=-ax,-ay,-az:g; quat=qw,qx,qy,qz

==========  ========  ===========================================  =================
quantity    columns   units (first one the default)                needed
==========  ========  ===========================================  =================
``time``    1         ``s``, ``ms``, ``us``, ``ns``, ``datetime``  yes
``gyro``    3 (x,y,z) ``rad/s``, ``deg/s``                         yes (or gyro_raw)
``gyro_raw`` 3 (x,y,z) as ``gyro``: a raw (uncalibrated) gyro; its  instead of gyro
                      bias is measured where the phone lies still
                      and removed
``acc``     3 (x,y,z) ``m/s2`` (or ``m/s^2``), ``g``; gravity in   yes
``quat``    4 (w,x,y,z)  (none; device -> world or the reverse,    no
                      taken from the data)
``mag``     3 (x,y,z) ``uT``, ``nT``, ``G`` (gauss)                no
==========  ========  ===========================================  =================

``datetime``: ISO 8601 date-times (``2023-11-14T10:20:30.123Z``; UTC where no offset is given),
``2023-11-14 10-20-30_123`` (AndroSensor's), or times of day (``10:20:30.123``, ``10:20:30:123``;
a log across midnight continues into the next day).

The axes are the device's (x right, y up the screen, z out of it); the acceleration must come
out as the specific force, +9.8 m/s^2 up at rest (negate an iOS-style log's axes). Cells are
separated by commas, semicolons or tabs (found from the first line; with semicolons a decimal
comma is allowed). The log then goes through the same checks as every other format.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ronin_cli.core.gyro_bias import remove_still_bias
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2, ImuLog
from ronin_cli.io.table import cut_short_note, header_name, require_file

PREFIX = "columns="       # a --format value carrying a map (how read_log and the batch jobs pass it)
_UNITS = {"time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "datetime": 1.0},
          "gyro": {"rad/s": 1.0, "deg/s": np.pi / 180.0},
          "gyro_raw": {"rad/s": 1.0, "deg/s": np.pi / 180.0},
          "acc": {"m/s2": 1.0, "m/s^2": 1.0, "g": GRAVITY_M_S2},
          "quat": {"": 1.0},
          "mag": {"ut": 1.0, "nt": 1e-3, "g": 100.0}}
_COUNT = {"time": 1, "gyro": 3, "gyro_raw": 3, "acc": 3, "quat": 4, "mag": 3}
_HINT = "e.g. --columns 'time=timestamp:ms; gyro=gx,gy,gz:deg/s; acc=ax,ay,az:g'"


@dataclass(frozen=True)
class Column:
    name: str          # header name (header_name form), or "" for a position
    index: int | None  # 0-based position for "#N"
    sign: float

    def source(self) -> str:
        """The column as the file has it (name or position)."""
        return f"#{self.index + 1}" if self.index is not None else self.name

    def label(self) -> str:
        """The column as the map gives it (with its sign)."""
        return f"-{self.source()}" if self.sign < 0 else self.source()


@dataclass(frozen=True)
class ColumnMap:
    """quantity -> (columns, unit name, factor to SI)."""
    items: tuple[tuple[str, tuple[Column, ...], str, float], ...]

    @classmethod
    def parse(cls, spec: str) -> ColumnMap:
        items = []
        seen = set()
        for part in [p.strip() for p in re.split(r";|\n", spec) if p.strip()]:
            if "=" not in part:
                raise RoninError(f"--columns: '{part}' is not QUANTITY=COLUMNS[:UNIT]", hint=_HINT)
            quantity, rest = (s.strip() for s in part.split("=", 1))
            quantity = quantity.lower()
            if quantity not in _UNITS:
                raise RoninError(f"--columns: unknown quantity '{quantity}' (use {', '.join(_UNITS)})", hint=_HINT)
            if quantity in seen:
                raise RoninError(f"--columns: '{quantity}' is given twice", hint=_HINT)
            seen.add(quantity)
            unit = next(iter(_UNITS[quantity]))
            head, _, tail = rest.rpartition(":")
            if head and tail.strip().lower().replace(" ", "") in _UNITS[quantity]:
                rest, unit = head, tail.strip().lower().replace(" ", "")
            elif head and quantity != "quat" and re.fullmatch(r"[a-zA-Z/^0-9 ]{1,8}", tail.strip()):
                raise RoninError(f"--columns: unknown {quantity} unit '{tail.strip()}' (use "
                                 f"{', '.join(_UNITS[quantity])})", hint=_HINT)
            columns = tuple(_column(c.strip()) for c in rest.split(","))
            if len(columns) != _COUNT[quantity]:
                raise RoninError(f"--columns: {quantity} takes {_COUNT[quantity]} column(s), got {len(columns)} "
                                 f"({rest})", hint=_HINT)
            items.append((quantity, columns, unit, _UNITS[quantity][unit]))
        if {"gyro", "gyro_raw"} <= seen:
            raise RoninError("--columns: give gyro (calibrated) or gyro_raw (uncalibrated), not both", hint=_HINT)
        given = seen | ({"gyro"} if "gyro_raw" in seen else set())   # gyro_raw stands in for gyro
        missing = [q for q in ("time", "gyro", "acc") if q not in given]
        if missing:
            raise RoninError(f"--columns: {', '.join(missing)} missing (time, gyro and acc are needed)", hint=_HINT)
        positional = {c.index is not None for _, cols, _, _ in items for c in cols}
        if len(positional) > 1:
            raise RoninError("--columns: use header names or #N positions, not both", hint=_HINT)
        return cls(tuple(items))

    @property
    def headerless(self) -> bool:
        return self.items[0][1][0].index is not None

    def get(self, quantity: str) -> tuple[tuple[Column, ...], str, float] | None:
        for q, columns, unit, factor in self.items:
            if q == quantity:
                return columns, unit, factor
        return None

    def describe(self) -> str:
        return "; ".join(f"{q}={','.join(c.label() for c in cols)}" + (f" in {unit}" if unit else "")
                         for q, cols, unit, _ in self.items)


def _column(text: str) -> Column:
    sign = 1.0
    if text.startswith("-"):
        sign, text = -1.0, text[1:].strip()
    if not text:
        raise RoninError("--columns: an empty column name", hint=_HINT)
    if re.fullmatch(r"#\d+", text):
        index = int(text[1:]) - 1
        if index < 0:
            raise RoninError("--columns: positions count from #1", hint=_HINT)
        return Column("", index, sign)
    return Column(header_name(text), None, sign)


_CLOCK = r"\d{1,2}:\d{2}:\d{2}(?:\.\d+)?"
_EPOCH = pd.Timestamp("1970-01-01", tz="UTC")


def _datetime_seconds(cells: pd.Series, path: str, first_data_line: int) -> tuple[np.ndarray, str]:
    """(N,) seconds (UNIX, or since midnight for times of day) and how they were read."""
    text = cells.astype(str).str.strip()
    text = text.str.replace(r"^(\d{1,2}:\d{2}:\d{2}):(\d{3})$", r"\1.\2", regex=True)          # 10:20:30:123
    text = text.str.replace(r"^(\d{4}-\d{2}-\d{2})[ T_](\d{2})-(\d{2})-(\d{2})[_.](\d+)$",       # AndroSensor
                            r"\1 \2:\3:\4.\5", regex=True)
    if text.str.fullmatch(_CLOCK).all():
        seconds = pd.to_timedelta(text).dt.total_seconds().to_numpy(dtype=np.float64)
        seconds = seconds + 86400.0 * np.cumsum(np.diff(seconds, prepend=seconds[0]) < -43200.0)
        return seconds, "times of day (seconds since midnight; no date)"
    parsed = pd.to_datetime(text, utc=True, format="ISO8601", errors="coerce")
    bad = parsed.isna().to_numpy()
    if bad.any():
        row = int(np.nonzero(bad)[0][0])
        raise RoninError(f"time {cells.iloc[row]!r} at line {row + first_data_line + 1} is not a date-time "
                         "(ISO 8601, e.g. 2023-11-14T10:20:30.123Z) or a time of day (10:20:30.123)",
                         path=path, hint="Use time=COL:s, :ms, :us or :ns for a numeric clock")
    offset_given = text.str.contains(r"(?:Z|[+-]\d{2}:?\d{2})$", regex=True).all()
    return (((parsed - _EPOCH) / pd.Timedelta(seconds=1)).to_numpy(dtype=np.float64),
            "date-times, UNIX seconds" + ("" if offset_given else " (no UTC offset in the file: read as UTC)"))


def _separator(first_line: str, second_line: str) -> tuple[str, str]:
    counts = {sep: first_line.count(sep) for sep in (",", ";", "\t")}
    sep = max(counts, key=lambda s: counts[s])
    if counts[sep] == 0:
        raise RoninError("has one column per line (no comma, semicolon or tab between cells)")
    decimal = "," if sep == ";" and re.search(r"\d,\d", second_line) else "."
    return sep, decimal


def read_mapped_csv(path: str, spec: str) -> ImuLog:
    """Read ``path`` by the column map ``spec`` (see the module docstring)."""
    mapping = ColumnMap.parse(spec)
    require_file(path)
    with open(path, "rb") as handle:
        text = handle.read().decode("utf-8-sig", errors="replace")
    lines = [line for line in text.splitlines() if line.strip()]
    if len(lines) < 2:
        raise RoninError("has fewer than two lines", path=path)
    try:
        sep, decimal = _separator(lines[0], lines[1])
    except RoninError as exc:
        raise RoninError(exc.detail, path=path, hint=_HINT) from None
    try:
        frame = pd.read_csv(io.StringIO(text), sep=sep, header=None if mapping.headerless else 0,
                            skipinitialspace=True, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise RoninError(f"cannot parse as CSV ({str(exc).splitlines()[0]})", path=path) from None
    names = [header_name(c) for c in frame.columns] if not mapping.headerless else []
    first_data_line = 0 if mapping.headerless else 1
    notes = [f"columns: {mapping.describe()}"]
    last_cells = len(lines[-1].split(sep))
    if len(frame) > 1 and last_cells < len(frame.columns):
        frame = frame.iloc[:-1]             # the logger stopped mid-write
        notes.append(cut_short_note((last_cells, len(frame.columns))))

    def cells_of(column: Column, quantity: str) -> pd.Series:
        if column.index is not None:
            if column.index >= len(frame.columns):
                raise RoninError(f"--columns: {quantity} column {column.source()} but the file has "
                                 f"{len(frame.columns)} columns", path=path)
            return frame.iloc[:, column.index]
        if column.name not in names:
            raise RoninError(f"--columns: no column '{column.name}' in the header ({', '.join(names[:20])})",
                             path=path, hint=_HINT)
        if names.count(column.name) > 1:
            raise RoninError(f"the header names column '{column.name}' twice", path=path)
        return frame.iloc[:, names.index(column.name)]

    def values(quantity: str) -> tuple[np.ndarray, str, float] | None:
        got = mapping.get(quantity)
        if got is None:
            return None
        columns, unit, factor = got
        out = np.empty((len(frame), len(columns)), dtype=np.float64)
        for k, column in enumerate(columns):
            cells = cells_of(column, quantity)
            cleaned = cells.str.strip()
            if decimal == ",":
                cleaned = cleaned.str.replace(",", ".", regex=False)
            parsed = pd.to_numeric(cleaned, errors="coerce").to_numpy(dtype=np.float64)
            bad = ~np.isfinite(parsed)
            if bad.any():
                row = int(np.nonzero(bad)[0][0])
                raise RoninError(f"non-numeric or missing {quantity} value {cells.iloc[row]!r} in column "
                                 f"{column.source()} at line {row + first_data_line + 1}", path=path,
                                 hint="Repair or drop that row")
            out[:, k] = column.sign * parsed
        return out, unit, factor

    time_columns, time_unit, time_factor = mapping.get("time") or ((), "", 1.0)
    if time_unit == "datetime":
        absolute_s, how = _datetime_seconds(cells_of(time_columns[0], "time"), path, first_data_line)
        notes.append(f"time: {how}")
        t0 = float(absolute_s[0])
        time_s = absolute_s - t0
    else:
        time = values("time")
        assert time is not None
        raw_t = time[0][:, 0]
        t0 = float(raw_t[0]) * time_factor
        time_s = (raw_t - raw_t[0]) * time_factor
    raw_gyro = mapping.get("gyro_raw") is not None
    gyro, acc = values("gyro_raw" if raw_gyro else "gyro"), values("acc")
    assert gyro is not None and acc is not None
    acc_m_s2 = acc[0] * acc[2]
    quat = values("quat")
    mag = values("mag")
    quat_wxyz = None
    if quat is not None:
        from ronin_cli.io.sensor_logger import orientation_convention

        q = quat[0]
        norm = np.linalg.norm(q, axis=1, keepdims=True)
        if (norm < 1e-6).any():
            raise RoninError(f"a zero quaternion at line {int(np.argmin(norm)) + first_data_line + 1}", path=path)
        quat_wxyz, convention = orientation_convention(
            q / norm, acc_m_s2, path, hint="Check the quat columns' order (w,x,y,z) and the acceleration's sign")
        notes.append(convention)
    gyro_rad_s = gyro[0] * gyro[2]
    if raw_gyro:
        gyro_rad_s, bias_note = remove_still_bias(time_s, gyro_rad_s, acc_m_s2, "gyro_raw")
        notes.append(bias_note)
    return ImuLog(source=path, format="columns", t0_s=t0, time_s=time_s,
                  gyro_rad_s=gyro_rad_s, acc_m_s2=acc_m_s2, quat_wxyz=quat_wxyz,
                  mag_uT=None if mag is None else mag[0] * mag[2], notes=tuple(notes))
