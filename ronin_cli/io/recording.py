"""A phone app's recording: a folder of per-sensor files, or the same files in a zip."""

from __future__ import annotations

import io
import os
import zipfile
import zlib

import pandas as pd

from ronin_cli.errors import RoninError
from ronin_cli.io.table import cut_short_note


class Recording:
    """The files of a recording folder or zip, by (case-insensitive) base name."""

    def __init__(self, path: str):
        self.path = path
        self.notes: list[str] = []    # what reading its tables dropped, for the log's notes
        self._zip = None
        if os.path.isdir(path):
            # files in subfolders too (phyphox keeps meta/time.csv), top level first
            self._members = {}
            for root, _, names in sorted(os.walk(path), key=lambda w: -w[0].count(os.sep)):
                for n in names:
                    self._members[n.lower()] = os.path.join(root, n)
        elif zipfile.is_zipfile(path):
            try:
                self._zip = zipfile.ZipFile(path)
            except (zipfile.BadZipFile, OSError, EOFError) as exc:
                raise RoninError(f"is a damaged zip file ({str(exc).splitlines()[0][:80]})", path=path,
                                 hint="Export or copy the recording again") from None
            self._members = {os.path.basename(n).lower(): n for n in self._zip.namelist()
                             if not n.endswith("/") and not os.path.basename(n).startswith("._")}
        else:
            raise RoninError("is neither a folder nor a zip file", path=path)

    def has(self, name: str) -> bool:
        return name.lower() in self._members

    def has_data(self, name: str) -> bool:
        """``name`` is there and holds more than a header line (apps leave 0-byte or header-only
        files for sensors that logged nothing)."""
        if not self.has(name):
            return False
        member = self._members[name.lower()]
        size = os.path.getsize(member) if self._zip is None else self._zip.getinfo(member).file_size
        if size > 4096:
            return True
        return len([line for line in self.read_text(name).splitlines() if line.strip()]) > 1

    def where(self, name: str) -> str:
        member = self._members[name.lower()]
        return member if self._zip is None else f"{self.path}:{member}"

    def read_text(self, name: str) -> str:
        member = self._members[name.lower()]
        if self._zip is None:
            with open(member, "rb") as handle:
                raw = handle.read()
        else:
            try:
                raw = self._zip.read(member)
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, NotImplementedError, RuntimeError) as exc:
                # a damaged entry (bad CRC, broken header, corrupt deflate stream) or one it cannot open
                raise RoninError(f"its {member} is damaged ({str(exc).splitlines()[0][:80]})", path=self.path,
                                 hint="Export or copy the recording again") from None
        return raw.decode("utf-8-sig", errors="replace")

    def table(self, name: str, sep: str = ",", decimal: str = ".") -> pd.DataFrame:
        """The CSV as a frame with stripped, lower-case column names."""
        where = self.where(name)
        text = self.read_text(name)
        try:
            frame = pd.read_csv(io.StringIO(text), sep=sep, decimal=decimal, skipinitialspace=True)
        except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
            raise RoninError(f"cannot parse as CSV ({str(exc).splitlines()[0]})", path=where) from None
        lines = [line for line in text[-65536:].splitlines() if line.strip()]
        header_cells = len(text.split("\n", 1)[0].split(sep))
        if len(frame) > 1 and lines and len(lines[-1].split(sep)) < header_cells:
            # the app stopped mid-write: its last line is cut short (maybe mid-number)
            frame = frame.iloc[:-1]
            self.notes.append(f"{name}: {cut_short_note((len(lines[-1].split(sep)), header_cells))}")
        frame.columns = [str(c).strip().lower() for c in frame.columns]
        if frame.columns.duplicated().any():
            dup = sorted(set(frame.columns[frame.columns.duplicated()]))
            raise RoninError(f"the header names column(s) {', '.join(dup)} twice", path=where)
        return frame


