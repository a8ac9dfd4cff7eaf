"""Sensor Logger recordings (Android and iOS app): a folder of per-sensor CSVs, or its ``.zip``.

Each sensor has its own file and its own clock: a header ``time,seconds_elapsed,<columns>``
where ``time`` is UNIX nanoseconds (``seconds_elapsed`` is missing in some exports) and the axis
columns are named (exports write them ``z,y,x``: they are selected by name, never by position).

- ``Gyroscope.csv``: rad/s, device frame. Its clock is the log's clock; every other sensor is
  interpolated onto it by time (linear; Slerp for the orientation), inside the span all cover.
- Acceleration: ``TotalAcceleration.csv`` (Android, gravity included) when present, else
  ``Accelerometer.csv`` (user acceleration, gravity removed) + ``Gravity.csv``, all m/s^2. On iOS
  both carry the inertial-force sign (a phone flat on a table has gravity -z), so the
  Android-style specific force is ``-(user + gravity)``; on Android it is ``user + gravity``.
  The platform comes from ``Metadata.csv`` (``platform``), else from the files present, else
  (Accelerometer + Gravity + Orientation, no Metadata) from the sign the orientation turns up.
- ``Orientation.csv``: ``qw,qx,qy,qz`` (and roll, pitch, yaw, unused); ``GameOrientation.csv``
  instead where the export has it (Android's game rotation vector, no magnetometer, which the
  app logs with "Additional Orientation Data"; its Orientation.csv is the magnetometer-fused
  rotation vector). Whether the quaternion
  rotates device -> world or world -> device is taken from the data: the one of the two that turns
  the measured specific force to +9.8 m/s^2 up is used, and the notes say which.
- ``GyroscopeUncalibrated.csv`` / ``AccelerometerUncalibrated.csv`` (the raw sensors: bias kept,
  gravity included, g with iOS's sign or m/s^2 with Android's) where the calibrated files are
  missing or empty (0-byte or header-only files are passed over, with a note).
- ``Magnetometer.csv`` (µT) when present. ``Location.csv`` is ground truth (GPS, see
  ``io.gps``), not part of the IMU log.

The app's JSON and SQLite exports hold the same tables in one file
(:mod:`ronin_cli.io.sensor_logger_exports`) and are read the same way.
"""

from __future__ import annotations

import contextlib
import json
import os
import sqlite3
import zipfile
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from ronin_cli.core.gyro_bias import remove_still_bias
from ronin_cli.core.resample import interp_vectors, slerp_quats_wxyz
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2, GroundTruth, ImuLog
from ronin_cli.io.gps import location_ground_truth, read_location_csv
from ronin_cli.io.recording import Recording
from ronin_cli.io.sensor_logger_exports import (
    TableRecording,
    is_sqlite,
    looks_like_json_export,
    open_export,
    sqlite_tables,
)

GYRO, TOTAL, USER, GRAVITY = "Gyroscope.csv", "TotalAcceleration.csv", "Accelerometer.csv", "Gravity.csv"
ORIENTATION, MAGNET, METADATA = "Orientation.csv", "Magnetometer.csv", "Metadata.csv"
# Android's game rotation vector (gyro + accelerometer, no magnetometer: "Additional Orientation
# Data" in the app's settings); Orientation.csv there is the rotation vector, which the
# magnetometer pulls about indoors
GAME_ORIENTATION = "GameOrientation.csv"
# the raw sensors (bias not removed), read where the calibrated ones are missing or empty
GYRO_RAW, ACC_RAW = "GyroscopeUncalibrated.csv", "AccelerometerUncalibrated.csv"
LOCATION = "Location.csv"
QUAT_COLUMNS = ("qw", "qx", "qy", "qz")
# The rotated specific force must point within this of up for an orientation to be usable.
MAX_UP_ERROR_DEG = 25.0
SIGN_MARGIN_DEG = 30.0   # without Metadata.csv: the other sign's best reading must be this much worse
# rows out of time order that are sorted rather than refused: each at most this far back, and few
MAX_REORDER_S, MAX_REORDER_ROWS, MAX_REORDER_FRACTION = 1.0, 20, 0.005


def looks_like_sensor_logger(path: str) -> bool:
    """A folder or zip holding ``Gyroscope.csv`` and an accelerometer file."""
    try:
        rec = Recording(path)
    except (RoninError, OSError, zipfile.BadZipFile):
        return False
    return (rec.has(GYRO) or rec.has(GYRO_RAW)) and (rec.has(TOTAL) or rec.has(USER) or rec.has(ACC_RAW))


def looks_like_sensor_logger_export(path: str) -> bool:
    """A single-file export: JSON whose records name their sensors, or SQLite with a Gyroscope
    table."""
    if os.path.isdir(path):
        return False
    if is_sqlite(path):
        try:
            return any(t.lower() == GYRO[:-4].lower() for t in sqlite_tables(path))
        except RoninError:
            return False
    return looks_like_json_export(path)


def open_recording(path: str) -> Recording | TableRecording:
    """A recording's tables: a folder or zip of CSVs, or a JSON / SQLite export."""
    if not os.path.isdir(path) and (is_sqlite(path) or looks_like_json_export(path)):
        return open_export(path)
    return Recording(path)


@dataclass(frozen=True)
class _Series:
    time_ns: np.ndarray   # (N,) int64
    values: np.ndarray    # (N, C) float64
    notes: tuple[str, ...]


def read_location(path: str, max_accuracy_m: float) -> tuple[float, GroundTruth]:
    """GPS ground truth from an app recording's Location table: a Sensor Logger or phyphox folder
    or zip (its ``Location.csv``, any separator), or a Sensor Logger JSON / SQLite export."""
    rec = open_recording(path)
    if not rec.has(LOCATION):
        raise RoninError("holds no Location (GPS) table", path=path,
                         hint="Enable Location in the app, or pass another ground truth")
    if isinstance(rec, Recording):
        return read_location_csv(rec.where(LOCATION), text=rec.read_text(LOCATION), max_accuracy_m=max_accuracy_m)
    return location_ground_truth(rec.where(LOCATION), rec.table(LOCATION), max_accuracy_m)


def _series(rec: Recording | TableRecording, name: str, columns: tuple[str, ...]) -> _Series:
    where = rec.where(name)
    frame = rec.table(name)
    missing = [c for c in ("time",) + columns if c not in frame.columns]
    if missing:
        given = [c for c in columns if c in frame.columns]
        what = "a partly given quaternion" if given and columns == QUAT_COLUMNS else "missing columns"
        raise RoninError(f"{what}: {', '.join(missing)} not in the header "
                         f"({', '.join(frame.columns[:12])})", path=where,
                         hint=f"Sensor Logger writes time,seconds_elapsed,{','.join(columns)}")
    notes = []
    frame = frame[["time", *columns]]
    empty = frame.isna().all(axis=1).to_numpy()
    if empty.any():
        trailing = len(empty) - (np.nonzero(~empty)[0][-1] + 1) if (~empty).any() else len(empty)
        if trailing == empty.sum():
            frame = frame.iloc[:len(frame) - trailing]
            notes.append(f"{name}: dropped {trailing} empty trailing row(s)")
    numeric = frame.apply(pd.to_numeric, errors="coerce")
    bad = numeric.isna().to_numpy() | ~np.isfinite(numeric.to_numpy(dtype=np.float64))
    if bad.any():
        row, col = (int(v[0]) for v in np.nonzero(bad))
        raise RoninError(f"non-numeric or missing value in column '{frame.columns[col]}' at data row "
                         f"{row + 1}", path=where, hint="Repair or drop that row")
    if len(numeric) < 2:
        raise RoninError(f"has {len(numeric)} data row(s)", path=where)
    if pd.api.types.is_integer_dtype(frame["time"]):
        time_ns = frame["time"].to_numpy(dtype=np.int64)
    else:  # written as floats: ~0.3 us resolution at today's epoch, plenty for 100 Hz
        time_ns = np.round(numeric["time"].to_numpy(dtype=np.float64)).astype(np.int64)
    values = numeric[list(columns)].to_numpy(dtype=np.float64)
    steps = np.diff(time_ns)
    back = np.nonzero(steps < 0)[0]
    if back.size:
        # The app writes some samples after later ones (its buffering; they may even precede the
        # recording's start): a few rows a little out of order are sorted. A clock that jumps back
        # by seconds, or disorder throughout, is not that.
        worst_s = float(-steps[back].min()) * 1e-9
        if worst_s > MAX_REORDER_S or back.size > max(MAX_REORDER_ROWS, MAX_REORDER_FRACTION * time_ns.shape[0]):
            raise RoninError(f"timestamps go backwards at data row {int(back[0]) + 2} ({back.size} place(s), by up to "
                             f"{worst_s:.3g} s)", path=where,
                             hint="A clock that jumped back (a reset): split the recording there; rows only out of "
                                  "order: sort them by the time column")
        order = np.argsort(time_ns, kind="stable")
        time_ns, values = time_ns[order], values[order]
        notes.append(f"{name}: {back.size} row(s) written out of time order (by up to {worst_s * 1e3:.0f} ms, the "
                     "app's buffering) put back in order")
    duplicate = np.concatenate([[False], np.diff(time_ns) == 0])
    if duplicate.any():
        time_ns, values = time_ns[~duplicate], values[~duplicate]
        notes.append(f"{name}: dropped {int(duplicate.sum())} row(s) with a repeated timestamp")
    return _Series(time_ns, values, tuple(notes))


def _platform(rec: Recording | TableRecording) -> tuple[str, str]:
    """("android" | "ios", how it was known)."""
    if rec.has(METADATA):
        meta = rec.table(METADATA)
        if "platform" in meta.columns and len(meta):
            value = str(meta["platform"].iloc[0]).strip().lower()
            if value in ("android", "ios"):
                return value, f"platform {value} (Metadata.csv)"
    if rec.has(TOTAL):
        return "android", "platform android (TotalAcceleration.csv is Android's)"
    if (rec.has(ORIENTATION) or rec.has(GAME_ORIENTATION)) and rec.has(USER) and rec.has(GRAVITY):
        return "unknown", "platform unknown (no Metadata.csv)"
    what = "Metadata records" if isinstance(rec, TableRecording) else "Metadata.csv"
    raise RoninError(f"cannot tell iOS from Android: no {what} with a platform and no "
                     "TotalAcceleration", path=rec.path,
                     hint="Export the recording with its Metadata.csv (the acceleration sign depends on it)")


def _raw_acceleration_units(values: np.ndarray, where: str) -> tuple[float, str, str]:
    """(factor to Android-sign m/s^2, platform, note) for AccelerometerUncalibrated.csv: gravity
    included, in g with the inertial-force sign on iOS, in m/s^2 with Android's sign on Android and
    on iOS with "Standardise Units & Frames" on (so the unit gives the sign)."""
    magnitude = float(np.median(np.linalg.norm(values, axis=1)))
    if 0.7 < magnitude < 1.4:
        return -GRAVITY_M_S2, "ios", (f"acceleration: AccelerometerUncalibrated.csv in g (median |a| {magnitude:.2f}): "
                                      "iOS's unit and sign, converted")
    if 6.5 < magnitude < 13.5:
        return 1.0, "android", (f"acceleration: AccelerometerUncalibrated.csv in m/s^2 (median |a| {magnitude:.1f}): "
                                "Android's sign")
    raise RoninError(f"AccelerometerUncalibrated has a median magnitude of {magnitude:.2f}: neither g nor m/s^2 "
                     "with gravity", path=where, hint="Enable Total Acceleration or Gravity in Sensor Logger")


def _up_error_deg(rot: Rotation, acc_m_s2: np.ndarray) -> float:
    """Angle (deg) between up and the mean specific force rotated into the world frame."""
    mean = rot.apply(acc_m_s2).mean(axis=0)
    return float(np.degrees(np.arccos(np.clip(mean[2] / max(np.linalg.norm(mean), 1e-9), -1, 1))))


def orientation_convention(quat_wxyz: np.ndarray, acc_m_s2: np.ndarray, where: str,
                           hint: str | None = None) -> tuple[np.ndarray, str]:
    """(device -> world quaternions, note): the given rotation or its inverse, whichever turns the
    (N, 3) specific force to up. Raises when neither does (a wrong component order, a world
    that is not gravity-aligned), with ``hint`` (default: Sensor Logger's)."""
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    as_given, inverted = _up_error_deg(rot, acc_m_s2), _up_error_deg(rot.inv(), acc_m_s2)
    if min(as_given, inverted) > MAX_UP_ERROR_DEG:
        raise RoninError(
            f"the orientation's world is not gravity-aligned: the specific force rotated by it points "
            f"{as_given:.0f} deg from up (and {inverted:.0f} deg with the inverse rotation)", path=where,
            hint=hint or "Check the quaternion columns (qw,qx,qy,qz) and the platform in Metadata.csv (iOS "
                         "negates the acceleration), or use --orientation ahrs")
    if as_given <= inverted:
        return quat_wxyz, f"orientation: device -> world as given (gravity {as_given:.1f} deg from up)"
    return rot.inv().as_quat(scalar_first=True), (
        f"orientation: the file's quaternion rotates world -> device; inverted (gravity {inverted:.1f} "
        f"deg from up, {as_given:.0f} deg as given)")


def sign_from_orientation(quat_wxyz: np.ndarray, acc_m_s2: np.ndarray, where: str) -> tuple[float, str]:
    """For a recording of unknown platform: +1 when ``acc_m_s2`` (read with Android's sign) is the
    specific force, -1 when it is iOS's negation, judged by which of the four readings (either sign,
    the quaternion as given or inverted) the orientation turns up, sample by sample (median angle:
    a mean vector can point up by chance for a phone held upright while the walker turns). Raises
    unless exactly one reading fits clearly."""
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    angles = {}
    for sign in (1.0, -1.0):
        for inverse in (False, True):
            world = (rot.inv() if inverse else rot).apply(sign * acc_m_s2)
            up = world[:, 2] / np.maximum(np.linalg.norm(world, axis=1), 1e-9)
            angles[(sign, inverse)] = float(np.degrees(np.median(np.arccos(np.clip(up, -1.0, 1.0)))))
    ranked = sorted(angles, key=lambda k: angles[k])
    best, runner_up = ranked[0], next(k for k in ranked if k[0] != ranked[0][0])
    if angles[best] > MAX_UP_ERROR_DEG or angles[runner_up] - angles[best] < SIGN_MARGIN_DEG:
        raise RoninError(
            "no Metadata.csv, and the orientation cannot tell the acceleration's sign (Android's "
            f"reading {min(angles[(1.0, False)], angles[(1.0, True)]):.0f} deg from up, iOS's "
            f"{min(angles[(-1.0, False)], angles[(-1.0, True)]):.0f} deg)", path=where,
            hint="Export the recording with its Metadata.csv (the acceleration sign depends on it)")
    name = "Android's" if best[0] > 0 else "iOS's (negated)"
    return best[0], (f"acceleration sign: {name}, the one the orientation turns up (median "
                     f"{angles[best]:.1f} deg from up; the other sign {angles[runner_up]:.0f} deg)")


def read_sensor_logger(path: str) -> ImuLog:
    """Read a Sensor Logger recording folder, ``.zip``, JSON or SQLite export (see the module
    docstring)."""
    rec = open_recording(path)
    kind = f" ({rec.kind} export)" if isinstance(rec, TableRecording) else ""
    notes = ["Sensor Logger recording" + kind]
    present = set()
    for name in (GYRO, GYRO_RAW, TOTAL, USER, GRAVITY, ACC_RAW):
        if rec.has_data(name):
            present.add(name)
        elif rec.has(name):
            notes.append(f"{name} is empty: not used")
    gyro_file = GYRO if GYRO in present else GYRO_RAW if GYRO_RAW in present else None
    if gyro_file is None:
        what = (f"its {rec.kind} export holds no Gyroscope records (sensors: {', '.join(rec.sensors()) or 'none'})"
                if isinstance(rec, TableRecording) else "holds no Gyroscope.csv (or GyroscopeUncalibrated.csv)")
        raise RoninError(what + (" with data" if rec.has(GYRO) else ""), path=path,
                         hint="Enable the gyroscope in Sensor Logger and export the recording again")
    if not present & {TOTAL, USER, ACC_RAW}:
        raise RoninError("holds no accelerometer " + ("records" if kind else "file") + " with data (TotalAcceleration, "
                         "Accelerometer + Gravity, or AccelerometerUncalibrated)", path=path,
                         hint="Enable the accelerometer and gravity in Sensor Logger and export again")
    gyro = _series(rec, gyro_file, ("x", "y", "z"))
    if gyro_file == GYRO_RAW:
        notes.append("gyro: GyroscopeUncalibrated.csv (no calibrated Gyroscope.csv)")
    used = [gyro]
    platform = "android"
    if TOTAL in present:
        platform, platform_note = _platform(rec)
        notes.append(platform_note)
        total = _series(rec, TOTAL, ("x", "y", "z"))
        accel_parts = [(total, 1.0)]
        notes.append("acceleration: TotalAcceleration.csv")
    elif USER in present and GRAVITY in present:
        platform, platform_note = _platform(rec)
        notes.append(platform_note)
        user, gravity = _series(rec, USER, ("x", "y", "z")), _series(rec, GRAVITY, ("x", "y", "z"))
        sign = -1.0 if platform == "ios" else 1.0
        accel_parts = [(user, sign), (gravity, sign)]
        notes.append("acceleration: Accelerometer.csv + Gravity.csv" +
                     (" (iOS sign: negated)" if platform == "ios" else ""))
    elif ACC_RAW in present:
        raw = _series(rec, ACC_RAW, ("x", "y", "z"))
        scale, platform, note = _raw_acceleration_units(raw.values, rec.where(ACC_RAW))
        accel_parts = [(_Series(raw.time_ns, raw.values * scale, raw.notes), 1.0)]
        notes.append(note)
    else:
        raise RoninError("has Accelerometer.csv (gravity removed) but no Gravity.csv or "
                         "TotalAcceleration.csv: this is linear acceleration", path=path,
                         hint="Enable the Gravity sensor (or Total Acceleration) in Sensor Logger")
    used += [s for s, _ in accel_parts]
    orientation_file = GAME_ORIENTATION if rec.has(GAME_ORIENTATION) else ORIENTATION
    orientation = _series(rec, orientation_file, QUAT_COLUMNS) if rec.has(orientation_file) else None
    if orientation_file == GAME_ORIENTATION:
        notes.append("orientation from GameOrientation.csv (Android's game rotation vector: no magnetometer)"
                     + (", not Orientation.csv" if rec.has(ORIENTATION) else ""))
    magnet = _series(rec, MAGNET, ("x", "y", "z")) if rec.has(MAGNET) else None
    if orientation is not None:
        used.append(orientation)
    else:
        notes.append("no Orientation.csv: the AHRS estimates the orientation")
    for series in used + ([magnet] if magnet is not None else []):
        notes += series.notes

    start = max(int(s.time_ns[0]) for s in used)
    end = min(int(s.time_ns[-1]) for s in used)
    keep = (gyro.time_ns >= start) & (gyro.time_ns <= end)
    if keep.sum() < 2:
        raise RoninError("the sensors' clocks do not overlap", path=path)
    t0_ns = int(gyro.time_ns[keep][0])
    t = (gyro.time_ns[keep] - t0_ns) * 1e-9

    def on_clock(series: _Series) -> np.ndarray:
        return interp_vectors(t, (series.time_ns - t0_ns) * 1e-9, series.values)

    acc = np.sum([sign * on_clock(series) for series, sign in accel_parts], axis=0)
    quat = None
    if orientation is not None:
        q = orientation.values / np.linalg.norm(orientation.values, axis=1, keepdims=True)
        quat = slerp_quats_wxyz(t, (orientation.time_ns - t0_ns) * 1e-9, q)
        if platform == "unknown":
            sign, sign_note = sign_from_orientation(quat, acc, path)
            acc = sign * acc
            platform = "android" if sign > 0 else "ios"
            notes.append(sign_note)
        try:
            quat, convention = orientation_convention(quat, acc, rec.where(orientation_file))
        except RoninError:
            # The app's "Standardise Units & Frames" setting gives iOS exports Android's sign: then
            # the un-negated acceleration is the one the orientation turns up. (Only for iOS: an
            # Android export always has Android's sign, and a world upside down with a negated
            # acceleration looks the same as this, so no guess is made there.)
            if platform != "ios" or not rec.has(USER):
                raise
            quat, convention = orientation_convention(quat, -acc, rec.where(orientation_file))
            acc = -acc
            notes.append("acceleration sign: Android's (a \"Standardise Units & Frames\" iOS export): the "
                         "iOS negation does not fit the orientation, the Android sign does")
        notes.append(convention)
    mag = on_clock(magnet) if magnet is not None else None
    notes += rec.notes
    if keep.sum() < gyro.time_ns.shape[0]:
        notes.append(f"trimmed to the {t[-1]:.1f} s all sensors cover")
    gyro_rad_s = gyro.values[keep].copy()
    if gyro_file == GYRO_RAW:
        gyro_rad_s, bias_note = remove_still_bias(t, gyro_rad_s, acc, GYRO_RAW)
        notes.append(bias_note)
    return ImuLog(source=path, format="sensor-logger", t0_s=t0_ns * 1e-9, time_s=t,
                  gyro_rad_s=gyro_rad_s, acc_m_s2=acc, quat_wxyz=quat, mag_uT=mag,
                  notes=tuple(notes))


def write_sensor_logger(log: ImuLog, out: str, platform: str, *, total_acceleration: bool = True,
                        world_to_device: bool = False, location: pd.DataFrame | None = None) -> str:
    """Write ``log`` in Sensor Logger's export layout: a folder, a zip (``out`` ends in ``.zip``),
    the JSON export (``.json``: one array of records, values as strings, as the app writes them) or
    the SQLite export (``.sqlite`` / ``.db``: one table per sensor); returns ``out``. For tests and
    examples: simulated walks in the app's layout.

    ``platform`` ``ios`` writes Accelerometer.csv + Gravity.csv with the inertial-force sign,
    ``android`` writes them with Android's sign and, with ``total_acceleration``, also
    TotalAcceleration.csv. ``world_to_device`` writes the inverse quaternion (the other
    convention, which the reader detects). Axis columns in the apps' ``z,y,x`` order.
    ``location``: a Location table (time ns, latitude, longitude, ...) to include.
    """
    if log.quat_wxyz is None:
        raise ValueError("write_sensor_logger needs a log with an orientation (for Gravity.csv)")
    rot = Rotation.from_quat(log.quat_wxyz, scalar_first=True)
    gravity = rot.inv().apply(np.array([0.0, 0.0, GRAVITY_M_S2]))   # Android sign: +z when flat
    user = log.acc_m_s2 - gravity
    sign = -1.0 if platform == "ios" else 1.0
    time_ns = np.round((log.t0_s + log.time_s) * 1e9).astype(np.int64)
    elapsed = log.time_s

    def frame(values: np.ndarray, names: tuple[str, ...]) -> pd.DataFrame:
        table = pd.DataFrame({"time": time_ns, "seconds_elapsed": elapsed})
        for i, name in enumerate(names):
            table[name] = values[:, i]
        return table

    xyz = lambda v: v[:, ::-1]  # noqa: E731 - written z,y,x as the app does
    tables = {GYRO: frame(xyz(log.gyro_rad_s), ("z", "y", "x")),
              USER: frame(xyz(sign * user), ("z", "y", "x")),
              GRAVITY: frame(xyz(sign * gravity), ("z", "y", "x")),
              METADATA: pd.DataFrame({"version": [3], "device name": ["simulated"],
                                      "recording time": ["1970-01-01_00-00-00"],
                                      "platform": [platform], "sampleRateMs": [10]})}
    if platform == "android" and total_acceleration:
        tables[TOTAL] = frame(xyz(log.acc_m_s2), ("z", "y", "x"))
    q = (rot.inv() if world_to_device else rot).as_quat(scalar_first=True)
    euler = (rot.inv() if world_to_device else rot).as_euler("ZXY")
    tables[ORIENTATION] = frame(np.column_stack([q[:, 3], q[:, 2], q[:, 1], q[:, 0], euler[:, 2], euler[:, 1],
                                                 euler[:, 0]]), ("qz", "qy", "qx", "qw", "roll", "pitch", "yaw"))
    if log.mag_uT is not None:
        tables[MAGNET] = frame(xyz(log.mag_uT), ("z", "y", "x"))
    if location is not None:
        tables[LOCATION] = location
    os.makedirs(os.path.dirname(os.path.abspath(out)) or ".", exist_ok=True)
    if out.endswith(".json"):
        records = []
        for name, table in tables.items():
            records += [{"sensor": name[:-4], **r} for r in table.astype(str).to_dict("records")]
        with open(out, "w", encoding="utf-8") as handle:
            json.dump(records, handle, indent=1)
    elif out.endswith((".sqlite", ".db")):
        if os.path.exists(out):
            os.remove(out)
        with contextlib.closing(sqlite3.connect(out)) as con:
            for name, table in tables.items():
                table.to_sql(name[:-4], con, index=False)
            con.commit()
    elif out.endswith(".zip"):
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
            for name, table in tables.items():
                archive.writestr(name, table.to_csv(index=False, float_format="%.12g" if name == LOCATION else "%.9g"))
    else:
        os.makedirs(out, exist_ok=True)
        for name, table in tables.items():
            with open(os.path.join(out, name), "w", encoding="utf-8", newline="") as handle:
                handle.write(table.to_csv(index=False, float_format="%.12g" if name == LOCATION else "%.9g"))
    return out
