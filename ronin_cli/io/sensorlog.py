"""SensorLog (the iOS app by Bernd Thomas) CSV exports: one wide table, one row per logged sample.

Each header cell names a quantity and its unit: ``loggingTime(txt)`` (the row's wall-clock time,
ISO 8601 with the UTC offset), ``accelerometerTimestamp_sinceReboot(s)``,
``accelerometerAccelerationX(G)``, ``gyroTimestamp_sinceReboot(s)``, ``gyroRotationX(rad/s)``,
``motionTimestamp_sinceReboot(s)``, ``motionRotationRateX(rad/s)``, ``motionUserAccelerationX(G)``,
``motionGravityX(G)``, ``motionQuaternionX(R)`` ... ``W(R)``, ``motionYaw(rad)``,
``motionMagneticFieldX(µT)``, ``locationTimestamp_since1970(s)``, ``locationLatitude(WGS84)``,
``locationHorizontalAccuracy(m)``, and many more (pedometer, battery...) that are not read. Which
columns exist depends on the sensors enabled in the app. Cells are matched by name (case and the
unit suffix aside), never by position; the separator may be a comma, semicolon, tab or ``|``.

The IMU source, in this order:
- **device motion** (Core Motion's fused output, on the one clock ``motionTimestamp_sinceReboot``):
  the bias-corrected rotation rate, user acceleration + gravity, and the attitude (quaternion, or
  else yaw / pitch / roll). Both accelerations carry iOS's inertial-force sign in g (a phone flat
  on a table reads gravity -z), so the Android-style specific force is ``-(user + gravity) * g``.
  Whether the quaternion rotates device -> world or the reverse is taken from the data (the one
  that turns the specific force up), as for Sensor Logger.
- else the **raw accelerometer** (g, the same sign: ``-acc * g``) and **raw gyroscope** (rad/s), each
  on its own timestamp, the accelerometer interpolated onto the gyro's clock; no orientation (the
  AHRS estimates it).

When the app logs faster than a sensor updates, a row repeats the sensor's last sample (the same
timestamp): each sensor's samples are its rows with a new timestamp. A unit in the header other
than g for an acceleration (``(m/s^2)``) is honoured; without a unit, the magnitude decides.

Clock: ``t0_s`` is UNIX seconds when ``loggingTime(txt)`` parses (the median offset between it and
the sensor clock over all rows), so the GPS columns (``locationTimestamp_since1970``, UNIX s) are on
the log's clock: the same file is its own ground truth for ``ronin evaluate --gt`` (``read_gps``).
"""

from __future__ import annotations

import os
import re

import numpy as np
import pandas as pd

from ronin_cli.core.gyro_bias import remove_still_bias
from ronin_cli.core.resample import interp_vectors
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2, GroundTruth, ImuLog
from ronin_cli.io.table import header_name, require_file

SEPARATORS = (",", ";", "\t", "|")
MOTION_TIME, ACC_TIME, GYRO_TIME = ("motiontimestamp_sincereboot", "accelerometertimestamp_sincereboot",
                                    "gyrotimestamp_sincereboot")
MOTION_GYRO = tuple(f"motionrotationrate{a}" for a in "xyz")
MOTION_USER = tuple(f"motionuseracceleration{a}" for a in "xyz")
MOTION_GRAVITY = tuple(f"motiongravity{a}" for a in "xyz")
MOTION_QUAT = tuple(f"motionquaternion{a}" for a in "wxyz")
MOTION_EULER = ("motionyaw", "motionpitch", "motionroll")
MOTION_MAG = tuple(f"motionmagneticfield{a}" for a in "xyz")
RAW_ACC = tuple(f"accelerometeracceleration{a}" for a in "xyz")
RAW_GYRO = tuple(f"gyrorotation{a}" for a in "xyz")
LOGGING_TIME = "loggingtime"
GPS_TIME, GPS_LAT, GPS_LON, GPS_ACCURACY = ("locationtimestamp_since1970", "locationlatitude",
                                            "locationlongitude", "locationhorizontalaccuracy")


def _base(cell: str) -> str:
    """A header cell without its unit: ``accelerometerAccelerationX(G)`` -> ``accelerometeraccelerationx``."""
    return header_name(cell).split("(")[0].strip()


def _separator(line: str) -> str | None:
    """The separator under which ``line`` is a SensorLog header, or None."""
    for sep in SEPARATORS:
        names = {_base(c) for c in line.split(sep)}
        if (names & {GYRO_TIME, MOTION_TIME}) and (names & {RAW_ACC[0], MOTION_USER[0], RAW_GYRO[0]}):
            return sep
    return None


def looks_like_sensorlog(path: str) -> bool:
    """A text file whose first line is a SensorLog header (a sensor timestamp and an IMU column)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(16384).decode("utf-8-sig", errors="replace")
    except OSError:
        return False
    line = head.splitlines()[0] if head else ""
    return _separator(line) is not None


NUMERIC = (MOTION_TIME, *MOTION_GYRO, *MOTION_USER, *MOTION_GRAVITY, *MOTION_QUAT, *MOTION_EULER, *MOTION_MAG,
           ACC_TIME, *RAW_ACC, GYRO_TIME, *RAW_GYRO, GPS_TIME, GPS_LAT, GPS_LON, GPS_ACCURACY)


class _Table:
    """The export's columns this reader knows, by base name: numbers as float64 (NaN where a row
    has no sample), ``loggingTime`` as text. The dozens of other columns are never parsed."""

    def __init__(self, path: str):
        from ronin_cli.io.table import cut_short_cells, cut_short_note, first_line

        require_file(path)
        header = first_line(path).lstrip("\ufeff")
        sep = _separator(header)
        if sep is None:
            raise RoninError("is not a SensorLog export (no sensor timestamp and IMU columns in the header)",
                             path=path)
        self.path, self.notes = path, []
        self.columns: dict[str, str] = {}
        for cell in header.split(sep):
            self.columns.setdefault(_base(cell), cell)
        numeric = [self.columns[n] for n in NUMERIC if n in self.columns]
        options = {"sep": sep, "skipinitialspace": True, "encoding": "utf-8-sig", "encoding_errors": "replace"}
        rows = None
        cut = cut_short_cells(path, sep)
        if cut is not None:
            # a logger stopped mid-write: the last line's cells may be cut mid-number
            with open(path, "rb") as handle:
                rows = sum(1 for line in handle if line.strip()) - 2
            self.notes.append(cut_short_note(cut))
        try:
            frame = pd.read_csv(path, usecols=numeric, dtype=np.float64, nrows=rows, **options)
        except ValueError:       # a cell that is not a number: find it to name it
            frame = pd.read_csv(path, usecols=numeric, dtype=str, keep_default_na=False, nrows=rows, **options)
            values = frame.apply(lambda column: pd.to_numeric(column.str.strip(), errors="coerce"))
            text = values.isna().to_numpy() & (frame.apply(lambda column: column.str.strip()) != "").to_numpy()
            row, col = (int(v[0]) for v in np.nonzero(text)) if text.any() else (0, 0)
            raise RoninError(f"non-numeric value {frame.iat[row, col].strip()!r} in column '{frame.columns[col]}' "
                             f"at data row {row + 1}", path=path, hint="Every sensor cell must be a number") from None
        except pd.errors.ParserError as exc:
            raise RoninError(f"cannot parse as CSV ({str(exc).splitlines()[0]})", path=path) from None
        self.frame = frame
        self.logging_time = None
        if LOGGING_TIME in self.columns:
            self.logging_time = pd.read_csv(path, usecols=[self.columns[LOGGING_TIME]], dtype=str,
                                            keep_default_na=False, nrows=rows, **options).iloc[:, 0].str.strip()

    def has(self, *names: str) -> bool:
        return all(n in self.columns for n in names)

    def unit(self, name: str) -> str:
        cell = header_name(self.columns[name])
        return cell.split("(", 1)[1].rstrip(")").strip() if "(" in cell else ""

    def numbers(self, names: tuple[str, ...]) -> np.ndarray:
        """(rows, len(names)) float64; NaN where a row has no sample."""
        return self.frame[[self.columns[n] for n in names]].to_numpy(dtype=np.float64)


def _samples(table: _Table, time_name: str, names: tuple[str, ...],
             what: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(time_s (N,), values (N, C), notes): the rows that carry a new sample of one sensor."""
    data = table.numbers((time_name, *names))
    usable = np.isfinite(data).all(axis=1)
    if usable.sum() < 2:
        raise RoninError(f"has {int(usable.sum())} row(s) with a {what} sample", path=table.path,
                         hint="Enable that sensor in SensorLog and record again")
    notes = []
    if not usable.all():
        notes.append(f"{what}: {int((~usable).sum())} row(s) without a sample skipped")
    data = data[usable]
    new = np.concatenate([[True], np.diff(data[:, 0]) != 0])
    if not new.all():
        notes.append(f"{what}: {int((~new).sum())} repeated sample(s) dropped (the app logged faster than "
                     f"the sensor updated)")
    data = data[new]
    back = np.nonzero(np.diff(data[:, 0]) < 0)[0]
    if back.size:
        raise RoninError(f"{what} timestamps go backwards (at its sample {int(back[0]) + 2})", path=table.path,
                         hint="Sort the rows by time")
    return data[:, 0], data[:, 1:], notes


def _acc_scale(table: _Table, name: str, values: np.ndarray, what: str) -> tuple[float, str | None]:
    """Metres per second squared per unit of an acceleration column, from its header unit, else its size."""
    unit = table.unit(name)
    if unit == "g":
        return GRAVITY_M_S2, None
    if unit in ("m/s^2", "m/s2", "m/s²"):
        return 1.0, None
    norm = float(np.median(np.linalg.norm(values, axis=1)))
    if norm > 3.0:
        return 1.0, f"{what}: no unit in the header; read as m/s^2 (median magnitude {norm:.1f})"
    return GRAVITY_M_S2, f"{what}: no unit in the header; read as g (median magnitude {norm:.2f})"


def _unix_offset_s(table: _Table, time_name: str) -> tuple[float, str]:
    """(UNIX seconds minus sensor-clock seconds, note), from ``loggingTime(txt)``; 0 without it."""
    if table.logging_time is None:
        return 0.0, "clock: seconds since the phone's reboot (no loggingTime column: GPS cannot be paired)"
    text = table.logging_time
    stamps = pd.to_datetime(text, utc=True, errors="coerce", format="ISO8601")
    sensor = table.numbers((time_name,))[:, 0]
    unix = (stamps - pd.Timestamp(0, tz="UTC")).dt.total_seconds().to_numpy(dtype=np.float64)
    ok = np.isfinite(unix) & np.isfinite(sensor)
    if ok.sum() < 2:
        return 0.0, "clock: seconds since the phone's reboot (loggingTime does not parse: GPS cannot be paired)"
    offset = float(np.median(unix[ok] - sensor[ok]))
    note = "clock: UNIX time from loggingTime (median offset to the sensor clock)"
    first = text.iloc[int(np.argmax(ok))]
    if not first.endswith("Z") and not re.search(r"[+-]\d\d:?\d\d$", first):
        note += "; its times carry no UTC offset and are read as UTC (GPS pairing is off by the time zone if not)"
    return offset, note


def read_sensorlog(path: str) -> ImuLog:
    """Read a SensorLog CSV export (see the module docstring)."""
    table = _Table(path)
    notes = ["SensorLog export (iOS)", *table.notes]
    quat = mag = None
    if table.has(MOTION_TIME, *MOTION_GYRO, *MOTION_USER, *MOTION_GRAVITY):
        attitude = MOTION_QUAT if table.has(*MOTION_QUAT) else MOTION_EULER if table.has(*MOTION_EULER) else ()
        magnet = MOTION_MAG if table.has(*MOTION_MAG) else ()
        names = (*MOTION_GYRO, *MOTION_USER, *MOTION_GRAVITY, *attitude, *magnet)
        t, values, sample_notes = _samples(table, MOTION_TIME, names, "device motion")
        notes.append("source: device motion (Core Motion's rotation rate, user acceleration + gravity, attitude)")
        notes += sample_notes
        scale, unit_note = _acc_scale(table, MOTION_USER[0], values[:, 3:6] + values[:, 6:9], "device motion")
        gyro = values[:, 0:3]
        acc = -(values[:, 3:6] + values[:, 6:9]) * scale
        notes.append("acceleration: -(user + gravity), iOS sign" + (" x g" if scale != 1.0 else ""))
        if attitude == MOTION_QUAT:
            quat = values[:, 9:13] / np.linalg.norm(values[:, 9:13], axis=1, keepdims=True)
        elif attitude == MOTION_EULER:
            from ronin_cli.io.oxiod import iphone_attitude_to_quat_wxyz

            yaw, pitch, roll = values[:, 9], values[:, 10], values[:, 11]
            quat = iphone_attitude_to_quat_wxyz(roll, pitch, yaw)
            notes.append("orientation: from yaw / pitch / roll (no quaternion columns)")
        else:
            notes.append("no attitude columns: the AHRS estimates the orientation")
        if magnet:
            mag = values[:, -3:]
        time_name = MOTION_TIME
    elif table.has(GYRO_TIME, *RAW_GYRO, ACC_TIME, *RAW_ACC):
        t, gyro, gyro_notes = _samples(table, GYRO_TIME, RAW_GYRO, "gyroscope")
        t_acc, acc_raw, acc_notes = _samples(table, ACC_TIME, RAW_ACC, "accelerometer")
        notes.append("source: raw accelerometer and gyroscope (no device-motion columns); the AHRS "
                     "estimates the orientation")
        notes += gyro_notes + acc_notes
        scale, unit_note = _acc_scale(table, RAW_ACC[0], acc_raw, "accelerometer")
        keep = (t >= t_acc[0]) & (t <= t_acc[-1])
        if keep.sum() < 2:
            raise RoninError("the accelerometer's and the gyroscope's timestamps do not overlap", path=path)
        if not keep.all():
            notes.append(f"trimmed to the {t[keep][-1] - t[keep][0]:.1f} s both sensors cover")
        t, gyro = t[keep], gyro[keep]
        acc = -interp_vectors(t, t_acc, acc_raw) * scale
        notes.append("acceleration: -accelerometer, iOS sign" + (" x g" if scale != 1.0 else ""))
        gyro, bias_note = remove_still_bias(t, gyro, acc, "gyroRotation (Core Motion's raw gyro)")
        notes.append(bias_note)
        time_name = GYRO_TIME
    else:
        have = ", ".join(sorted(table.columns)[:12])
        raise RoninError("has neither the device-motion columns (motionTimestamp_sinceReboot, motionRotationRate, "
                         "motionUserAcceleration, motionGravity) nor the raw accelerometer and gyroscope "
                         f"columns with their timestamps (found {have}...)", path=path,
                         hint="Enable Device Motion (or Accelerometer and Gyroscope) in SensorLog")
    if unit_note:
        notes.append(unit_note)
    if quat is not None:
        from ronin_cli.io.sensor_logger import orientation_convention

        quat, convention = orientation_convention(
            quat, acc, path, hint="SensorLog writes accelerations in g with iOS's sign (a phone flat on a table "
                                  "reads gravity -z); was the file converted? Or use --orientation ahrs")
        notes.append(convention)
    offset_s, clock_note = _unix_offset_s(table, time_name)
    notes.append(clock_note)
    return ImuLog(source=path, format="sensorlog", t0_s=offset_s + float(t[0]), time_s=t - t[0],
                  gyro_rad_s=np.ascontiguousarray(gyro), acc_m_s2=np.ascontiguousarray(acc),
                  quat_wxyz=quat, mag_uT=mag, notes=tuple(notes))


def read_gps(path: str, max_accuracy_m: float) -> tuple[float, GroundTruth]:
    """(UNIX t0 s, GPS ground truth in east-north metres) from a SensorLog export's location columns."""
    from ronin_cli.io.gps import fixes_to_ground_truth

    table = _Table(path)
    if not table.has(GPS_TIME, GPS_LAT, GPS_LON):
        raise RoninError("holds no GPS columns (locationTimestamp_since1970, locationLatitude, locationLongitude)",
                         path=path, hint="Enable Location in SensorLog, or pass another ground truth")
    names = (GPS_TIME, GPS_LAT, GPS_LON) + ((GPS_ACCURACY,) if table.has(GPS_ACCURACY) else ())
    data = table.numbers(names)
    # rows before the first fix carry zeros (or nothing) in the location columns
    data = data[(data[:, 0] > 0) & ~((data[:, 1] == 0) & (data[:, 2] == 0))]
    accuracy = data[:, 3] if data.shape[1] > 3 else None
    return fixes_to_ground_truth(path, data[:, 0], data[:, 1], data[:, 2], accuracy, max_accuracy_m)


def write_sensorlog(log: ImuLog, path: str, *, device_motion: bool = True, rows_per_sample: int = 1,
                    gps: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                    boot_unix_s: float | None = None, sep: str = ",") -> str:
    """Write ``log`` as a SensorLog CSV export; for tests and examples (simulated walks in the
    app's layout). ``device_motion`` writes the motion columns (quaternion device -> world), else
    the raw accelerometer and gyroscope; ``rows_per_sample`` repeats each sample on that many rows
    (the app logging faster than the sensor); ``gps`` is (UNIX s, latitude, longitude) fixes, each
    written on the rows from its time on; ``boot_unix_s`` is the UNIX time of the sensor clock's zero
    (default: 5,000 s before the log's start)."""
    from scipy.spatial.transform import Rotation

    unix = log.t0_s + log.time_s
    since_boot = np.char.mod("%.6f", unix - (log.t0_s - 5000.0 if boot_unix_s is None else boot_unix_s))
    table: dict[str, np.ndarray] = {}
    local = pd.to_datetime(unix + 3600.0, unit="s")        # the app writes local time with its offset
    table["loggingTime(txt)"] = (local.strftime("%Y-%m-%dT%H:%M:%S.%f").str[:-3] + "+01:00").to_numpy()
    table["loggingSample(N)"] = np.arange(unix.shape[0])
    table["identifierForVendor(txt)"] = np.full(unix.shape[0], "SIMULATED-0000")
    if gps is not None:
        g_t, g_lat, g_lon = gps
        index = np.clip(np.searchsorted(g_t, unix, side="right") - 1, 0, None)
        table["locationTimestamp_since1970(s)"] = np.char.mod("%.3f", g_t[index])
        table["locationLatitude(WGS84)"] = np.char.mod("%.9f", g_lat[index])
        table["locationLongitude(WGS84)"] = np.char.mod("%.9f", g_lon[index])
        table["locationHorizontalAccuracy(m)"] = np.full(unix.shape[0], 5.0)
    if device_motion:
        if log.quat_wxyz is None:
            raise ValueError("device motion needs a log with an orientation (for the gravity columns)")
        rot = Rotation.from_quat(log.quat_wxyz, scalar_first=True)
        gravity = rot.inv().apply(np.array([0.0, 0.0, GRAVITY_M_S2]))   # Android sign
        user = log.acc_m_s2 - gravity
        table["motionTimestamp_sinceReboot(s)"] = since_boot
        yaw, pitch, roll = rot.as_euler("ZXY").T
        table["motionYaw(rad)"], table["motionRoll(rad)"], table["motionPitch(rad)"] = yaw, roll, pitch
        for i, a in enumerate("XYZ"):
            table[f"motionRotationRate{a}(rad/s)"] = log.gyro_rad_s[:, i]
        for i, a in enumerate("XYZ"):
            table[f"motionUserAcceleration{a}(G)"] = -user[:, i] / GRAVITY_M_S2
        table["motionAttitudeReferenceFrame(txt)"] = np.full(unix.shape[0], "XArbitraryCorrectedZVertical")
        q = log.quat_wxyz
        for i, a in enumerate("XYZW"):
            table[f"motionQuaternion{a}(R)"] = q[:, (i + 1) % 4]
        for i, a in enumerate("XYZ"):
            table[f"motionGravity{a}(G)"] = -gravity[:, i] / GRAVITY_M_S2
    else:
        table["accelerometerTimestamp_sinceReboot(s)"] = since_boot
        for i, a in enumerate("XYZ"):
            table[f"accelerometerAcceleration{a}(G)"] = -log.acc_m_s2[:, i] / GRAVITY_M_S2
        table["gyroTimestamp_sinceReboot(s)"] = since_boot
        for i, a in enumerate("XYZ"):
            table[f"gyroRotation{a}(rad/s)"] = log.gyro_rad_s[:, i]
    table["batteryLevel(R)"] = np.full(unix.shape[0], 0.8)
    frame = pd.DataFrame(table)
    if rows_per_sample > 1:
        frame = frame.loc[frame.index.repeat(rows_per_sample)].reset_index(drop=True)
        frame["loggingSample(N)"] = np.arange(len(frame))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    frame.to_csv(path, index=False, sep=sep, float_format="%.9g")
    return path
