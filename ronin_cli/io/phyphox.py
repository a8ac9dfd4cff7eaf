"""phyphox exports: a folder or ``.zip`` with one CSV per sensor.

``Accelerometer.csv`` ("Acceleration with g": gravity included, Android sign on both platforms),
``Gyroscope.csv`` (rad/s), optionally ``Magnetometer.csv`` (µT) and ``Location.csv`` (GPS, ground
truth: see ``io.gps``). Headers such as ``"Time (s)","Acceleration x (m/s^2)",...``,
``"Time (s)","X (m/s^2)",...`` or ``"t","x","y","z"``; comma, tab or semicolon (decimal comma)
separated, as the export setting chose. Time is seconds since the experiment started, one clock
for every sensor; ``meta/time.csv`` gives its UNIX time when present. No orientation: the AHRS
estimates it. The accelerometer is interpolated onto the gyroscope's clock.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from ronin_cli.core.resample import interp_vectors
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2, UNIX_AFTER_S, GroundTruth, ImuLog
from ronin_cli.io.gps import read_location_csv
from ronin_cli.io.recording import Recording

ACCELEROMETER, GYROSCOPE, MAGNETOMETER = "Accelerometer.csv", "Gyroscope.csv", "Magnetometer.csv"
LINEAR = ("Linear Acceleration.csv", "Linear_Accelerometer.csv")
TIME_META = "time.csv"
_AXIS = re.compile(r"(?:^|[\s_])([xyz])(?=$|[\s_(])")
_UNIT = re.compile(r"\(([^)]*)\)")


def looks_like_phyphox(path: str) -> bool:
    try:
        rec = Recording(path)
    except Exception:  # noqa: BLE001 - not a folder or zip we can open: not phyphox
        return False
    if not (rec.has(ACCELEROMETER) and rec.has(GYROSCOPE)):
        return any(rec.has(n) for n in LINEAR) and rec.has(GYROSCOPE)
    text = rec.read_text(GYROSCOPE)
    header = text.splitlines()[0].lower() if text else ""
    first = re.split(r"[,\t;]", header)[0].strip().strip('"')
    # Sensor Logger also writes Gyroscope.csv, with a bare "time" column of UNIX nanoseconds
    return first != "time" and not rec.has("Metadata.csv")


def _separator(header: str) -> tuple[str, str]:
    if "\t" in header:
        return "\t", "."
    if ";" in header:
        return ";", ","
    return ",", "."


@dataclass(frozen=True)
class _Table:
    time_s: np.ndarray    # (N,) experiment seconds
    xyz: np.ndarray       # (N, 3)
    unit: str


def _table(rec: Recording, name: str) -> _Table:
    where = rec.where(name)
    text = rec.read_text(name)
    header = text.splitlines()[0] if text else ""
    sep, decimal = _separator(header)
    frame = rec.table(name, sep=sep, decimal=decimal)
    columns = list(frame.columns)
    time_col = next((c for c in columns if c.startswith("time") or c == "t"), None)
    axes: dict[str, str] = {}
    for c in columns:
        match = _AXIS.search(c.replace('"', ""))
        if match and c != time_col:
            if match.group(1) in axes:
                raise RoninError(f"two columns for axis {match.group(1)} ({axes[match.group(1)]}, {c})", path=where)
            axes[match.group(1)] = c
    if time_col is None or set(axes) != {"x", "y", "z"}:
        raise RoninError(f"expected a time column and x, y, z columns, found {', '.join(columns)}",
                         path=where, hint='phyphox headers look like "Time (s)","X (m/s^2)",...')
    frame = frame[[time_col, axes["x"], axes["y"], axes["z"]]]
    empty = frame.isna().all(axis=1).to_numpy()
    if empty.any() and empty[-1] and empty.sum() == len(empty) - (np.nonzero(~empty)[0][-1] + 1):
        frame = frame[~empty]
    values = frame.apply(pd.to_numeric, errors="coerce").to_numpy(dtype=np.float64)
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = (int(v[0]) for v in np.nonzero(bad))
        raise RoninError(f"non-numeric or missing value in column '{frame.columns[col]}' at data row "
                         f"{row + 1}", path=where)
    units = _UNIT.search(axes["x"])
    return _Table(values[:, 0], values[:, 1:], units.group(1).strip() if units else "")


def _scale(unit: str, kind: str, where: str) -> float:
    unit = unit.replace("²", "^2").replace(" ", "").lower()
    if kind == "acc":
        if unit in ("", "m/s^2", "ms^-2", "m/s2"):
            return 1.0
        if unit == "g":
            return GRAVITY_M_S2
    elif kind == "gyro":
        if unit in ("", "rad/s"):
            return 1.0
        if unit in ("deg/s", "°/s"):
            return np.pi / 180.0
    elif kind == "mag":
        if unit in ("", "µt", "ut", "μt"):
            return 1.0
        if unit == "mt":
            return 1000.0
    raise RoninError(f"unknown unit '{unit}' for the {kind} columns", path=where)


def _start_unix_s(rec: Recording) -> float:
    """UNIX time of experiment time 0 from ``meta/time.csv`` (0.0 when absent)."""
    if not rec.has(TIME_META):
        return 0.0
    try:
        frame = rec.table(TIME_META)
    except RoninError:
        return 0.0
    exp = next((c for c in frame.columns if "experiment" in c), None)
    system = next((c for c in frame.columns if "system" in c), None)
    if exp is None or system is None or not len(frame):
        return 0.0
    row = frame.iloc[0]
    try:
        return float(row[system]) - float(row[exp])
    except (TypeError, ValueError):
        return 0.0


LOCATION = "Location.csv"


def _on_unix_clock(t0_s: float, gt: GroundTruth, start_unix_s: float, where: str) -> tuple[float, GroundTruth]:
    if t0_s >= UNIX_AFTER_S or not start_unix_s:
        return t0_s, gt
    return t0_s + start_unix_s, replace(gt, notes=gt.notes + (
        f"GPS times: phyphox experiment time + its start {start_unix_s:.3f} (UNIX s) from {where}",))


def read_phyphox_location(path: str, max_accuracy_m: float) -> tuple[float, GroundTruth]:
    """GPS ground truth from a phyphox export's ``Location.csv``, on the UNIX clock its IMU log
    gets (experiment time + the start in ``meta/time.csv``)."""
    rec = Recording(path)
    if not rec.has(LOCATION):
        raise RoninError("holds no Location.csv (GPS)", path=path,
                         hint="Add the location sensor to the phyphox experiment, or pass another ground truth")
    t0, gt = read_location_csv(rec.where(LOCATION), text=rec.read_text(LOCATION), max_accuracy_m=max_accuracy_m)
    return _on_unix_clock(t0, gt, _start_unix_s(rec), rec.where(TIME_META) if rec.has(TIME_META) else "")


def location_beside_start(path: str, t0_s: float, gt: GroundTruth) -> tuple[float, GroundTruth]:
    """A phyphox ``Location.csv`` passed alone: its experiment-time clock moved to UNIX time by the
    ``meta/time.csv`` of the export folder it sits in, when there is one (else unchanged)."""
    meta = os.path.join(os.path.dirname(os.path.abspath(path)), "meta")
    if t0_s >= UNIX_AFTER_S or not os.path.isfile(os.path.join(meta, TIME_META)):
        return t0_s, gt
    try:
        start = _start_unix_s(Recording(meta))
    except RoninError:
        return t0_s, gt
    return _on_unix_clock(t0_s, gt, start, os.path.join(meta, TIME_META))


def read_phyphox(path: str) -> ImuLog:
    """Read a phyphox export folder or ``.zip`` (see the module docstring)."""
    rec = Recording(path)
    if not rec.has(GYROSCOPE):
        raise RoninError("holds no Gyroscope.csv", path=path,
                         hint="Record an experiment with the gyroscope and the accelerometer with g")
    if not rec.has(ACCELEROMETER):
        if any(rec.has(n) for n in LINEAR):
            raise RoninError("holds linear acceleration only (gravity removed)", path=path,
                             hint='Use the "Acceleration with g" sensor (total acceleration)')
        raise RoninError("holds no Accelerometer.csv", path=path)
    gyro = _table(rec, GYROSCOPE)
    acc = _table(rec, ACCELEROMETER)
    gyro_xyz = gyro.xyz * _scale(gyro.unit, "gyro", rec.where(GYROSCOPE))
    acc_xyz = acc.xyz * _scale(acc.unit, "acc", rec.where(ACCELEROMETER))
    start, end = max(gyro.time_s[0], acc.time_s[0]), min(gyro.time_s[-1], acc.time_s[-1])
    keep = (gyro.time_s >= start) & (gyro.time_s <= end)
    if keep.sum() < 2:
        raise RoninError("the accelerometer and gyroscope do not overlap in time", path=path)
    t = gyro.time_s[keep]
    notes = ["phyphox export", "no orientation in the export: estimated by the AHRS"]
    mag = None
    if rec.has(MAGNETOMETER):
        m = _table(rec, MAGNETOMETER)
        mag = interp_vectors(t, m.time_s, m.xyz * _scale(m.unit, "mag", rec.where(MAGNETOMETER)))
    t0_unix = _start_unix_s(rec)
    notes += rec.notes
    return ImuLog(source=path, format="phyphox", t0_s=t0_unix + float(t[0]), time_s=t - t[0],
                  gyro_rad_s=gyro_xyz[keep].copy(), acc_m_s2=interp_vectors(t, acc.time_s, acc_xyz),
                  mag_uT=mag, notes=tuple(notes))


def write_phyphox(log: ImuLog, out: str, sep: str = ",") -> str:
    """Write ``log`` (gyro, specific force, magnetometer) as a phyphox export folder or ``.zip``,
    with the app's headers; ``sep`` ``\\t`` or ``;`` (decimal comma) as its other export
    settings write. For tests and examples."""
    import os
    import zipfile

    decimal = "," if sep == ";" else "."

    def table(values: np.ndarray, head: str, unit: str) -> str:
        frame = pd.DataFrame({"Time (s)": log.time_s})
        for i, axis in enumerate("xyz"):
            frame[f"{head} {axis} ({unit})"] = values[:, i]
        return frame.to_csv(index=False, sep=sep, decimal=decimal, float_format="%.9g")

    files = {GYROSCOPE: table(log.gyro_rad_s, "Gyroscope", "rad/s"),
             ACCELEROMETER: table(log.acc_m_s2, "Acceleration", "m/s^2"),
             f"meta/{TIME_META}": pd.DataFrame({"event": ["START"], "experiment time": [0.0],
                                                "system time": [log.t0_s]}).to_csv(index=False)}
    if log.mag_uT is not None:
        files[MAGNETOMETER] = table(log.mag_uT, "Magnetic field", "µT")
    if out.endswith(".zip"):
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
            for name, text in files.items():
                archive.writestr(name, text)
    else:
        for name, text in files.items():
            target = os.path.join(out, name)
            os.makedirs(os.path.dirname(target), exist_ok=True)
            with open(target, "w", encoding="utf-8", newline="") as handle:
                handle.write(text)
    return out
