"""Readers (one per input format, each returning :class:`ImuLog`) and writers.

``read_log`` detects the format from the content; ``--format`` forces one.
"""

from __future__ import annotations

import os
import zipfile

import numpy as np

from ronin_cli.choices import LOG_FORMATS as _CHOICES
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GroundTruth, ImuLog
from ronin_cli.io.getsensordata import looks_like_getsensordata, read_getsensordata, waypoints
from ronin_cli.io.gps import DEFAULT_MAX_ACCURACY_M, read_location_csv
from ronin_cli.io.indoor_location import looks_like_indoor_location, read_indoor_location
from ronin_cli.io.indoor_location import waypoints as indoor_waypoints
from ronin_cli.io.mapped_csv import PREFIX as COLUMNS_PREFIX
from ronin_cli.io.mapped_csv import read_mapped_csv
from ronin_cli.io.oxiod import read_oxiod, read_oxiod_ground_truth
from ronin_cli.io.phyphox import location_beside_start, looks_like_phyphox, read_phyphox, read_phyphox_location
from ronin_cli.io.ronin_csv import GT_COLUMNS, IMU_COLUMNS, read_ground_truth_csv, read_ronin_csv, read_trajectory_csv
from ronin_cli.io.ronin_hdf5 import HDF5_MAGIC, read_ronin_hdf5
from ronin_cli.io.sensor_logger import (
    looks_like_sensor_logger,
    looks_like_sensor_logger_export,
    read_location,
    read_sensor_logger,
)
from ronin_cli.io.sensor_logger_exports import is_sqlite, sqlite_tables
from ronin_cli.io.sensorlog import looks_like_sensorlog, read_gps, read_sensorlog
from ronin_cli.io.table import first_line, header_name, require_file
from ronin_cli.io.trajectory_formats import looks_like_euroc, looks_like_tum, read_euroc, read_tum
from ronin_cli.io.validate import validate_log

READERS = {"ronin-csv": read_ronin_csv, "ronin-hdf5": read_ronin_hdf5, "oxiod": read_oxiod,
           "sensor-logger": read_sensor_logger, "phyphox": read_phyphox,
           "getsensordata": read_getsensordata, "sensorlog": read_sensorlog,
           "indoor-location": read_indoor_location}
LOG_FORMATS = tuple(READERS)
assert LOG_FORMATS == _CHOICES, "ronin_cli.choices.LogFormat must list every reader"
SUPPORTED = ("ronin CSV (header time_s,gyro_x,...,acc_z[,qw,qx,qy,qz]), RoNIN HDF5 (data.hdf5), "
             "OxIOD (imuN.csv or its folder), Sensor Logger (export folder, .zip, JSON or SQLite) or phyphox "
             "(export folder or .zip), "
             "GetSensorData (logfile .txt), SensorLog (iOS app, its CSV export), Indoor Location "
             "Competition 2.0 (path_data_files/*.txt)")


def detect_format(path: str) -> str:
    """Name of the reader for ``path``, judged from its content (not its extension)."""
    if not os.path.exists(path):
        raise RoninError("file not found", path=path, hint="Check the path")
    if os.path.isdir(path):
        if os.path.exists(os.path.join(path, "data.hdf5")):
            return "ronin-hdf5"
        if any(n.startswith("imu") and n.endswith(".csv") for n in os.listdir(path)):
            return "oxiod"
        if looks_like_sensor_logger(path) and not looks_like_phyphox(path):
            return "sensor-logger"
        if looks_like_phyphox(path):
            return "phyphox"
        raise RoninError("folder holds none of data.hdf5 (RoNIN), imuN.csv (OxIOD), Gyroscope.csv + "
                         "an accelerometer file (Sensor Logger, phyphox)", path=path)
    require_file(path)
    with open(path, "rb") as handle:
        magic = handle.read(8)
    if magic == HDF5_MAGIC:
        return "ronin-hdf5"
    if looks_like_getsensordata(path):
        return "getsensordata"
    if looks_like_indoor_location(path):
        return "indoor-location"
    if looks_like_sensor_logger_export(path):
        return "sensor-logger"
    if magic[:6] == b"SQLite":
        tables = sqlite_tables(path)     # raises for a damaged database
        listed = ", ".join(tables[:12]) or "none"
        raise RoninError(f"is an SQLite database without a Gyroscope table (tables: {listed}), not an IMU log",
                         path=path,
                         hint="A Sensor Logger SQLite export needs the gyroscope enabled; other databases: "
                              "export the recording as CSV")
    if magic.lstrip()[:1] in (b"[", b"{"):
        raise RoninError("is a JSON file whose records name no sensor, not an IMU log the runtime reads",
                         path=path, hint="Sensor Logger's JSON export is an array of records "
                                         '{"sensor": "Gyroscope", "time": ..., ...}; '
                                         f"supported: {SUPPORTED}")
    if magic[:2] == b"\x1f\x8b":
        raise RoninError("is gzip-compressed", path=path,
                         hint="Decompress it first (gunzip -k FILE) and pass the file inside")
    if magic[:4] == b"PK\x03\x04":
        if not zipfile.is_zipfile(path):
            raise RoninError("is a damaged zip file (cut short or corrupted: no central directory)", path=path,
                             hint="Export or copy the recording again")
        if looks_like_sensor_logger(path) and not looks_like_phyphox(path):
            return "sensor-logger"
        if looks_like_phyphox(path):
            return "phyphox"
        raise RoninError("is a zip file without Gyroscope.csv and an accelerometer file", path=path,
                         hint="Supported zips: Sensor Logger and phyphox exports")
    if looks_like_sensorlog(path):
        return "sensorlog"
    line = first_line(path).strip()
    cells = [header_name(c) for c in line.split(",")]
    if "gyro_x" in cells or "acc_x" in cells:
        return "ronin-csv"
    if line and all(_is_number(c) for c in cells) and len(cells) in (10, 16):
        return "oxiod"
    if "x_m" in cells and "y_m" in cells:
        raise RoninError("is a ground-truth or trajectory file (time_s,x_m,y_m), not an IMU log",
                         path=path, hint="Pass it to `ronin evaluate` with --gt, or as its PRED argument")
    for sep, name in ((";", "semicolons"), ("\t", "tabs")):
        if sep in line and {"gyro_x", "acc_x"} & {header_name(c) for c in line.split(sep)}:
            raise RoninError(f"a ronin CSV separated by {name}, not commas", path=path,
                             hint="Save it with commas between the cells (and points as decimal marks)")
    if looks_like_tum(path) or looks_like_euroc(path):
        raise RoninError("is a trajectory or ground truth (TUM or EuRoC), not an IMU log", path=path,
                         hint="Pass it to `ronin evaluate` with --gt, or as its PRED argument")
    if line.startswith("#"):
        raise RoninError(f"the first line is a comment ({line[:60]!r}), not a header", path=path,
                         hint=f"Remove the comment lines above the header row ({','.join(IMU_COLUMNS)}...)")
    if line and not all(_is_number(c) for c in cells):
        # A header row, but not ours: tell the user which columns are expected.
        raise RoninError(
            f"unknown format: header row '{line[:80]}' lacks the ronin CSV columns",
            path=path, hint=f"Expected a header with {','.join(IMU_COLUMNS)}[,qw,qx,qy,qz], "
            f"or use --format ({', '.join(LOG_FORMATS)}), or map this file's columns with --columns "
            "(e.g. 'time=ts:ms; gyro=gx,gy,gz:deg/s; acc=ax,ay,az:g')")
    raise RoninError("unknown format", path=path,
                     hint=f"Supported: {SUPPORTED}; force one with --format")


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def read_log(path: str, fmt: str | None = None, *, max_gap_s: float = 1.0) -> ImuLog:
    """Read and validate an IMU log.

    Args:
        path: a file or sequence folder.
        fmt: one of ``LOG_FORMATS``, ``"columns=" + MAP`` (a ``--columns`` map, see
            :mod:`ronin_cli.io.mapped_csv`), or None to detect from the content.
        max_gap_s: longer gaps between samples are an error; shorter ones are interpolated later.
    """
    if fmt and fmt.startswith(COLUMNS_PREFIX):     # --columns: the user's column map
        try:
            return validate_log(read_mapped_csv(path, fmt[len(COLUMNS_PREFIX):]), max_gap_s=max_gap_s)
        except RoninError as exc:
            fix = {"like deg/s": "Give the gyro's unit in --columns (gyro=X,Y,Z:deg/s)",
                   "units of g": "Give the acceleration's unit in --columns (acc=X,Y,Z:g)",
                   "not seconds": "Give the time's unit in --columns (time=COL:ms, :us or :ns)"}
            hint = next((h for key, h in fix.items() if key in exc.detail), None)
            if hint is None:
                raise
            raise RoninError(exc.detail, path=exc.path, hint=hint) from None
    fmt = fmt or detect_format(path)
    if fmt not in READERS:
        raise RoninError(f"unknown format '{fmt}'", hint=f"Choose one of {', '.join(LOG_FORMATS)}")
    log = READERS[fmt](path)
    return validate_log(log, max_gap_s=max_gap_s)


def read_ground_truth(path: str, gps_max_accuracy_m: float = DEFAULT_MAX_ACCURACY_M) -> tuple[float, GroundTruth]:
    """Read ground truth alone: returns (absolute t0 of its clock, GroundTruth relative to it).

    Accepts a ground-truth CSV (``time_s,x_m,y_m[,z_m]``), a TUM or EuRoC trajectory, an app's GPS
    ``Location.csv`` (Sensor Logger, phyphox: local east-north metres, fixes worse than
    ``gps_max_accuracy_m`` dropped), a SensorLog export (its location columns, the same rule), a
    GetSensorData logfile (its POSI waypoints), an Indoor Location Competition trace (its
    TYPE_WAYPOINT lines), a RoNIN HDF5 file or folder with ``pose/``, an
    OxIOD sequence folder, or an OxIOD ``viN/tangoN/handN.csv`` (on the clock of the ``imuN.csv``
    beside it, when there is one).
    """
    if not os.path.exists(path):
        raise RoninError("file not found", path=path, hint="Check the path")
    if looks_like_phyphox(path):                           # an app recording: its GPS fixes
        return read_phyphox_location(path, gps_max_accuracy_m)
    if is_sqlite(path) or looks_like_sensor_logger_export(path) or looks_like_sensor_logger(path):
        return read_location(path, gps_max_accuracy_m)
    if not os.path.isdir(path):
        require_file(path)
        with open(path, "rb") as handle:
            is_hdf5 = handle.read(8) == HDF5_MAGIC
        if not is_hdf5:
            if looks_like_getsensordata(path):
                return waypoints(path)
            if looks_like_indoor_location(path):
                return indoor_waypoints(path)
            if looks_like_euroc(path):
                return read_euroc(path)
            if looks_like_tum(path):
                return read_tum(path)
            if looks_like_sensorlog(path):
                return read_gps(path, gps_max_accuracy_m)
            line = first_line(path)
            cells = [header_name(c) for c in line.replace(";", ",").replace("\t", ",").split(",")]
            if any(c.startswith("latitude") for c in cells):
                return location_beside_start(path, *read_location_csv(path, max_accuracy_m=gps_max_accuracy_m))
            if "x_m" in cells or "time_s" in cells:
                return read_ground_truth_csv(path)
            if len(cells) == 9 and all(_is_number(c) for c in cells):
                return _oxiod_ground_truth_alone(path)
            raise RoninError("unknown ground-truth format", path=path,
                             hint=f"Expected a CSV with header {','.join(GT_COLUMNS)}[,z_m], TUM, EuRoC, a "
                             "Location.csv (GPS), a GetSensorData logfile or SensorLog export, a RoNIN data.hdf5 with "
                             "pose/tango_pos, or an OxIOD sequence")
    log = read_log(path)
    if log.ground_truth is None:
        problem = log.ground_truth_problem()
        if problem:
            raise RoninError(f"its ground truth is unusable: {problem}", path=path)
        raise RoninError("holds no ground truth", path=path,
                         hint="RoNIN HDF5 needs pose/tango_pos; OxIOD needs viN/tangoN/handN.csv")
    return log.t0_s, log.ground_truth


def _oxiod_ground_truth_alone(path: str) -> tuple[float, GroundTruth]:
    """An OxIOD ground-truth file: its rows belong to the IMU rows of ``imuN.csv`` beside it, so
    that file gives the clock (UNIX seconds on the office floors); without it, row / 100 Hz."""
    import re

    match = re.search(r"(\d+)\.csv$", os.path.basename(path))
    imu = os.path.join(os.path.dirname(os.path.abspath(path)), f"imu{match.group(1)}.csv") if match else ""
    if imu and os.path.exists(imu):
        log = read_oxiod(imu)
        if log.ground_truth is not None:
            return log.t0_s, log.ground_truth
    return 0.0, read_oxiod_ground_truth(path)


def read_trajectory(path: str) -> tuple[np.ndarray, np.ndarray, str] | None:
    """(absolute times (N,), positions (N, 2), note) of a trajectory file (``ronin predict``'s CSV
    or TUM), or None when ``path`` is not one (an IMU log, to be predicted first)."""
    if not os.path.isfile(path):
        return None
    if looks_like_tum(path):
        t0, tum = read_tum(path)
        return t0 + tum.time_s, tum.pos_m[:, :2], "trajectory read as TUM"
    cells = [header_name(c) for c in first_line(path).split(",")]
    if "x_m" in cells and "gyro_x" not in cells:
        time_s, xy = read_trajectory_csv(path)
        return time_s, xy, "trajectory read as ronin CSV"
    return None


__all__ = ["LOG_FORMATS", "detect_format", "read_ground_truth", "read_log", "read_trajectory"]
