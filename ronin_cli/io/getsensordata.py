"""GetSensorData logfiles (the Android app of the IPIN smartphone competition tracks).

One text file; ``%`` lines are comments; every other line is ``TAG;fields...``:

- ``ACCE;AppTimestamp;SensorTimestamp;x;y;z;accuracy`` (m/s^2, gravity included, Android sign)
- ``GYRO;...`` (rad/s), ``MAGN;...`` (µT)
- ``AHRS;AppTimestamp;SensorTimestamp;pitch;roll;yaw (deg);q2;q3;q4;accuracy``: Android's
  rotation vector, the vector part (x, y, z) of the device -> world quaternion (w from the unit
  norm); checked against gravity like every orientation
- ``POSI;Timestamp;counter;latitude;longitude;floor;building``: ground-truth waypoints

Two clocks: ``AppTimestamp`` (seconds since logging started, common to every line and the one
POSI uses) and ``SensorTimestamp`` (each sensor's own, jitter-free). Samples are placed on the app
clock by their sensor timestamps plus the median offset between the two clocks of that sensor.
The gyroscope's samples are the log's clock; the others are interpolated onto it.
"""

from __future__ import annotations

import os

import numpy as np

from ronin_cli.core.resample import interp_vectors, slerp_quats_wxyz
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GroundTruth, ImuLog
from ronin_cli.io.gps import latlon_to_east_north_m

TAGS = ("ACCE", "GYRO", "MAGN", "AHRS", "POSI", "GNSS", "PRES", "LIGH", "PROX", "SOUN", "WIFI",
        "BLUE", "BLE4", "RFID", "IMUX", "IMUL", "IMUI", "HUMI", "TEMP")


def looks_like_getsensordata(path: str) -> bool:
    """A text file whose first data line starts with one of the app's tags."""
    if not os.path.isfile(path):
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            for _ in range(200):
                line = handle.readline()
                if not line:
                    return False
                line = line.strip()
                if not line or line.startswith("%"):
                    continue
                return line.split(";", 1)[0] in TAGS
    except OSError:
        return False
    return False


def _lines(path: str) -> dict[str, list[str]]:
    with open(path, encoding="utf-8", errors="replace") as handle:
        text = handle.read()
    out: dict[str, list[str]] = {}
    for line in text.splitlines():
        if not line or line[0] == "%":
            continue
        tag = line[:4]
        if tag in ("ACCE", "GYRO", "MAGN", "AHRS", "POSI"):
            out.setdefault(tag, []).append(line)
    return out


def _table(lines: list[str], columns: int, path: str, tag: str, notes: list[str] | None = None) -> np.ndarray:
    """(N, columns) float64 of the lines' fields after the tag (extra fields ignored); lines too
    short or not numeric are skipped, counted in ``notes``."""
    rows = [parts[1:1 + columns] for parts in (line.split(";") for line in lines) if len(parts) > columns]
    try:
        values = np.array(rows, dtype=np.float64).reshape(-1, columns)
    except ValueError:  # a malformed line somewhere: parse row by row
        good = []
        for row in rows:
            try:
                good.append([float(v) for v in row])
            except ValueError:
                continue
        values = np.array(good, dtype=np.float64).reshape(-1, columns)
    values = values[np.isfinite(values).all(axis=1)]
    if values.shape[0] < 2:
        raise RoninError(f"has {values.shape[0]} readable {tag} line(s)", path=path)
    skipped = len(lines) - values.shape[0]
    if skipped and notes is not None:
        notes.append(f"skipped {skipped} malformed {tag} line(s) of {len(lines)} (too short or not numbers)")
    return values


def _on_app_clock(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(app-clock seconds (N,), rows (N, C)) of one sensor's samples, ordered by their sensor
    timestamps (column 1) and placed by the median app - sensor offset (an app timestamp is when
    the app read the sample: jittery); repeated sensor timestamps are dropped."""
    values = values[np.argsort(values[:, 1], kind="stable")]
    values = values[np.concatenate([[True], np.diff(values[:, 1]) > 0])]
    offset = float(np.median(values[:, 0] - values[:, 1]))
    return values[:, 1] + offset, values


def read_getsensordata(path: str) -> ImuLog:
    """Read a GetSensorData logfile (see the module docstring); POSI lines become its ground truth."""
    groups = _lines(path)
    for tag in ("ACCE", "GYRO"):
        if tag not in groups:
            raise RoninError(f"has no {tag} lines", path=path,
                             hint="Enable the accelerometer and gyroscope in GetSensorData")
    notes = ["GetSensorData logfile", "sensor timestamps mapped onto the app clock (median offset)"]
    gyro = _table(groups["GYRO"], 5, path, "GYRO", notes)
    acc = _table(groups["ACCE"], 5, path, "ACCE", notes)
    t_gyro, gyro = _on_app_clock(gyro)
    t_acc, acc = _on_app_clock(acc)
    series = [(t_acc, acc)]
    quat_src = None
    if "AHRS" in groups:
        ahrs = _table(groups["AHRS"], 8, path, "AHRS", notes)
        t_ahrs, ahrs = _on_app_clock(ahrs)
        vec = ahrs[:, 5:8]
        w = np.sqrt(np.clip(1.0 - np.sum(vec ** 2, axis=1), 0.0, None))
        quat_src = (t_ahrs, np.column_stack([w, vec]))
        series.append(quat_src)
        notes.append("orientation: AHRS lines (Android rotation vector, magnetometer-referenced)")
    start = max(t_gyro[0], *(s[0][0] for s in series))
    end = min(t_gyro[-1], *(s[0][-1] for s in series))
    inside = (t_gyro >= start) & (t_gyro <= end)
    if inside.sum() < 2:
        raise RoninError("the sensors' clocks do not overlap", path=path)
    t = t_gyro[inside]
    quat = None
    if quat_src is not None:
        quat = slerp_quats_wxyz(t, quat_src[0], quat_src[1])
    mag = None
    if "MAGN" in groups:
        magn = _table(groups["MAGN"], 5, path, "MAGN", notes)
        t_mag, magn = _on_app_clock(magn)
        mag = interp_vectors(t, t_mag, magn[:, 2:5])
    ground_truth = None
    if "POSI" in groups:
        t0_gt, ground_truth = waypoints(path, groups["POSI"])
        ground_truth = GroundTruth(time_s=ground_truth.time_s + t0_gt - t[0], pos_m=ground_truth.pos_m,
                                   notes=ground_truth.notes, origin_latlon=ground_truth.origin_latlon)
        notes.append(f"ground truth: {ground_truth.time_s.shape[0]} POSI waypoints")
    return ImuLog(source=path, format="getsensordata", t0_s=float(t[0]), time_s=t - t[0],
                  gyro_rad_s=gyro[inside][:, 2:5].copy(), acc_m_s2=interp_vectors(t, t_acc, acc[:, 2:5]),
                  quat_wxyz=quat, mag_uT=mag, ground_truth=ground_truth, notes=tuple(notes))


def waypoints(path: str, lines: list[str] | None = None) -> tuple[float, GroundTruth]:
    """(app-clock t0 s, ground truth in local east-north metres) of a logfile's POSI lines."""
    if lines is None:
        lines = _lines(path).get("POSI", [])
    if len(lines) < 2:
        raise RoninError(f"has {len(lines)} POSI waypoint line(s); scoring needs at least 2", path=path)
    values = _table(lines, 4, path, "POSI")
    order = np.argsort(values[:, 0], kind="stable")
    values = values[order]
    t = values[:, 0]
    en = latlon_to_east_north_m(values[:, 2], values[:, 3])
    return float(t[0]), GroundTruth(time_s=t - t[0], pos_m=np.column_stack([en, np.zeros(t.shape[0])]),
                                    notes=(f"ground truth: {t.shape[0]} POSI waypoints (GetSensorData)",),
                                    origin_latlon=(float(values[0, 2]), float(values[0, 3])))


def write_getsensordata(log: ImuLog, path: str, waypoints_s: np.ndarray | None = None,
                        origin_latlon: tuple[float, float] = (40.313, -3.482),
                        app_offset_s: float = 3.2, sensor_offset_s: float = 51234.5,
                        jitter_s: float = 0.004, seed: int = 0) -> str:
    """Write ``log`` as a GetSensorData logfile: ACCE, GYRO (and MAGN, AHRS) lines with the app
    clock ``t + app_offset_s`` (plus read-out jitter) and the sensor clock ``t + sensor_offset_s``;
    with ``waypoints_s``, POSI lines at those log times from the log's ground truth (east-north
    metres around ``origin_latlon``). For tests and examples."""
    rng = np.random.default_rng(seed)
    t = log.time_s
    # the app reads each sensor's samples in order, a little late and irregularly
    app = np.maximum.accumulate(t + app_offset_s + np.abs(rng.normal(0, jitter_s, t.shape)))
    sensor = t + sensor_offset_s
    rows: list[tuple[float, str]] = []

    def add(tag: str, values: np.ndarray, fmt: str = "%.9g") -> None:
        for i in range(t.shape[0]):
            fields = ";".join(fmt % v for v in values[i])
            rows.append((app[i], f"{tag};{app[i]:.3f};{sensor[i]:.6f};{fields};3"))

    add("ACCE", log.acc_m_s2)
    add("GYRO", log.gyro_rad_s)
    if log.mag_uT is not None:
        add("MAGN", log.mag_uT)
    if log.quat_wxyz is not None:
        q = log.quat_wxyz * np.sign(log.quat_wxyz[:, :1] + 1e-12)   # w >= 0: the vector part says it all
        add("AHRS", np.column_stack([np.zeros((t.shape[0], 3)), q[:, 1:4]]), "%.9f")
    if waypoints_s is not None and log.ground_truth is not None:
        gt = log.ground_truth
        lat0, lon0 = origin_latlon
        probe = latlon_to_east_north_m(np.array([lat0, lat0 + 1e-3]), np.array([lon0, lon0 + 1e-3]))[1]
        for k, tw in enumerate(waypoints_s):
            x = np.interp(tw, gt.time_s, gt.pos_m[:, 0])
            y = np.interp(tw, gt.time_s, gt.pos_m[:, 1])
            lat, lon = lat0 + y / probe[1] * 1e-3, lon0 + x / probe[0] * 1e-3
            rows.append((tw + app_offset_s, f"POSI;{tw + app_offset_s:.3f};{k + 1};{lat:.9f};{lon:.9f};0;0"))
    rows.sort(key=lambda r: r[0])
    with open(path, "w", encoding="utf-8") as handle:
        handle.write("% LogFile created by the ronin toolkit's simulator (SYNTHETIC), GetSensorData layout\n")
        handle.write("% ACCE;AppTimestamp(s);SensorTimestamp(s);Acc_X(m/s^2);Acc_Y(m/s^2);Acc_Z(m/s^2);"
                     "Accuracy(integer)\n")
        handle.write("\n".join(r[1] for r in rows) + "\n")
    return path
